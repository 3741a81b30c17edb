"""Helpers shared by the command modules: progress bars, summary tables, output paths."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

console = Console()
err_console = Console(stderr=True)

ProgressFn = Callable[[int, int], None]


@contextmanager
def progress(description: str) -> Iterator[ProgressFn]:
    """A progress bar on stderr; yields ``update(done, total)`` for the library call.

    Hidden when stderr is not a terminal, so logs and tests stay clean.
    """
    bar = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
        disable=not sys.stderr.isatty(),
    )
    with bar:
        task = bar.add_task(description, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


def short_path(text: str, width: int = 48) -> str:
    """A long path shortened from the left by whole names: '.../carmen/intel.log.gz'.

    The file's own name is always kept whole, however long.
    """
    if len(text) <= width or "/" not in text:
        return text
    *folders, out = text.split("/")
    for name in reversed(folders):
        if len(name) + len(out) + 5 > width:
            break
        out = f"{name}/{out}"
    return f".../{out}"


def print_summary(title: str, rows: Mapping[str, Any]) -> None:
    """A two-column table of a run's summary; paths shortened from the left, never cut."""
    table = Table(title=short_path(title), show_header=False, title_justify="left")
    table.add_column("quantity", style="bold", overflow="fold")
    table.add_column("value", justify="right", overflow="fold")
    for key, value in rows.items():
        table.add_row(key, _fmt(value))
    console.print(table)


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, str | Path):
        return short_path(str(value))
    return str(value)
