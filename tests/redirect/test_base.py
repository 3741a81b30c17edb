"""The interface: the registry, the sign convention and the world rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.errors import ConfigError
from freewalk.geometry.se2 import se2_compose
from freewalk.logs.rooms import load_room
from freewalk.redirect.base import Controller, Observation, RoomBoundary, rotate_world_about_user
from freewalk.redirect.registry import CONTROLLERS, make_controller

from .helpers import motion, scan_from


@pytest.mark.parametrize("name", CONTROLLERS)
@pytest.mark.parametrize("limits", ["dissertation", "imperceptible"])
def test_every_controller_builds_and_steps(name: str, limits: str) -> None:
    srl = (lambda width_m: lambda x: np.zeros(3)) if name == "srl" else None
    c = make_controller(name, limits, load_room("square-10"), srl_policy=srl)
    assert isinstance(c, Controller)
    s = c.step(
        motion(1.0),
        Observation(scan=scan_from([0.0, 90.0], [5.0, 4.5]), T_map_base=np.array([5.0, 3.0, 0.2])),
    )
    assert math.isfinite(s.injected_yaw_rate_rad_s)
    c.reset_state()


def test_unknown_controller_and_missing_room() -> None:
    with pytest.raises(ConfigError, match="unknown controller"):
        make_controller("teleport")
    c = make_controller("s2c")
    with pytest.raises(ConfigError, match="needs the room"):
        c.step(motion(), Observation(T_map_base=np.zeros(3)))
    room = RoomBoundary.from_plan(load_room("square-10"))
    s = c.step(motion(), Observation(T_map_base=np.array([5.0, 3.0, 0.0]), room=room))
    assert s.injected_yaw_rate_rad_s > 0  # centre on the left


def test_world_rotation_keeps_the_position_and_turns_the_heading() -> None:
    T_vw_map = np.array([1.0, -2.0, 0.3])
    T_map_base = np.array([4.0, 5.0, 1.0])
    new = rotate_world_about_user(T_vw_map, T_map_base, math.radians(10))
    before = se2_compose(T_vw_map, T_map_base)
    after = se2_compose(new, T_map_base)
    assert after[:2] == pytest.approx(before[:2])
    assert after[2] == pytest.approx(before[2] - math.radians(10))


def test_room_boundary_queries() -> None:
    room = RoomBoundary.from_plan(load_room("l-shaped"))
    assert room.contains(np.array([5.0, 15.0]))
    assert not room.contains(np.array([15.0, 15.0]))  # the missing quarter
    d, _ = room.nearest(np.array([5.0, 15.0]))
    assert d == pytest.approx(5.0)
