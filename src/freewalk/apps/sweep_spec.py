"""The sweep file: a small TOML description of many walks, checked before anything runs.

A sweep is a list of grids (each the Cartesian product of its lists) and of
replay folders::

    [sweep]
    name = "redirection"

    [[grid]]
    rooms = ["square-5", "court"]     # built-in names, square-N, rect-WxH or plan .json files
    controllers = ["all"]             # or names from redirect/registry.py CONTROLLERS
    limits = ["dissertation", "imperceptible"]
    resets = ["2:1"]
    walkers = ["toolkit"]
    path = "random"                   # sim/paths.py kinds
    length_m = 400.0
    paths = 20                        # seeds seed, seed + 1, ... seed + paths - 1
    seed = 0
    beams = 271                       # laser beams for the controllers that read the scan
    reset_buffer_m = 0.5

    [[replay]]
    folder = "runs"                   # every recorded session (RUN/session) in this folder

Every walk is one :class:`WalkTask`; its ``walk_id`` names its parameters, so a
rerun recognises the walks it has already done whatever the order. A file with a
syntax error, an unknown key, room, controller, limits preset, reset, walker or
path raises one :class:`~freewalk.errors.ConfigError` naming the file and line.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from freewalk.errors import ConfigError, FreewalkError

SPEC_KEYS = {"sweep", "grid", "replay"}
SWEEP_KEYS = {"name", "description"}
GRID_DEFAULTS: dict[str, Any] = {
    "rooms": None,  # required
    "controllers": ["all"],
    "limits": ["dissertation"],
    "resets": ["2:1"],
    "walkers": ["toolkit"],
    "path": "random",
    "length_m": 400.0,
    "paths": 1,
    "seed": 0,
    "beams": 1081,
    "reset_buffer_m": 0.5,
}
REPLAY_KEYS = {"folder"}


@dataclass(frozen=True)
class WalkTask:
    """One walk: a simulated redirected walk, or the replay of a recorded session."""

    kind: str  # "simulate" | "replay"
    room: str = ""
    controller: str = ""
    limits: str = ""
    reset: str = ""
    walker: str = ""
    path: str = ""
    length_m: float = 0.0
    beams: int = 0
    reset_buffer_m: float = 0.0
    seed: int = 0
    run_dir: str = ""  # replay: the run folder

    @property
    def walk_id(self) -> str:
        """The walk's parameters as one stable key (the Parquet row key, the Dask task key)."""
        if self.kind == "replay":
            return f"replay|{self.run_dir}"
        return (
            f"sim|{self.room}|{self.controller}|{self.limits}|{self.reset}|{self.walker}|"
            f"{self.path}|{self.length_m:g}m|{self.beams}b|{self.reset_buffer_m:g}buf|s{self.seed}"
        )


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep: its name, source file and walks in file order."""

    name: str
    source: str
    tasks: tuple[WalkTask, ...]


class _Locator:
    """Finds the line of a key or a value inside the n-th table of a TOML text."""

    def __init__(self, text: str) -> None:
        self.lines = text.splitlines()

    def block(self, table: str, index: int) -> tuple[int, int]:
        """(first, last) 0-based line numbers of the index-th [table] / [[table]]."""
        header = re.compile(rf"^\s*\[\[?\s*{re.escape(table)}\s*\]\]?\s*(#.*)?$")
        starts = [i for i, ln in enumerate(self.lines) if header.match(ln)]
        if index >= len(starts):
            return 0, len(self.lines) - 1
        first = starts[index]
        last = len(self.lines) - 1
        for j in range(first + 1, len(self.lines)):
            if re.match(r"^\s*\[", self.lines[j]):
                last = j - 1
                break
        return first, last

    def line_of(self, table: str, index: int, key: str, value: str | None = None) -> int:
        """1-based line of ``key = ...`` (or of the value's text) in that table, else its header."""
        first, last = self.block(table, index) if table else (0, len(self.lines) - 1)
        key_re = re.compile(rf"^\s*{re.escape(key)}\s*=")
        for i in range(first, last + 1):
            ln = self.lines[i]
            if value is not None and (f'"{value}"' in ln or f"'{value}'" in ln):
                return i + 1
        for i in range(first, last + 1):
            if key_re.match(self.lines[i]):
                return i + 1
        return first + 1


def _as_list(value: Any, key: str) -> list[Any]:
    return list(value) if isinstance(value, list) else [value]


def _check_names(
    values: list[Any], key: str, check: Any, where: tuple[str, int], loc: _Locator, source: str
) -> None:
    for v in values:
        try:
            check(v)
        except FreewalkError as exc:
            line = loc.line_of(where[0], where[1], key, str(v))
            raise ConfigError(f"{source}:{line}: {key}: {_bare(exc)}") from None


def _bare(exc: Exception) -> str:
    """An error's message without the path prefix some errors carry."""
    text = str(exc)
    return text.split(": ", 1)[1] if text.startswith("<") and ": " in text else text


def _controllers(values: list[Any]) -> list[str]:
    from freewalk.redirect.registry import CONTROLLERS

    out: list[str] = []
    for v in values:
        out.extend(CONTROLLERS if v == "all" else [str(v)])
    return out


def _check_controller(name: str) -> None:
    from freewalk.redirect.registry import CONTROLLERS

    if name not in CONTROLLERS:
        raise ConfigError(f"unknown controller '{name}'; choose one of {', '.join(CONTROLLERS)}")


def _check_room(name: str) -> None:
    from freewalk.logs.rooms import load_room

    load_room(str(name))


def _check_limits(name: str) -> None:
    from freewalk.redirect.limits import get_limits

    get_limits(str(name))


def _check_reset(name: str) -> None:
    from freewalk.redirect.resets import ResetConfig

    ResetConfig(kind=str(name))


def _check_walker(name: str) -> None:
    from freewalk.sim.walkers import make_walker

    make_walker(str(name))


def _check_path(name: str) -> None:
    from freewalk.sim.paths import make_path

    make_path(str(name), 10.0)


def _grid_tasks(grid: dict[str, Any], index: int, loc: _Locator, source: str) -> list[WalkTask]:
    where = ("grid", index)
    for key in grid:
        if key not in GRID_DEFAULTS:
            line = loc.line_of("grid", index, key)
            known = ", ".join(GRID_DEFAULTS)
            raise ConfigError(f"{source}:{line}: unknown key '{key}' in [[grid]]; keys: {known}")
    g = {**GRID_DEFAULTS, **grid}
    if g["rooms"] is None:
        line = loc.line_of("grid", index, "rooms")
        raise ConfigError(f"{source}:{line}: [[grid]] needs 'rooms'")
    rooms = [str(r) for r in _as_list(g["rooms"], "rooms")]
    controllers = _controllers(_as_list(g["controllers"], "controllers"))
    limits = [str(v) for v in _as_list(g["limits"], "limits")]
    resets = [str(v) for v in _as_list(g["resets"], "resets")]
    walkers = [str(v) for v in _as_list(g["walkers"], "walkers")]
    _check_names(rooms, "rooms", _check_room, where, loc, source)
    _check_names(controllers, "controllers", _check_controller, where, loc, source)
    _check_names(limits, "limits", _check_limits, where, loc, source)
    _check_names(resets, "resets", _check_reset, where, loc, source)
    _check_names(walkers, "walkers", _check_walker, where, loc, source)
    _check_names([g["path"]], "path", _check_path, where, loc, source)
    numbers: dict[str, Any] = {}
    for key, kind, low in (
        ("paths", int, 1),
        ("seed", int, 0),
        ("beams", int, 3),
        ("length_m", float, 0.0),
        ("reset_buffer_m", float, 0.0),
    ):
        v = g[key]
        ok = isinstance(v, int | float) and not isinstance(v, bool)
        if kind is int:
            ok = ok and isinstance(v, int)
        if not ok or v < low or (key == "length_m" and v <= 0):
            line = loc.line_of("grid", index, key)
            raise ConfigError(f"{source}:{line}: {key} must be a number >= {low}, got {v!r}")
        numbers[key] = kind(v)
    return [
        WalkTask(
            kind="simulate",
            room=room,
            controller=ctrl,
            limits=lim,
            reset=reset,
            walker=walker,
            path=str(g["path"]),
            length_m=numbers["length_m"],
            beams=numbers["beams"],
            reset_buffer_m=numbers["reset_buffer_m"],
            seed=numbers["seed"] + i,
        )
        for room in rooms
        for lim in limits
        for ctrl in controllers
        for reset in resets
        for walker in walkers
        for i in range(numbers["paths"])
    ]


def _replay_tasks(
    entry: dict[str, Any], index: int, loc: _Locator, source: str, base: Path
) -> list[WalkTask]:
    for key in entry:
        if key not in REPLAY_KEYS:
            line = loc.line_of("replay", index, key)
            raise ConfigError(f"{source}:{line}: unknown key '{key}' in [[replay]]; keys: folder")
    if "folder" not in entry:
        raise ConfigError(
            f"{source}:{loc.line_of('replay', index, 'folder')}: [[replay]] needs 'folder'"
        )
    folder = Path(str(entry["folder"]))
    # Absolute: a worker on another machine has another working directory.
    folder = (folder if folder.is_absolute() else base / folder).resolve()
    if not folder.is_dir():
        line = loc.line_of("replay", index, "folder")
        raise ConfigError(f"{source}:{line}: no such folder {folder}")
    runs = sorted(p.parent for p in folder.glob("*/session") if p.is_dir())
    if (folder / "session").is_dir():
        runs.insert(0, folder)
    if not runs:
        line = loc.line_of("replay", index, "folder")
        raise ConfigError(f"{source}:{line}: no recorded session (RUN/session) in {folder}")
    return [WalkTask(kind="replay", run_dir=str(r)) for r in runs]


def parse_spec(text: str, source: str = "<sweep>", base: Path | None = None) -> SweepSpec:
    """Parse and check a sweep file's text; ConfigError names the file and line."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"at line (\d+)", str(exc))
        where = f"{source}:{m.group(1)}" if m else source
        raise ConfigError(f"{where}: not valid TOML ({exc})") from None
    loc = _Locator(text)
    for key in doc:
        if key not in SPEC_KEYS:
            line = loc.line_of("", 0, key)
            for i, ln in enumerate(loc.lines):
                if re.match(rf"^\s*\[\[?\s*{re.escape(key)}\s*\]", ln):
                    line = i + 1
                    break
            raise ConfigError(
                f"{source}:{line}: unknown key '{key}'; a sweep has [sweep], [[grid]], [[replay]]"
            )
    head = doc.get("sweep", {})
    for key in head:
        if key not in SWEEP_KEYS:
            line = loc.line_of("sweep", 0, key)
            raise ConfigError(f"{source}:{line}: unknown key '{key}' in [sweep]; keys: name")
    grids, replays = doc.get("grid", []), doc.get("replay", [])
    if isinstance(grids, dict) or isinstance(replays, dict):
        raise ConfigError(f"{source}: write [[grid]] and [[replay]] (arrays of tables)")
    base = base if base is not None else Path(".")
    tasks: list[WalkTask] = []
    for i, g in enumerate(grids):
        tasks += _grid_tasks(g, i, loc, source)
    for i, r in enumerate(replays):
        tasks += _replay_tasks(r, i, loc, source, base)
    if not tasks:
        raise ConfigError(f"{source}: the sweep has no walks (add a [[grid]] or [[replay]])")
    ids = [t.walk_id for t in tasks]
    unique = list(dict.fromkeys(ids))
    if len(unique) != len(ids):
        tasks = list({t.walk_id: t for t in tasks}.values())  # the same walk listed twice
    return SweepSpec(
        name=str(head.get("name", Path(source).stem)), source=source, tasks=tuple(tasks)
    )


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep file (replay folders relative to the current directory)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: no such sweep file")
    return parse_spec(p.read_text(encoding="utf-8"), source=str(p))
