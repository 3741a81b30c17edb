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
from freewalk.logs.jsonfile import MAX_COORD_M, key_line, parse_json, read_json_text
from freewalk.world.floorplan import FloorPlan, check_polygon, points_in_polygon, polygon_edges
from freewalk.world.raycast import point_segment_distances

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
    try:
        exists = path.exists()
    except (OSError, ValueError):  # e.g. a NUL byte in the name
        exists = False
    if path.suffix == ".json" or exists:
        if not path.is_file():
            raise RoomError("no such floor-plan file", path=path)
        return room_from_json(read_json_text(path, RoomError, "floor-plan file"), source=str(path))
    raise RoomError(
        f"unknown room '{spec}'; choose one of {', '.join(room_names())} "
        "or give a floor-plan .json file"
    )


def _sized(name: str, w: float, h: float) -> FloorPlan:
    if w <= 0 or h <= 0:
        raise RoomError(f"room '{name}' must have a positive size")
    return FloorPlan(name=name, walls=rectangle(w, h), description=f"empty {w:g} x {h:g} m room")


def _polygon(obj: Any, what: str, source: str, line: int | None) -> np.ndarray:
    try:
        arr = np.asarray(obj, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise RoomError(f"{what} is not a list of [x, y] numbers", path=source, line=line) from exc
    if arr.ndim == 2 and np.any(np.abs(arr) > MAX_COORD_M):
        raise RoomError(
            f"{what} has a coordinate beyond +-{MAX_COORD_M:g} m", path=source, line=line
        )
    try:
        return check_polygon(arr, what, source)
    except RoomError as exc:  # the same message, with the line of the polygon's key
        raise RoomError(str(exc).removeprefix(f"{source}: "), path=source, line=line) from None


def _inside_walls(
    poly: np.ndarray, walls: np.ndarray, what: str, source: str, line: int | None
) -> None:
    """Every vertex of poly inside the walls or on them (within 1 mm)."""

    out = ~points_in_polygon(poly, walls)
    if np.any(out):
        near = point_segment_distances(poly[out], polygon_edges(walls)) <= 1e-3
        out[np.flatnonzero(out)[near]] = False
    if np.any(out):
        x, y = poly[int(np.flatnonzero(out)[0])]
        raise RoomError(
            f"{what} lies outside the walls (vertex ({x:g}, {y:g}))", path=source, line=line
        )


def room_from_json(text: str, source: str = "<room>") -> FloorPlan:
    """Parse and validate a floor plan; RoomError names the source and what is wrong."""
    obj = parse_json(text, source, RoomError)
    if not isinstance(obj, dict) or "walls" not in obj:
        raise RoomError("a floor plan is a JSON object with a 'walls' polygon", path=source)
    if obj.get("units", "m") != "m":
        raise RoomError(
            f"units must be 'm', not {obj.get('units')!r}",
            path=source,
            line=key_line(text, "units"),
        )
    walls = _polygon(obj["walls"], "walls", source, key_line(text, "walls"))
    obs_line = key_line(text, "obstacles")
    raw_obstacles = obj.get("obstacles") or []
    if not isinstance(raw_obstacles, list):
        raise RoomError(
            "'obstacles' must be a list of polygons, not "
            f"{type(raw_obstacles).__name__} {str(raw_obstacles)[:40]}",
            path=source,
            line=obs_line,
        )
    obstacles = tuple(
        _polygon(o, f"obstacle {i}", source, obs_line) for i, o in enumerate(raw_obstacles)
    )
    for i, o in enumerate(obstacles):
        _inside_walls(o, walls, f"obstacle {i}", source, obs_line)
    area_line = key_line(text, "area")
    area = None if obj.get("area") is None else _polygon(obj["area"], "area", source, area_line)
    if area is not None:
        _inside_walls(area, walls, "area", source, area_line)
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
