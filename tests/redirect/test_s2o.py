"""Steer-to-orbit (RDWT/OpenRDW): orbit radius and the candidate targets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.logs.rooms import load_room
from freewalk.redirect.base import Observation, RoomBoundary
from freewalk.redirect.registry import make_controller
from freewalk.redirect.s2o import S2OController

from .helpers import motion


def test_orbit_radius_rule() -> None:
    c = make_controller("s2o", "imperceptible", load_room("square-20"))
    assert isinstance(c, S2OController)
    assert c.orbit_radius_m(RoomBoundary.from_plan(load_room("square-20"))) == 5.0
    assert c.orbit_radius_m(RoomBoundary.from_plan(load_room("square-10"))) == 2.0
    assert c.orbit_radius_m(RoomBoundary.from_plan(load_room("rect-8x30"))) == pytest.approx(1.6)


def test_targets_lie_on_the_orbit() -> None:
    room = RoomBoundary.from_plan(load_room("square-20"))
    c = make_controller("s2o", "imperceptible", room)
    assert isinstance(c, S2OController)
    for xy in ([10.0, 12.0], [2.0, 2.0], [18.0, 10.0]):
        t = c.target(np.array(xy), 0.3, room)
        assert np.hypot(*(t - room.center_xy)) == pytest.approx(5.0)
    # Outside the orbit, the targets are the tangent points.
    p = np.array([10.0, 1.0])
    t = c.target(p, 0.0, room)
    assert np.dot(t - room.center_xy, t - p) == pytest.approx(0.0, abs=1e-9)


def test_steers_toward_the_chosen_candidate() -> None:
    room = load_room("square-20")
    c = make_controller("s2o", "imperceptible", room)
    s = None
    for _ in range(200):
        s = c.step(motion(1.0), Observation(T_map_base=np.array([10.0, 1.0, 0.0])))
    assert s is not None and s.target_rad is not None
    assert math.copysign(1, s.injected_yaw_rate_rad_s) == math.copysign(1, s.target_rad)
