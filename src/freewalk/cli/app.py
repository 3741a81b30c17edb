"""The typer application every command module registers on.

Every command's help is tidied in one place (:class:`FreewalkGroup`): the usage
line names arguments plainly (``SOURCE``, ``[RUN]``, no braces), flags show no
type, paths show ``<path>``, an option with a metavar shows it (``<X,Y,YAW_DEG>``),
and the command's examples (:mod:`freewalk.cli.examples`) close the help.
"""

from __future__ import annotations

from typing import Any

import typer
from typer.core import TyperArgument, TyperGroup, TyperOption

from freewalk import __version__
from freewalk.cli.examples import epilog
from freewalk.errors import ConfigError
from freewalk.logsetup import configure


def _tidy(param: Any) -> None:
    """Plain metavars on one parameter (instance attributes shadow typer's methods)."""
    if isinstance(param, TyperArgument):
        name = (param.metavar or param.name or "ARG").upper()
        shown = name if param.required else f"[{name}]"
        param.metavar = name
        is_path = _is_path(param)
        param.get_usage_pieces = lambda ctx: [shown]  # type: ignore[method-assign]
        param.display_type_rich = (  # type: ignore[method-assign]
            lambda ctx: "<path>" if is_path else None
        )
        return
    if getattr(param, "is_flag", False) or getattr(param, "count", False):
        param.display_type_rich = lambda ctx: None
    elif isinstance(param, TyperOption) and param.metavar:
        shown = f"<{param.metavar}>"
        param.display_type_rich = lambda ctx: shown  # type: ignore[method-assign]


def _tidy_help_option(command: Any) -> None:
    """``--help`` is made per context; tidy it when it is made."""
    make = command.get_help_option

    def get_help_option(ctx: Any) -> Any:
        option = make(ctx)
        if option is not None:
            _tidy(option)
        return option

    command.get_help_option = get_help_option


def _click_exception() -> Any:
    """Click's error shown to the user (typer >= 0.20 vendors click as typer._click)."""
    import importlib

    for module in ("typer._click.exceptions", "click.exceptions"):  # newer typer, older typer
        try:
            return importlib.import_module(module).ClickException
        except ImportError:  # pragma: no cover - depends on the installed typer
            continue
    raise ImportError("neither typer._click nor click is installed")  # pragma: no cover


def _is_path(param: Any) -> bool:
    desc = getattr(param, "type_descriptor", None)  # typer >= 0.20
    if desc is not None:
        return bool(getattr(desc, "is_path", False))
    return getattr(getattr(param, "type", None), "name", "") == "path"


class FreewalkGroup(TyperGroup):
    """The ``freewalk`` group: tidies every command's help and adds its examples."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for param in self.params:
            _tidy(param)
        _tidy_help_option(self)
        for name, command in self.commands.items():
            for param in command.params:
                _tidy(param)
            _tidy_help_option(command)
            command.epilog = command.epilog or epilog(name)

    def invoke(self, ctx: Any) -> Any:
        """Run a command; a bad option value (click's usage error, raised while the
        command's options are parsed and checked) becomes a one-line ConfigError, which
        ``freewalk.cli.main`` prints as ``freewalk: error: ...`` with exit code 2."""
        try:
            return super().invoke(ctx)
        except _click_exception() as exc:
            where = getattr(exc, "ctx", None) or ctx
            message = exc.format_message().rstrip(".")
            raise ConfigError(f"{message}; see {where.command_path} --help") from None


app = typer.Typer(
    name="freewalk",
    cls=FreewalkGroup,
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
        0,
        "--verbose",
        "-v",
        count=True,
        help="Report each stage (-vv: every step, and Panda3D's log).",
        show_default=False,
    ),
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """freewalk: a walking locomotion interface for portable virtual environments."""
    configure(verbose)
