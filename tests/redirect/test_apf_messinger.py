"""Messinger et al. 2019 APF: boundary pieces, the force, proximity scaling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.logs.rooms import load_room, rectangle
from freewalk.redirect.apf_messinger import MessingerApfController, split_pieces
from freewalk.redirect.base import Observation, RoomBoundary
from freewalk.redirect.registry import make_controller
from freewalk.world.floorplan import FloorPlan

from .helpers import deg, motion


def test_pieces_are_short_and_normals_point_inward() -> None:
    box = np.array([[4.0, 4.0], [6.0, 4.0], [6.0, 5.5], [4.0, 5.5]])
    room = RoomBoundary.from_plan(FloorPlan("box", walls=rectangle(10.0, 8.0), obstacles=(box,)))
    pieces, normals = split_pieces(room, 1.0)
    lengths = np.hypot(pieces[:, 2] - pieces[:, 0], pieces[:, 3] - pieces[:, 1])
    assert np.all(lengths <= 1.0 + 1e-9)
    mids = 0.5 * (pieces[:, :2] + pieces[:, 2:])
    probe = mids + 0.05 * normals
    inside = np.array([room.contains(p) for p in probe])
    assert inside.all()
    assert len(pieces) == 10 + 8 + 10 + 8 + 2 + 2 + 2 + 2


def test_force_points_away_from_the_near_wall() -> None:
    room = load_room("square-10")
    c = make_controller("apf-messinger", "imperceptible", room)
    assert isinstance(c, MessingerApfController)
    f, dist, _ = c.force(np.array([1.0, 5.0]), RoomBoundary.from_plan(room))
    assert f[0] > 0.99
    assert dist == pytest.approx(1.0)


def test_proximity_scaling_is_computed_then_cut_to_the_limits() -> None:
    room = load_room("square-20")
    c = make_controller("apf-messinger", "imperceptible", room)
    near = c.step(motion(1.0), Observation(T_map_base=np.array([1.0, 10.0, math.pi / 2])))
    far = c.step(motion(1.0), Observation(T_map_base=np.array([7.0, 10.0, math.pi / 2])))
    r = 180 / math.pi / 7.5
    t_near, t_far = 1 - 1.0 / 7.5, 1 - 7.0 / 7.5
    # The published rule asks (1 - t) r + t M ...
    assert deg(near.gains["curvature"]) == pytest.approx((1 - t_near) * r + t_near * 15)
    assert deg(far.gains["curvature"]) == pytest.approx((1 - t_far) * r + t_far * 15, rel=1e-3)
    # ... beyond the 7.5 m radius at 1 m/s: the frame's allowance is what is injected.
    assert abs(deg(near.injected_yaw_rate_rad_s)) == pytest.approx(r)
    assert abs(deg(far.injected_yaw_rate_rad_s)) == pytest.approx(r)
    assert near.injected_yaw_rate_rad_s < 0  # wall on the left: steer right


def test_standing_still_gets_the_baseline_only() -> None:
    c = make_controller("apf-messinger", "imperceptible", load_room("square-20"))
    s = c.step(motion(0.0), Observation(T_map_base=np.array([1.0, 10.0, math.pi / 2])))
    assert abs(deg(s.injected_yaw_rate_rad_s)) == pytest.approx(1.0)
