"""What answers on a serial port: a polite SCIP 2.0 / MicroStrain probe with short timeouts.

``list_ports()`` is pyserial's list of serial ports (plus any paths the user adds, such as an
emulator's pty).  ``probe(port)`` opens the port at 115200 baud, sends ``SCIP2.0`` (a Hokuyo
echoes it) and then the MicroStrain device-ID request (0xEA 02); it reads for a fraction of a
second after each and closes the port.  It never sends anything that changes a device's
settings.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from freewalk.errors import DeviceError, ProtocolError, require
from freewalk.sensors import microstrain_protocol as mp
from freewalk.sensors import scip
from freewalk.sensors.serial_link import SerialLink


@dataclass(frozen=True)
class PortInfo:
    port: str
    description: str
    answer: str  # "hokuyo: ...", "microstrain: ...", "no answer", "unknown device (...)", ...


def list_ports() -> list[tuple[str, str]]:
    """(device path, description) of every serial port pyserial sees."""
    list_ports_mod = require("serial.tools.list_ports", "serial")
    return [(p.device, p.description or "") for p in list_ports_mod.comports()]  # type: ignore[attr-defined]


COMPLETE_TIMEOUT_S = 2.0  # once a device answers, how long its whole reply may take


def _read_reply(link: SerialLink, complete: Callable[[bytes], bool], timeout_s: float) -> bytes:
    """Bytes until ``complete(bytes)`` holds: ``timeout_s`` for the first byte, then up to
    COMPLETE_TIMEOUT_S for the rest, so a slow device is not cut off mid-reply (the reply
    is judged whole, never by how much of it arrived in a fixed time)."""
    data = bytearray()
    start = time.monotonic()
    while not complete(bytes(data)):
        limit = timeout_s if not data else COMPLETE_TIMEOUT_S
        left = start + limit - time.monotonic()
        if left <= 0:
            break
        data += link.read(min(left, 0.05))
    return bytes(data)


def _scip_done(echo: bytes) -> Callable[[bytes], bool]:
    """A SCIP reply is whole at its empty line; one that does not echo is no SCIP reply."""
    head = echo + b"\n"
    return lambda data: b"\n\n" in data or not head.startswith(data[: len(head)])


def _hokuyo(link: SerialLink, timeout_s: float) -> str | None:
    link.write(b"SCIP2.0\n")
    data = _read_reply(link, _scip_done(b"SCIP2.0"), timeout_s)
    if not data.startswith(b"SCIP2.0\n"):
        return None
    link.write(b"VV\n")
    data = _read_reply(link, _scip_done(b"VV"), timeout_s)
    try:
        block = data.split(b"\n\n", 1)[0]
        prod = scip.parse_params(scip.parse_block(block).lines).get("PROD", "SCIP 2.0 device")
    except ProtocolError:
        prod = "SCIP 2.0 device (VV unreadable)"
    return f"hokuyo: {prod}"


def _microstrain(link: SerialLink, timeout_s: float) -> tuple[str | None, int]:
    link.write(mp.cmd_device_id(2))
    data = _read_reply(link, lambda d: _device_id(d) is not None, timeout_s)
    name = _device_id(data)
    return (None if name is None else f"microstrain: {name}"), len(data)


def _device_id(data: bytes) -> str | None:
    """The model name of the first valid 0xEA reply in data, if there is one."""
    n = mp.REPLY_LEN[mp.DEVICE_ID]
    i = data.find(bytes([mp.DEVICE_ID]))
    while 0 <= i <= len(data) - n:
        try:
            return mp.parse_device_id(data[i : i + n])
        except ProtocolError:
            i = data.find(bytes([mp.DEVICE_ID]), i + 1)
    return None


def probe(port: str, timeout_s: float = 0.5) -> str:
    """A one-line answer for what is on ``port``."""
    link = SerialLink(port, 115200)
    try:
        link.open()
    except DeviceError as exc:
        return f"cannot open ({exc})".replace(f"{port}: ", "")
    try:
        found = _hokuyo(link, timeout_s)
        if found:
            return found
        link.reset_input()
        found, n = _microstrain(link, timeout_s)
        if found:
            return found
        return "no answer" if n == 0 else f"unknown device ({n} bytes of something else)"
    except DeviceError as exc:
        return f"failed while probing ({exc})"
    finally:
        link.close()


def probe_all(extra_ports: list[str] | None = None, timeout_s: float = 0.5) -> list[PortInfo]:
    """Every listed serial port plus ``extra_ports``, each probed."""
    ports = list_ports()
    known = {p for p, _ in ports}
    ports += [(p, "given on the command line") for p in extra_ports or [] if p not in known]
    return [PortInfo(p, d, probe(p, timeout_s)) for p, d in ports]
