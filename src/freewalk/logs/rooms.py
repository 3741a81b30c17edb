"""Built-in rooms and the floor-plan JSON format.

Built in (JSON files beside this module): ``ballroom`` (48 x 15 m, the
dissertation's Barbara McNitt Ballroom, Ch. VI-C), ``court`` (a 22 x 35 m
basketball court, the walkable area, inside a 28 x 41 m gym hall with folded
bleachers), ``hive`` (a plain 20 x 14 m rectangular tracked hall, Ch. IV: the
dissertation gives no size, so this one is an assumption), ``corridor``
(2.5 x 60 m), ``office`` (two 6 x 5 m rooms joined by a 0.9 m doorway, with
furniture) and ``l-shaped`` (20 x 20 m with a 10 x 10 m quarter missing).
``square-N`` and ``rect-WxH`` make empty rooms of any size in metres, and any
other spec is read as a path to a floor-plan JSON file::

    {"name": "lab", "units": "m", "frame": "map",
     "walls": [[0, 0], [8, 0], [8, 6], [0, 6]],
     "obstacles": [[[1, 1], [2, 1], [2, 2], [1, 2]]],
     "area": null, "description": "..."}
"""

from __future__ import annotations

import json
import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from freewalk.errors import RoomError
from freewalk.world.floorplan import FloorPlan, check_polygon

BUILTIN_ROOMS = (
    "ballroom",
    "court",
    "hive",
    "corridor",
    "office",
    "l-shaped",
    "square-10-furnished",
    "l-shaped-furnished",
)
_SQUARE = re.compile(r"^square-(\d+(?:\.\d+)?)$")
_RECT = re.compile(r"^rect-(\d+(?:\.\d+)?)x(\d+(?:\.\d+)?)$")


def rectangle(width_m: float, height_m: float, x0: float = 0.0, y0: float = 0.0) -> np.ndarray:
    """The counter-clockwise rectangle [x0, x0 + w] x [y0, y0 + h]."""
    return np.array(
        [[x0, y0], [x0 + width_m, y0], [x0 + width_m, y0 + height_m], [x0, y0 + height_m]],
        dtype=float,
    )


def room_names() -> list[str]:
    """Every name ``load_room`` accepts, with the two size patterns."""
    return [*BUILTIN_ROOMS, "square-N", "rect-WxH"]


def load_room(spec: str) -> FloorPlan:
    """A floor plan by built-in name, ``square-N``, ``rect-WxH`` or JSON file path."""
    if m := _SQUARE.match(spec):
        n = float(m.group(1))
        return _sized(f"square-{m.group(1)}", n, n)
    if m := _RECT.match(spec):
        return _sized(spec, float(m.group(1)), float(m.group(2)))
    if spec in BUILTIN_ROOMS:
        text = resources.files("freewalk.logs").joinpath(f"rooms/{spec}.json").read_text()
        return room_from_json(text, source=f"<built-in room {spec}>")
    path = Path(spec)
    if path.suffix == ".json" or path.exists():
        if not path.is_file():
            raise RoomError("no such floor-plan file", path=path)
        return room_from_json(path.read_text(encoding="utf-8"), source=str(path))
    raise RoomError(
        f"unknown room '{spec}'; choose one of {', '.join(room_names())} "
        "or give a floor-plan .json file"
    )


def _sized(name: str, w: float, h: float) -> FloorPlan:
    if w <= 0 or h <= 0:
        raise RoomError(f"room '{name}' must have a positive size")
    return FloorPlan(name=name, walls=rectangle(w, h), description=f"empty {w:g} x {h:g} m room")


def _polygon(obj: Any, what: str, source: str) -> np.ndarray:
    try:
        arr = np.asarray(obj, dtype=float)
    except (TypeError, ValueError) as exc:
        raise RoomError(f"{what} is not a list of [x, y] numbers", path=source) from exc
    return check_polygon(arr, what, source)


def room_from_json(text: str, source: str = "<room>") -> FloorPlan:
    """Parse and validate a floor plan; RoomError names the source and what is wrong."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise RoomError(f"not valid JSON ({exc.msg})", path=source, line=exc.lineno) from exc
    if not isinstance(obj, dict) or "walls" not in obj:
        raise RoomError("a floor plan is a JSON object with a 'walls' polygon", path=source)
    if obj.get("units", "m") != "m":
        raise RoomError(f"units must be 'm', not {obj.get('units')!r}", path=source)
    walls = _polygon(obj["walls"], "walls", source)
    obstacles = tuple(
        _polygon(o, f"obstacle {i}", source) for i, o in enumerate(obj.get("obstacles") or [])
    )
    area = None if obj.get("area") is None else _polygon(obj["area"], "area", source)
    return FloorPlan(
        name=str(obj.get("name", Path(source).stem)),
        walls=walls,
        obstacles=obstacles,
        area=area,
        description=str(obj.get("description", "")),
    )


def room_to_json(plan: FloorPlan) -> str:
    """The JSON text of a floor plan (round-trips through room_from_json)."""
    return json.dumps(
        {
            "name": plan.name,
            "units": "m",
            "frame": "map",
            "walls": plan.walls.tolist(),
            "obstacles": [o.tolist() for o in plan.obstacles],
            "area": None if plan.area is None else plan.area.tolist(),
            "description": plan.description,
        },
        indent=1,
    )
