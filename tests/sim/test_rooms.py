from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from freewalk.errors import RoomError
from freewalk.logs.rooms import BUILTIN_ROOMS, load_room, room_from_json, room_to_json
from freewalk.world.floorplan import polygon_area


@pytest.mark.parametrize("name", BUILTIN_ROOMS)
def test_builtin_rooms_load_and_round_trip(name: str) -> None:
    plan = load_room(name)
    assert polygon_area(plan.walls) > 0
    assert plan.contains([plan.center])[0] or name == "office"
    back = room_from_json(room_to_json(plan))
    assert np.array_equal(back.walls, plan.walls)
    assert len(back.obstacles) == len(plan.obstacles)


def test_sizes() -> None:
    assert load_room("ballroom").bounds == (0, 0, 48, 15)
    court = load_room("court")
    area = court.walk_area
    assert np.ptp(area[:, 0]) == 22 and np.ptp(area[:, 1]) == 35
    assert load_room("corridor").bounds == (0, 0, 60, 2.5)
    assert load_room("square-7.5").bounds == (0, 0, 7.5, 7.5)
    assert load_room("rect-4x9").bounds == (0, 0, 4, 9)


def test_office_doorway_is_0_9_m() -> None:
    office = load_room("office")
    ys = np.linspace(0.01, 4.99, 500)
    free = office.contains(np.column_stack([np.full_like(ys, 6.075), ys]))
    assert np.isclose(free.sum() * (ys[1] - ys[0]), 0.9, atol=0.02)


def test_distance_to_boundary() -> None:
    sq = load_room("square-10")
    assert np.allclose(sq.distance_to_boundary([[5, 5], [1, 5], [9.5, 9.5]]), [5, 1, 0.5])


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("not json", "not valid JSON"),
        ('{"name": "x"}', "'walls'"),
        ('{"walls": []}', "at least 3"),
        ('{"walls": [[0,0],[1,1],[2,2]]}', "zero area"),
        ('{"walls": [[0,0],[2,2],[2,0],[0,2]]}', "intersects itself"),
        ('{"walls": [[0,0],[1,0],[1,"a"]]}', "not a list of"),
        ('{"walls": [[0,0],[1,0],[1,1]], "units": "ft"}', "units"),
    ],
)
def test_bad_room_files(tmp_path: Path, text: str, fragment: str) -> None:
    f = tmp_path / "room.json"
    f.write_text(text)
    with pytest.raises(RoomError, match=fragment) as info:
        load_room(str(f))
    assert str(f) in str(info.value)


def test_unknown_room_names_choices() -> None:
    with pytest.raises(RoomError, match="ballroom"):
        load_room("nowhere")


def test_clockwise_polygon_is_reoriented(tmp_path: Path) -> None:
    f = tmp_path / "cw.json"
    f.write_text(json.dumps({"walls": [[0, 0], [0, 4], [4, 4], [4, 0]]}))
    assert polygon_area(load_room(str(f)).walls) > 0
