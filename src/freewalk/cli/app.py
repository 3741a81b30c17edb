"""The typer application every command module registers on."""

from __future__ import annotations

import typer

from freewalk import __version__
from freewalk.logsetup import configure

app = typer.Typer(
    name="freewalk",
    help="Portable VR walking: laser mapping and localisation, inertial locomotion, "
    "redirected walking, and the integrated session.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"freewalk {__version__}")
        raise typer.Exit()


@app.callback()
def root(
    verbose: int = typer.Option(
        0, "--verbose", "-v", count=True, help="More log output (-vv: debug)."
    ),
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """freewalk: a walking locomotion interface for portable virtual environments."""
    configure(verbose)
