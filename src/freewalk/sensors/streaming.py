"""The lifecycle and reconnecting read loop both serial drivers share (Hokuyo, MicroStrain).

A driver provides ``open()``, ``stop()`` (its device's stop command),
``poll(timeout_s) -> list[message]``, a ``link`` (SerialLink), ``stats`` with a
``reconnects`` counter, and a config with ``port``, ``reconnect``,
``reconnect_timeout_s`` and ``min_period_s``.  The mixin adds ``close()``, the
context manager, ``fileno()`` for select loops, ``reconnect()`` and
``_reconnecting_stream(duration_s)``: messages until the duration ends, reopening
the port after an unplug when the config allows it.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from typing import Any, Generic, Self, TypeVar

from freewalk.errors import DeviceError
from freewalk.logsetup import get_logger

log = get_logger(__name__)
T = TypeVar("T")


class ReconnectingStream(Generic[T]):
    """Mixin: close, context manager, fileno, and a blocking stream that survives an unplug."""

    config: Any  # has port, reconnect, reconnect_timeout_s, min_period_s
    link: Any
    stats: Any
    device_name = "device"

    def open(self) -> Any:  # pragma: no cover - provided by the driver
        raise NotImplementedError

    def poll(self, timeout_s: float) -> Sequence[T]:  # pragma: no cover - provided by the driver
        raise NotImplementedError

    def stop(self) -> None:  # pragma: no cover - provided by the driver
        raise NotImplementedError

    def close(self) -> None:
        """Stop the device (best effort) and close the port."""
        self.stop()
        self.link.close()

    def __enter__(self) -> Self:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def fileno(self) -> int:
        """The port's file descriptor, for select loops."""
        return int(self.link.fileno())

    def reconnect(self) -> None:
        """Reopen the port and start a fresh session, retrying until reconnect_timeout_s."""
        self.link.close()
        end = time.monotonic() + self.config.reconnect_timeout_s
        while True:
            try:
                self.open()
                self.stats.reconnects += 1
                return
            except DeviceError as exc:
                if time.monotonic() > end:
                    raise DeviceError(
                        f"{self.config.port}: gone, and not back within "
                        f"{self.config.reconnect_timeout_s:g} s ({exc})"
                    ) from exc
                time.sleep(0.2)

    def _reconnecting_stream(self, duration_s: float | None) -> Iterator[T]:
        """Messages until duration_s (or forever); reconnects after an unplug when configured."""
        end = None if duration_s is None else time.monotonic() + duration_s
        last = 0.0
        while end is None or time.monotonic() < end:
            now = time.monotonic()
            if now - last < self.config.min_period_s:  # let bytes gather: fewer, larger reads
                time.sleep(self.config.min_period_s - (now - last))
            last = time.monotonic()
            try:
                yield from self.poll(0.05)
            except DeviceError:
                if not self.config.reconnect:
                    raise
                log.warning("%s: lost the %s; reconnecting", self.config.port, self.device_name)
                self.reconnect()
