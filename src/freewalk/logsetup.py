"""Logging: every module logs to ``logging.getLogger(__name__)``; the CLI configures it.

Quiet by default (warnings only).  ``-v`` reports each stage of a job with its
figures (files read, scans, rejected samples, timings), one line per stage, through
:func:`stage`; ``-vv`` adds the per-step detail (``log.debug``) and lets third-party
chatter through (Panda3D's pipe list and notices, kept out otherwise).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

LOGGER_NAME = "freewalk"


def get_logger(name: str) -> logging.Logger:
    """The logger for a module (``get_logger(__name__)``)."""
    return logging.getLogger(name)


def configure(verbosity: int = 0) -> None:
    """Send freewalk's log records to stderr through rich; -v for info, -vv for debug."""
    from rich.console import Console
    from rich.logging import RichHandler

    level = logging.WARNING - 10 * max(0, min(verbosity, 2))
    handler = RichHandler(console=Console(stderr=True), show_path=False, show_time=False)
    root = logging.getLogger(LOGGER_NAME)
    root.handlers[:] = [handler]
    root.setLevel(level)
    root.propagate = False


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


@contextmanager
def stage(log: logging.Logger, name: str) -> Iterator[dict[str, Any]]:
    """One stage of a job: the block fills a dict of figures, logged at info with its time.

    ``with stage(log, "read") as figures: ...; figures["scans"] = n`` logs
    ``read: scans 910 (0.42 s)``.
    """
    figures: dict[str, Any] = {}
    log.debug("%s ...", name)
    t0 = time.perf_counter()
    yield figures
    shown = ", ".join(f"{k} {_fmt(v)}" for k, v in figures.items())
    log.info("%s: %s (%.2f s)", name, shown or "done", time.perf_counter() - t0)
