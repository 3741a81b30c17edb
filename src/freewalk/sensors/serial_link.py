"""A serial port for the drivers: pyserial underneath, DeviceError on top, reopenable.

Every driver reads through :class:`SerialLink` so an unplugged device (the port vanishes, or
reads fail with EIO) surfaces as one :class:`DeviceError`, and a driver can reopen the same
path when the device comes back.  pyserial is the optional extra ``serial``.
"""

from __future__ import annotations

import select
import time
from dataclasses import dataclass
from typing import Any

from freewalk.errors import DeviceError, require


@dataclass
class LinkStats:
    """What a driver saw on its link: good packets and every kind of dropped input."""

    packets: int = 0
    checksum_errors: int = 0
    truncated: int = 0
    garbage_bytes: int = 0
    status_errors: int = 0
    reconnects: int = 0
    bad_values: int = 0  # packets intact on the wire whose values are nan, inf or absurd

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


class SerialLink:
    """One serial port (or pseudo-terminal) by path."""

    def __init__(self, port: str, baudrate: int = 115200) -> None:
        self.port = port
        self.baudrate = baudrate
        self._ser: Any = None

    def open(self) -> None:
        serial = require("serial", "serial")
        try:
            self._ser = serial.Serial(  # type: ignore[attr-defined]
                self.port,
                self.baudrate,
                timeout=0,
                write_timeout=1.0,
            )
        except (OSError, ValueError, serial.SerialException) as exc:  # type: ignore[attr-defined]
            raise DeviceError(f"{self.port}: cannot open the serial port ({exc})") from exc
        self.reset_input()

    @property
    def is_open(self) -> bool:
        return self._ser is not None

    def close(self) -> None:
        if self._ser is not None:
            try:
                self._ser.close()
            except Exception:  # closing a vanished device may fail; it is closed either way
                pass
            self._ser = None

    def set_baudrate(self, baudrate: int) -> None:
        self.baudrate = baudrate
        if self._ser is not None:
            self._ser.baudrate = baudrate

    def fileno(self) -> int:
        if self._ser is None:
            raise DeviceError(f"{self.port}: port is not open")
        return int(self._ser.fileno())

    def _fail(self, what: str, exc: BaseException) -> DeviceError:
        self.close()
        return DeviceError(f"{self.port}: {what} failed (device unplugged?): {exc}")

    def write(self, data: bytes) -> None:
        if self._ser is None:
            raise DeviceError(f"{self.port}: port is not open")
        try:
            self._ser.write(data)
        except Exception as exc:  # SerialException, OSError, SerialTimeoutException
            raise self._fail("write", exc) from exc

    def read(self, timeout_s: float = 0.0, max_bytes: int = 65536) -> bytes:
        """Whatever arrives within timeout_s (b"" if nothing)."""
        if self._ser is None:
            raise DeviceError(f"{self.port}: port is not open")
        try:
            ready, _, _ = select.select([self._ser.fileno()], [], [], max(0.0, timeout_s))
            if not ready:
                return b""
            data = self._ser.read(max_bytes)
        except Exception as exc:
            raise self._fail("read", exc) from exc
        if not data:  # readable but empty: the other end hung up
            raise self._fail("read", EOFError("no data after select"))
        return bytes(data)

    def read_for(self, duration_s: float) -> bytes:
        """Everything that arrives in the next duration_s."""
        out = bytearray()
        end = time.monotonic() + duration_s
        while (left := end - time.monotonic()) > 0:
            out += self.read(left)
        return bytes(out)

    def reset_input(self) -> None:
        if self._ser is not None:
            try:
                self._ser.reset_input_buffer()
            except Exception as exc:
                raise self._fail("flush", exc) from exc
