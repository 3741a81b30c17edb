"""Ctrl-C and SIGTERM in a long command: stop cleanly, keep what the run has so far.

One place for the whole package:

- :func:`signals_as_interrupts` (the CLI's entry wraps every command in it) makes
  SIGTERM raise :class:`Terminated`, a KeyboardInterrupt, in the main thread, so
  ``kill PID`` takes the same clean path as Ctrl-C; :func:`exit_status` gives
  128 + the signal (130 for Ctrl-C, 143 for SIGTERM).
- :func:`run_until_interrupted` runs a session and, on either, returns the poses of
  the frames done so far with ``interrupted=True``; the job then writes its outputs
  (summary marked ``"interrupted": true``) and raises :class:`Interrupted` to end
  the command with that exit status.
- :func:`holding_interrupts` defers a signal that arrives while the outputs are
  being written until they are complete.

The bag writer's child process ignores both signals (``runtime.recorder``): it ends
when the session closes its pipe, after the last message.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

from freewalk.core.pose import VirtualPose

_received: list[int] = []  # signals seen in this process, in order


class Terminated(KeyboardInterrupt):
    """SIGTERM (or another terminating signal) turned into an interrupt."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class Interrupted(KeyboardInterrupt):
    """A job stopped by a signal after writing what it had; the message says where."""

    def __init__(self, message: str, signum: int = signal.SIGINT) -> None:
        super().__init__(message)
        self.message = message
        self.signum = signum


def last_signal() -> int:
    """The signal of the latest interrupt (SIGINT when none was recorded)."""
    return _received[-1] if _received else int(signal.SIGINT)


def exit_status(exc: BaseException | None = None) -> int:
    """128 + the signal number: 130 for Ctrl-C, 143 for SIGTERM."""
    signum = getattr(exc, "signum", None) or last_signal()
    return 128 + int(signum)


def _on_signal(signum: int, frame: FrameType | None) -> None:
    _received.append(signum)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


@contextmanager
def signals_as_interrupts() -> Iterator[None]:
    """SIGINT and SIGTERM raise KeyboardInterrupt / Terminated in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


@contextmanager
def holding_interrupts() -> Iterator[None]:
    """Defer SIGINT/SIGTERM until the block is done (then raise as the signal would)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        _received.append(signum)
        held.append(signum)

    old = {s: signal.signal(s, hold) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    if held:
        raise KeyboardInterrupt if held[0] == signal.SIGINT else Terminated(held[0])


def run_until_interrupted(
    session: Any,
    source: Any,
    duration_s: float,
    t0_s: float = 0.0,
    on_frame: Callable[[VirtualPose], None] | None = None,
) -> tuple[list[VirtualPose], bool]:
    """``session.run``, and on Ctrl-C or SIGTERM the poses so far with interrupted=True."""
    poses: list[VirtualPose] = []

    def keep(pose: VirtualPose) -> None:
        poses.append(pose)
        if on_frame is not None:
            on_frame(pose)

    try:
        return session.run(source, duration_s, t0_s=t0_s, on_frame=keep), False
    except KeyboardInterrupt:
        health = getattr(session, "health", None)
        if health is not None and poses:
            health.finish(poses[-1].t_s)
        return poses, True
