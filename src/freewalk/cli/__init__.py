"""The ``freewalk`` command: one thin typer command per library function.

Each command lives in its own module and registers itself on :data:`app`;
:func:`main` turns every FreewalkError into one line on stderr and exit code 2.
"""

from __future__ import annotations

import sys

import typer

# Importing a command module registers its commands on `app`.
from freewalk.cli import (  # noqa: F401  (registration side effect)
    inertial_cmds,
    mapping_cmds,
    redirect_cmds,
    runtime_cmds,
    sensor_cmds,
)
from freewalk.cli.app import app
from freewalk.errors import FreewalkError

__all__ = ["app", "main"]


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; known errors print one line and exit 2, never a traceback."""
    try:
        app(args=argv, prog_name="freewalk")
    except FreewalkError as exc:
        typer.echo(f"freewalk: error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        typer.echo("freewalk: interrupted", err=True)
        sys.exit(130)
