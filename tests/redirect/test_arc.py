"""ARC: losses from physical vs virtual free distances, curving side, rotation gain, R2FD."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.redirect.arc import ArcController, free_distances
from freewalk.redirect.base import Observation, RoomBoundary
from freewalk.redirect.limits import get_limits
from freewalk.world.floorplan import FloorPlan
from tests.redirect.helpers import motion

ROOM = RoomBoundary.from_polygon(np.array([[0, 0], [10, 0], [10, 10], [0, 10]], dtype=float))


def test_free_distances_cast_from_the_pose() -> None:
    d = free_distances(
        ROOM.segments, np.array([2.0, 5.0, 0.0]), np.array([0.0, math.pi / 2, math.pi]), 30.0
    )
    assert d == pytest.approx([8.0, 5.0, 2.0])


def test_open_world_curves_toward_the_side_with_more_room() -> None:
    arc = ArcController(get_limits("imperceptible"), ROOM)
    # Walking north 1 m from the west wall: the left (west) has 1 m, the right 9 m.
    st = arc.step(
        motion(1.0, 0.0, heading=math.pi / 2),
        Observation(T_map_base=np.array([1.0, 5.0, math.pi / 2])),
    )
    assert st.injected_yaw_rate_rad_s == pytest.approx(-math.radians(7.639), rel=1e-3)
    assert st.translation_gain == pytest.approx(0.86)  # 5 m ahead vs 30 m virtual: slow down


def test_walled_world_aligned_means_no_redirection() -> None:
    arc = ArcController(get_limits("imperceptible"), ROOM)
    obs = Observation(
        T_map_base=np.array([5.0, 5.0, 0.0]),
        T_virtual_base=np.array([5.0, 5.0, 0.0]),
        virtual_world=ROOM,
    )  # the same room virtually: losses 0
    st = arc.step(motion(1.0, 0.0, heading=0.0), obs)
    assert st.injected_yaw_rate_rad_s == 0.0 and st.translation_gain == 1.0


def test_turning_gain_is_smoothed_toward_067_or_124_and_clamped() -> None:
    arc = ArcController(get_limits("dissertation"), ROOM)
    obs = Observation(T_map_base=np.array([3.0, 5.0, 0.0]))
    rates = [
        arc.step(motion(0.0, 90.0, heading=0.0), obs).injected_yaw_rate_rad_s for _ in range(3)
    ]
    # First frame: loss "rose" from -1 -> g = 0.875 + 0.125 x 0.67; injection (1 - g) w > 0.
    assert rates[0] == pytest.approx((1 - (0.875 + 0.125 * 0.67)) * math.radians(90.0), rel=1e-6)
    assert all(abs(r) <= 0.2 * math.radians(90.0) + 1e-12 for r in rates)


def test_r2fd_faces_away_and_matches_the_virtual_distance() -> None:
    arc = ArcController(get_limits("imperceptible"), ROOM)
    virtual = RoomBoundary.from_plan(
        FloorPlan(name="v", walls=np.array([[-1, -3], [4, -3], [4, 3], [-1, 3]], float))
    )
    obs = Observation(
        T_map_base=np.array([9.7, 5.0, 0.0]),
        T_virtual_base=np.array([0.0, 0.0, 0.0]),
        virtual_world=virtual,
    )  # virtual free distance ahead: 4 m
    st = arc.step(motion(1.0, 0.0, heading=0.0), obs)
    assert st.reset is not None and st.reset.kind == "r2fd"
    h = st.reset.turn_rad
    assert math.cos(h) < 0.0  # away from the east wall
    d = free_distances(ROOM.segments, np.array([9.7, 5.0, 0.0]), np.array([h]), math.inf)[0]
    assert abs(d - 4.0) < 1.5  # the closest of 20 headings to 4 m
