"""The ``freewalk`` command: one thin typer command per library function.

Each command lives in its own module and registers itself on :data:`app`;
:func:`main` turns every FreewalkError into one line on stderr and exit code 2.
"""

from __future__ import annotations

import os
import sys

import typer

# Importing a command module registers its commands on `app`.
from freewalk.cli import (  # noqa: F401  (registration side effect)
    inertial_cmds,
    mapping_cmds,
    redirect_cmds,
    runtime_cmds,
    sensor_cmds,
    sweep_cmds,
)
from freewalk.cli.app import app
from freewalk.errors import FreewalkError

__all__ = ["app", "main"]


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; known errors print one line and exit 2, never a traceback.

    Ctrl-C and SIGTERM end a command through freewalk.apps.interrupt (the long jobs write
    what they have first): one line, exit 130 (Ctrl-C) or 143 (SIGTERM).  An exception
    that is not a FreewalkError is a bug: one line naming it, exit 70 (FREEWALK_DEBUG=1
    shows the traceback).
    """
    from freewalk.apps.interrupt import exit_status, signals_as_interrupts

    try:
        with signals_as_interrupts():
            app(args=argv, prog_name="freewalk")
    except FreewalkError as exc:
        typer.echo(f"freewalk: error: {exc}", err=True)
        sys.exit(2)
    except KeyboardInterrupt as exc:
        _interrupted(exc)
        sys.exit(exit_status(exc))
    except SystemExit as exc:
        interrupt = _cause(exc, KeyboardInterrupt)
        if exc.code == 130 and interrupt is not None:  # typer's Exit(130) for Ctrl-C
            _interrupted(interrupt)
            sys.exit(exit_status(interrupt))
        raise
    except Exception as exc:
        if os.environ.get("FREEWALK_DEBUG"):
            raise
        typer.echo(
            f"freewalk: internal error: {type(exc).__name__}: {exc} (a bug: please report "
            "it with the command line; FREEWALK_DEBUG=1 shows the traceback)",
            err=True,
        )
        sys.exit(70)


def _cause(exc: BaseException, kind: type[BaseException]) -> BaseException | None:
    """The first exception of ``kind`` in exc's chain of causes and contexts."""
    seen: BaseException | None = exc
    for _ in range(8):
        if seen is None:
            return None
        if isinstance(seen, kind):
            return seen
        seen = seen.__cause__ or seen.__context__
    return None


def _interrupted(exc: BaseException) -> None:
    message = getattr(exc, "message", "")
    typer.echo(f"freewalk: {message or 'interrupted'}", err=True)
