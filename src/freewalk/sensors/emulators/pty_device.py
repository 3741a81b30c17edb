"""A device on a pseudo-terminal: the base of the protocol emulators.

``os.openpty()`` gives a master (our device end) and a slave (the /dev/pts/N the driver opens
with pyserial).  The emulator keeps the slave open itself, which lets it read the baud rate the
driver set (``termios.tcgetattr``): when it differs from the device's rate, the device answers
with line noise, as a real serial device does.  ``link`` is an optional stable path (a
symlink, like /dev/serial/by-id/...) that :meth:`replug` points at a fresh pty, so a driver can
reconnect after :meth:`unplug` (which closes the pty: the driver's reads fail with EIO).

Subclasses implement ``on_bytes(data)`` (commands from the driver) and ``tick(now)``
(streaming); they send with ``send(data)``.  Faults for the tests: ``queue_fault(kind)`` for
the next packet, or per-packet rates in :class:`Faults`.
"""

from __future__ import annotations

import contextlib
import os
import random
import select
import termios
import threading
import time
import tty
from dataclasses import dataclass
from pathlib import Path
from typing import Self

MAX_PENDING = 1 << 20  # bytes buffered for a driver that does not read; older output is dropped


@dataclass(frozen=True)
class Faults:
    """Per-packet fault probabilities (seeded)."""

    checksum_rate: float = 0.0
    truncate_rate: float = 0.0
    garbage_rate: float = 0.0
    seed: int = 0


class PtyDevice:
    """The pty plumbing, the service loop and fault bookkeeping shared by the emulators."""

    tick_s = 0.002

    def __init__(
        self, baudrate: int = 115200, link: str | Path | None = None, faults: Faults | None = None
    ) -> None:
        self.baudrate = baudrate
        self.link = None if link is None else Path(link)
        self.faults = faults or Faults()
        self.rng = random.Random(self.faults.seed)
        self._queued: list[str] = []
        self._out = bytearray()
        self._stop = threading.Event()
        self._lock = threading.RLock()
        self._thread: threading.Thread | None = None
        self.master = -1
        self.slave = -1
        self.injected: dict[str, int] = {}
        self._open_pty()

    # ------------------------------------------------------------------ pty
    def _open_pty(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.slave_name = os.ttyname(self.slave)
        if self.link is not None:
            tmp = self.link.with_name(self.link.name + ".new")
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            tmp.symlink_to(self.slave_name)
            os.replace(tmp, self.link)

    @property
    def path(self) -> str:
        """Where a driver connects: the stable link if there is one, else /dev/pts/N."""
        return str(self.link) if self.link is not None else self.slave_name

    def unplug(self) -> None:
        """Close the pty: the driver's next read or write fails (EIO)."""
        with self._lock:
            for fd in (self.master, self.slave):
                if fd >= 0:
                    with contextlib.suppress(OSError):
                        os.close(fd)
            self.master = self.slave = -1
            self._out.clear()
            if self.link is not None:
                with contextlib.suppress(FileNotFoundError):
                    self.link.unlink()
            self.on_unplug()

    def replug(self) -> None:
        """A new pty behind the same link (the device was plugged back in)."""
        with self._lock:
            if self.master < 0:
                self._open_pty()

    def baud_matches(self) -> bool:
        """Does the driver's line speed equal the device's?"""
        if self.slave < 0:
            return False
        want = getattr(termios, f"B{self.baudrate}", None)
        try:
            speed = termios.tcgetattr(self.slave)[5]
        except termios.error:
            return True
        return want is None or speed == want

    # ------------------------------------------------------------------ output
    def send(self, data: bytes) -> None:
        """Queue bytes for the driver; line noise instead when the baud rate is wrong."""
        with self._lock:
            if self.master < 0:
                return
            if not self.baud_matches():
                data = bytes(self.rng.getrandbits(8) for _ in range(max(1, len(data) // 4)))
            self._out += data
            if len(self._out) > MAX_PENDING:
                del self._out[: len(self._out) - MAX_PENDING]

    def _drain(self) -> None:
        while self._out and self.master >= 0:
            try:
                n = os.write(self.master, self._out[:65536])
            except BlockingIOError:
                return
            except OSError:
                return
            del self._out[:n]

    def queue_fault(self, kind: str) -> None:
        """Corrupt the next packet: 'checksum', 'truncate' or 'garbage'."""
        with self._lock:
            self._queued.append(kind)

    def next_fault(self) -> str | None:
        """The fault for the packet being sent (queued first, then the random rates)."""
        kind: str | None = None
        if self._queued:
            kind = self._queued.pop(0)
        else:
            f, u = self.faults, self.rng.random()
            if u < f.checksum_rate:
                kind = "checksum"
            elif u < f.checksum_rate + f.truncate_rate:
                kind = "truncate"
            elif u < f.checksum_rate + f.truncate_rate + f.garbage_rate:
                kind = "garbage"
        if kind is not None:
            self.injected[kind] = self.injected.get(kind, 0) + 1
        return kind

    def garbage(self, n: int = 17) -> bytes:
        """Random bytes with no LF (so they corrupt the packet they precede)."""
        return bytes(self.rng.choice(range(0x21, 0x7F)) for _ in range(n))

    # ------------------------------------------------------------------ service loop
    def on_bytes(self, data: bytes) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def tick(self, now: float) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def on_unplug(self) -> None:
        """Reset streaming state when the device loses power."""

    def step(self, timeout_s: float) -> None:
        """One round: read commands, stream, write."""
        with self._lock:
            fd = self.master
            want_write = bool(self._out)
        if fd < 0:
            time.sleep(timeout_s)
            return
        try:
            r, _, _ = select.select([fd], [fd] if want_write else [], [], timeout_s)
        except (OSError, ValueError):
            return
        with self._lock:
            if self.master != fd:
                return
            if r:
                try:
                    data = os.read(fd, 65536)
                except OSError:  # no one has the slave open right now
                    data = b""
                if data and self.baud_matches():
                    self.on_bytes(data)
            self.tick(time.monotonic())
            self._drain()

    def serve_forever(self) -> None:
        """Serve until :meth:`stop` (or Ctrl-C in the caller)."""
        while not self._stop.is_set():
            self.step(self.tick_s)

    def start(self) -> Self:
        """Serve in a daemon thread (tests)."""
        self._thread = threading.Thread(
            target=self.serve_forever, daemon=True, name=type(self).__name__
        )
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.unplug()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
