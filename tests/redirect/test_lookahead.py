"""lookahead: its map tables, the steering it picks, its reset, other walkers, the limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.redirect.base import Observation, RoomBoundary
from freewalk.redirect.limits import get_limits
from freewalk.redirect.lookahead import (
    LookaheadConfig,
    LookaheadController,
    arc_point,
    build_tables,
)
from tests.redirect.helpers import motion

ROOM = RoomBoundary.from_polygon(np.array([[0, 0], [10, 0], [10, 10], [0, 10]], dtype=float))
LIM = get_limits("imperceptible")


def test_arc_point_follows_the_curvature() -> None:
    x, y, h = arc_point(0.0, 0.0, 0.0, 1.0 / 2.0, math.pi * 2.0)  # half a circle of radius 2
    assert (x, y, h) == pytest.approx((0.0, 4.0, math.pi), abs=1e-9)


def test_free_walk_table_straight_ahead_is_the_distance_to_the_buffer() -> None:
    tb = build_tables(ROOM, LIM, 0.5, LookaheadConfig())
    i, j = tb.index(5.0, 5.0)
    straight = tb.free[len(tb.curvatures) // 2, i, j, tb.heading_index(0.0)]
    assert straight == pytest.approx(5.0 - 0.6 - 0.125, abs=0.2)  # cell centre 5.125, buffer+margin
    # Curving lets you walk further than straight from next to a wall, along it.
    i, j = tb.index(1.0, 5.0)
    h = tb.heading_index(math.pi / 2)
    assert tb.best[i, j, h] >= tb.free[len(tb.curvatures) // 2, i, j, h]
    assert tb.place[tb.index(5.0, 5.0)] > tb.place[tb.index(1.0, 1.0)]  # the centre is roomier


def test_walking_along_a_wall_steers_away_from_it() -> None:
    c = LookaheadController(LIM, ROOM)
    st = c.step(
        motion(1.0, 0.0, heading=math.pi / 2),
        Observation(T_map_base=np.array([1.0, 3.0, math.pi / 2])),
    )
    assert st.injected_yaw_rate_rad_s < 0.0  # the west wall is on the left: steer right
    assert abs(st.injected_yaw_rate_rad_s) <= LIM.allowed_rate_rad_s(1.0, 0.0, -1.0) + 1e-12
    assert st.translation_gain == pytest.approx(1.26)
    nogain = LookaheadController(LIM, ROOM, LookaheadConfig(translation_gain=False))
    assert (
        nogain.step(
            motion(1.0, 0.0, heading=0.0), Observation(T_map_base=np.array([5.0, 5.0, 0.0]))
        ).translation_gain
        == 1.0
    )


def test_reset_faces_away_from_the_wall_into_open_space() -> None:
    c = LookaheadController(LIM, ROOM)
    st = c.step(motion(1.0, 0.0, heading=0.0), Observation(T_map_base=np.array([9.6, 5.0, 0.0])))
    assert st.reset is not None and st.reset.kind == "lookahead"
    assert math.cos(st.reset.turn_rad) < 0.0  # the new heading points back into the room


def test_turning_in_place_injects_at_most_the_allowance() -> None:
    c = LookaheadController(LIM, ROOM)
    st = c.step(motion(0.0, 90.0, heading=0.0), Observation(T_map_base=np.array([2.0, 2.0, 0.0])))
    assert abs(st.injected_yaw_rate_rad_s) in (
        pytest.approx(math.radians(30.0)),
        pytest.approx(math.radians(18.0)),
        0.0,
    )


def test_another_walker_ahead_triggers_a_reset_turning_away() -> None:
    c = LookaheadController(LIM, ROOM)
    obs = Observation(
        T_map_base=np.array([5.0, 5.0, 0.0]),
        others_xy=np.array([[5.8, 5.0]]),
        others_velocity_xy=np.array([[-1.0, 0.0]]),
    )
    st = c.step(motion(1.0, 0.0, heading=0.0), obs)
    assert st.reset is not None and st.reset.reason == "person ahead"
    assert math.cos(st.reset.turn_rad) < 0.0
