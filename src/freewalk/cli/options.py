"""Parse-time validation of the command-line options: one set of typer callbacks.

Every option that takes a number, a pose, a source or an output path is checked
when the command line is parsed, before any work starts.  A bad value ends the
command with exit code 2 and one message that names the option, the value and
what is allowed (``Invalid value for '--length': nan is not a finite number;
allowed: > 0 (m)``) -- never a traceback from deep inside a job.

Use them on an option::

    length_m: Annotated[float, typer.Option("--length", callback=number(gt=0, unit="m"))]
    out: Annotated[Path, typer.Option("--out", callback=output_file(".json"))]
    plot: Annotated[Path | None, typer.Option("--plot", callback=figure_file())] = None

Checks that need two options at once (a fault after the session's end) raise
:func:`bad` from the command body, which gives the same message and exit code.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

import typer

T = TypeVar("T")
Callback = Callable[[typer.Context, typer.CallbackParam, T], T]


def bad(option: str, value: object, allowed: str) -> typer.BadParameter:
    """The error of one option: names the option, the value and what is allowed."""
    return typer.BadParameter(f"{value!r} is not allowed; {allowed}", param_hint=f"'{option}'")


def _option_name(param: typer.CallbackParam) -> str:
    opts = [o for o in param.opts if o.startswith("--")] or list(param.opts)
    return opts[0] if opts else str(param.name or "value").upper()


def _range_text(
    ge: float | None, gt: float | None, le: float | None, lt: float | None, unit: str
) -> str:
    parts = []
    if ge is not None:
        parts.append(f">= {ge:g}")
    if gt is not None:
        parts.append(f"> {gt:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    if lt is not None:
        parts.append(f"< {lt:g}")
    text = " and ".join(parts) or "any finite number"
    return f"allowed: {text}" + (f" ({unit})" if unit else "")


def check_number(
    option: str,
    value: float,
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    unit: str = "",
) -> float:
    """A finite number within the bounds, or the option's error."""
    allowed = _range_text(ge, gt, le, lt, unit)
    if not math.isfinite(value):
        raise typer.BadParameter(
            f"{value!r} is not a finite number; {allowed}", param_hint=f"'{option}'"
        )
    if (
        (ge is not None and value < ge)
        or (gt is not None and value <= gt)
        or (le is not None and value > le)
        or (lt is not None and value >= lt)
    ):
        raise typer.BadParameter(f"{value:g} is out of range; {allowed}", param_hint=f"'{option}'")
    return value


def number(
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    unit: str = "",
) -> Callable[[typer.Context, typer.CallbackParam, float | None], float | None]:
    """A callback: the option's number (int or float) is finite and within the bounds."""

    def callback(
        ctx: typer.Context, param: typer.CallbackParam, value: float | None
    ) -> float | None:
        if value is None or ctx.resilient_parsing:
            return value
        check_number(_option_name(param), float(value), ge=ge, gt=gt, le=le, lt=lt, unit=unit)
        return value

    return callback


def parse_floats(option: str, text: str, names: Sequence[str]) -> list[float]:
    """'1,2,3' -> [1.0, 2.0, 3.0]: exactly len(names) finite numbers, or the option's error."""
    fmt = ",".join(names)
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != len(names):
        raise bad(option, text, f"give {fmt} ({len(names)} numbers separated by commas)")
    for name, v in zip(names, values, strict=True):
        if not math.isfinite(v):
            raise bad(option, text, f"{name} must be a finite number ({fmt})")
    return values


def pose_text(names: Sequence[str] = ("X", "Y", "YAW_DEG")) -> Callback[str | None]:
    """A callback: the option is 'X,Y,YAW_DEG' of finite numbers (returned as given)."""

    def callback(ctx: typer.Context, param: typer.CallbackParam, value: str | None) -> str | None:
        if value is not None and not ctx.resilient_parsing:
            parse_floats(_option_name(param), value, names)
        return value

    return callback


def size_text(ctx: typer.Context, param: typer.CallbackParam, value: str) -> str:
    """A callback: WxH in pixels, each 16..8192."""
    option = _option_name(param)
    w, _, h = value.lower().partition("x")
    if not (w.isdigit() and h.isdigit()):
        raise bad(option, value, "give WxH in pixels, e.g. 800x600")
    for v in (int(w), int(h)):
        check_number(option, v, ge=16, le=8192, unit="pixels")
    return value


def check_room(option: str, spec: str, shown: str | None = None) -> str:
    """A room that loads: a built-in name, square-N, rect-WxH or a floor-plan file."""
    from freewalk.errors import FreewalkError
    from freewalk.logs.rooms import load_room, room_names

    shown = spec if shown is None else shown
    if not spec:
        raise bad(option, shown, f"name a room, e.g. sim:court; rooms: {', '.join(room_names())}")
    try:
        load_room(spec)
    except FreewalkError as exc:
        raise bad(option, shown, str(exc)) from None
    return spec


def room_text(ctx: typer.Context, param: typer.CallbackParam, value: str | None) -> str | None:
    """A callback: the option names a room that loads."""
    if value is None or ctx.resilient_parsing:
        return value
    return check_room(_option_name(param), value)


def source_text(ctx: typer.Context, param: typer.CallbackParam, value: str) -> str:
    """A callback: a recording path that exists, or sim:ROOM with a room that loads."""
    if ctx.resilient_parsing:
        return value
    if value.startswith("sim:"):
        check_room("SOURCE", value[4:], value)
        return value
    if not Path(value).exists():
        allowed = "no such file or folder; give a recording (CARMEN log, ROS bag) or sim:ROOM"
        raise bad("SOURCE", value, allowed)
    return value


def existing_path(
    ctx: typer.Context, param: typer.CallbackParam, value: Path | None
) -> Path | None:
    """A callback: the path (a file or a folder, e.g. a ROS 2 bag) exists."""
    if value is None or ctx.resilient_parsing:
        return value
    if not value.exists():
        name = _option_name(param).upper()
        raise bad(name, str(value), "no such file or folder")
    return value


def existing(kind: str = "file") -> Callback[Path | None]:
    """A callback: the path exists and is a file (kind='file') or a folder (kind='folder')."""

    def callback(ctx: typer.Context, param: typer.CallbackParam, value: Path | None) -> Path | None:
        if value is None or ctx.resilient_parsing:
            return value
        ok = value.is_file() if kind == "file" else value.is_dir()
        if not ok:
            what = "no such file or folder" if not value.exists() else f"it is not a {kind}"
            raise bad(_option_name(param), str(value), f"{what}; give an existing {kind}")
        return value

    return callback


def check_output_file(option: str, path: Path, suffixes: Sequence[str] = ()) -> Path:
    """A file location we can write: not a folder, its folder exists, a known suffix."""
    if path.is_dir():
        raise bad(option, str(path), "it is a folder; give a file name inside it")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise bad(option, str(path), f"its folder {str(parent)!r} does not exist")
    if suffixes:
        name = path.name.lower()
        if not any(name.endswith(s) for s in suffixes):
            raise bad(option, str(path), f"supported file types: {', '.join(suffixes)}")
    return path


def output_file(*suffixes: str) -> Callback[Path | None]:
    """A callback: the option names a writable file location (optionally of these types)."""

    def callback(ctx: typer.Context, param: typer.CallbackParam, value: Path | None) -> Path | None:
        if value is None or ctx.resilient_parsing:
            return value
        return check_output_file(_option_name(param), value, suffixes)

    return callback


def figure_file(raster_only: bool = False) -> Callback[Path | None]:
    """A callback: a figure path whose extension selects a supported format."""
    from freewalk.viz.figures import FIGURE_FORMATS, RASTER_FORMATS

    formats = RASTER_FORMATS if raster_only else FIGURE_FORMATS
    return output_file(*(f".{f}" for f in formats))


def output_folder(
    ctx: typer.Context, param: typer.CallbackParam, value: Path | None
) -> Path | None:
    """A callback: a folder location (an existing folder, or a new one in an existing folder)."""
    if value is None or ctx.resilient_parsing:
        return value
    option = _option_name(param)
    if value.exists() and not value.is_dir():
        raise bad(option, str(value), "it is a file; give a folder")
    return value


def check_choice(option: str, value: str, choices: Sequence[str]) -> str:
    """One of the choices, or the option's error listing them."""
    if value not in choices:
        raise bad(option, value, f"choose one of: {', '.join(choices)}")
    return value


ROOM_HELP = "Built-in room, square-N, rect-WxH or a floor-plan .json."


def choice(*choices: str) -> Callback[str | None]:
    """A callback: the option is one of ``choices`` (show them with ``metavar=metavar_of``)."""

    def callback(ctx: typer.Context, param: typer.CallbackParam, value: str | None) -> str | None:
        if value is None or ctx.resilient_parsing:
            return value
        return check_choice(_option_name(param), value, choices)

    return callback


def metavar_of(choices: Sequence[str]) -> str:
    """'a|b|c': the metavar that lists an option's choices in its help."""
    return "|".join(choices)


def one_of(text: str, choices: Sequence[str]) -> str:
    """An option's help that ends with its choices (for lists too long for a metavar)."""
    return f"{text} One of: {', '.join(choices)}."


def endpoint_text(ctx: typer.Context, param: typer.CallbackParam, value: str | None) -> str | None:
    """A callback: HOST:PORT with a port in 0..65535."""
    if value is None or ctx.resilient_parsing:
        return value
    port = value.rpartition(":")[2]
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise bad(_option_name(param), value, "give HOST:PORT with a port in 0..65535")
    return value


def fault_texts(
    ctx: typer.Context, param: typer.CallbackParam, value: list[str] | None
) -> list[str] | None:
    """A callback: each fault parses as KIND@START+DURATION[:RATE] (see runtime.faults)."""
    if not value or ctx.resilient_parsing:
        return value
    from freewalk.errors import ConfigError
    from freewalk.runtime.faults import parse_fault

    for text in value:
        try:
            f = parse_fault(text)
        except ConfigError as exc:
            raise bad(_option_name(param), text, str(exc)) from None
        check_number(_option_name(param), f.start_s, ge=0, unit="s, the fault's start")
        check_number(_option_name(param), f.duration_s, gt=0, unit="s, the fault's duration")
    return value


def check_faults_in_session(option: str, texts: Sequence[str], minutes: float) -> None:
    """Every fault starts before the session ends (a fault after it would never happen)."""
    from freewalk.runtime.faults import parse_fault

    end_s = 60.0 * minutes
    for text in texts:
        if parse_fault(text).start_s >= end_s:
            allowed = f"it starts after the session ends; allowed start: 0 to < {end_s:g} s"
            raise bad(option, text, f"{allowed} (--minutes {minutes:g})")
