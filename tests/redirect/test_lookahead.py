"""lookahead: its map tables, the steering it picks, its reset, other walkers, the limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.logs.rooms import load_room
from freewalk.redirect.base import Observation, RoomBoundary
from freewalk.redirect.limits import get_limits
from freewalk.redirect.lookahead import (
    LookaheadConfig,
    LookaheadController,
    arc_point,
    build_tables,
    build_turn_policy,
    free_walks_from,
    turn_stretch,
)
from freewalk.redirect.registry import make_controller
from freewalk.sim.multi import simulate_multi
from freewalk.sim.paths import make_path
from freewalk.sim.rdw import SimConfig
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


def test_turn_stretch_is_the_real_turn_per_virtual_turn_the_limits_allow() -> None:
    # 90 deg/s in place: +30 deg/s with the turn (cap), -18 deg/s against it (0.2 x 90).
    lo, hi = turn_stretch(LIM, 90.0)
    assert lo == pytest.approx(90.0 / 108.0)
    assert hi == pytest.approx(90.0 / 60.0)


def test_expected_free_walk_is_short_facing_a_near_wall_and_long_facing_the_room() -> None:
    cfg = LookaheadConfig(reset_weight_expected=1.0)
    tb = build_tables(ROOM, LIM, 0.5, cfg)
    i, j = tb.index(1.0, 5.0)
    into_wall = tb.expected[i, j, tb.heading_index(math.pi)]
    into_room = tb.expected[i, j, tb.heading_index(0.0)]
    assert into_wall < 2.5 < 5.0 < into_room  # (a segment may end before the wall)
    assert np.all(tb.expected >= 0.0) and np.all(np.isfinite(tb.expected))


def _fixed_turn_value(v: np.ndarray, stretch: float, d: float, steps: int) -> np.ndarray:
    """The end value of a turn that always injects one way (the DP's recursion, no choice)."""
    n_h = v.shape[-1]
    bins = (math.pi / steps) / (2 * math.pi / n_h)
    g = v
    for m in reversed(range(steps)):
        z = 1.0 / (steps - m)
        w = z * v + (1.0 - z) * g
        f = math.floor(d * stretch * bins)
        t = d * stretch * bins - f
        g = (1 - t) * np.roll(w, -f, axis=-1) + t * np.roll(w, -(f + 1), axis=-1)
    return g


def test_turn_policy_is_at_least_as_good_as_always_injecting_one_way() -> None:
    rng = np.random.default_rng(0)
    v = rng.uniform(0.0, 10.0, size=(3, 2, 36))
    stretch = turn_stretch(LIM, 90.0)
    policy, g0 = build_turn_policy(v, stretch, 18)
    assert policy.shape == (2, 18, 3, 2, 36) and set(np.unique(policy)) <= {-1, 1}
    for s in stretch:
        fixed = 0.5 * (_fixed_turn_value(v, s, 1.0, 18) + _fixed_turn_value(v, s, -1.0, 18))
        assert np.all(g0 >= fixed - 1e-9)
    assert np.all(g0 <= v.max() + 1e-9)


def test_turn_policy_steers_a_turn_toward_the_room() -> None:
    # Next to the west wall facing the room (east), a turn of either side heads round toward
    # the wall: the policy damps it (injects against it) at its start.
    c = LookaheadController(LIM, ROOM, LookaheadConfig(turn_policy=True))
    obs = Observation(T_map_base=np.array([1.0, 5.0, 0.0]))
    rate = c.step(motion(0.0, 90.0, heading=0.0), obs).injected_yaw_rate_rad_s
    c.reset_state()
    right = c.step(motion(0.0, -90.0, heading=0.0), obs).injected_yaw_rate_rad_s
    assert right > 0.0
    assert rate < 0.0
    assert abs(rate) <= LIM.allowed_rate_rad_s(0.0, math.radians(90.0), -1.0) + 1e-12


def test_free_walks_marched_from_a_pose_match_the_tables_at_cell_centres() -> None:
    tb = build_tables(ROOM, LIM, 0.5, LookaheadConfig())
    hs = 2 * math.pi * np.arange(tb.best.shape[2]) / tb.best.shape[2]
    for x, y in ((5.0, 5.0), (2.0, 7.5), (8.6, 1.4)):
        i, j = tb.index(x, y)
        cx, cy = tb.x0 + tb.cell_m * (i + 0.5), tb.y0 + tb.cell_m * (j + 0.5)
        assert free_walks_from(tb, cx, cy, hs, 12.0) == pytest.approx(tb.free[:, i, j], abs=1e-6)


def test_the_reset_at_a_wall_faces_a_long_walk_by_the_approach_rule() -> None:
    # Inside the buffer, walking away from the wall, the approach rule still walks (the
    # threshold rule's tables give 0 there); the reset then faces across the room.
    tb = build_tables(ROOM, LIM, 0.5, LookaheadConfig())
    hs = np.array([0.0, math.pi / 2, math.pi])
    free = free_walks_from(tb, 0.45, 5.0, hs, 12.0, approach=True)
    straight = free[len(tb.curvatures) // 2]
    assert straight[0] > 8.0  # east, across the room: 10 - 0.45 - 0.6
    assert straight[2] == 0.0  # west, into the wall
    c = LookaheadController(LIM, ROOM, LookaheadConfig(reset_exact=True, reset_rule="approach"))
    st = c.step(
        motion(1.0, 0.0, heading=math.pi), Observation(T_map_base=np.array([0.45, 5.0, math.pi]))
    )
    assert st.reset is not None and math.cos(math.pi + st.reset.turn_rad) > 0.5


def test_the_next_reset_has_most_room_from_a_corner() -> None:
    tb = build_tables(ROOM, LIM, 0.5, LookaheadConfig(weight_next=0.5))
    assert tb.reset_room is not None and tb.next_room is not None
    corner, middle = tb.reset_room[tb.index(0.6, 0.6)], tb.reset_room[tb.index(5.0, 5.0)]
    assert corner > 10.0 > middle  # the diagonal against half of one
    assert np.all(tb.next_room >= 0.0) and np.all(np.isfinite(tb.next_room))


def test_a_walker_predicted_ahead_is_an_obstacle_for_the_reset_and_the_walk() -> None:
    cfg = LookaheadConfig(others_as_walls=True, reset_weight_user=4.0)
    c = LookaheadController(LIM, ROOM, cfg)
    # At the west wall; another walker stands 2 m east of the reset point: the reset
    # does not face them.
    obs = Observation(
        T_map_base=np.array([0.45, 5.0, math.pi]),
        others_xy=np.array([[2.5, 5.0]]),
        others_velocity_xy=np.array([[0.0, 0.0]]),
    )
    st = c.step(motion(1.0, 0.0, heading=math.pi), obs)
    assert st.reset is not None
    heading = math.pi + st.reset.turn_rad
    assert abs(math.sin(heading)) > 0.3  # away from the wall, but not straight at them
    # Walking east at (3, 5): alone it curves right (left and right are equal, the first
    # wins); a walker standing 3 m ahead, 0.8 m to the right, makes it curve left.
    alone = Observation(T_map_base=np.array([3.0, 5.0, 0.0]))
    assert c.step(motion(1.0, 0.0, heading=0.0), alone).gains["curvature"] < 0.0
    obs = Observation(
        T_map_base=np.array([3.0, 5.0, 0.0]),
        others_xy=np.array([[6.0, 4.2]]),
        others_velocity_xy=np.array([[0.0, 0.0]]),
    )
    assert c.step(motion(1.0, 0.0, heading=0.0), obs).gains["curvature"] > 0.0


def test_four_walkers_with_lookahead_never_touch_and_keep_to_the_limits() -> None:
    plan = load_room("square-9")
    ctrls = [make_controller("lookahead", "imperceptible", plan) for _ in range(4)]
    assert all(c.config.others_as_walls for c in ctrls)  # the default
    paths = [make_path("random", 80.0, seed=500 + k) for k in range(4)]
    r = simulate_multi(plan, ctrls, paths, config=SimConfig(laser_beams=31), seed=5)
    assert r.contacts == 0
    assert sum(m["limit_violations"] for m in r.walkers) == 0
    assert all(m["virtual_distance_m"] > 70.0 for m in r.walkers)
    assert sum(m["person_resets"] for m in r.walkers) > 0  # they did meet
