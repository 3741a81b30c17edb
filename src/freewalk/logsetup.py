"""Logging: every module logs to ``logging.getLogger(__name__)``; the CLI configures it."""

from __future__ import annotations

import logging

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
