"""ICP of a line map against a point scan, and the escape."""

from dataclasses import replace

import numpy as np

from freewalk.logs.rooms import load_room
from freewalk.mapping.escape import LINE_ESCAPE
from freewalk.mapping.line_icp import (
    LineIcpConfig,
    SegmentIndex,
    match_line_map,
    match_with_escape,
    residual_at,
)
from freewalk.sim.laser import LaserConfig, SimulatedLaser

EXACT = LaserConfig(sigma_near_m=0.0, sigma_far_m=0.0)


def test_recovers_a_known_pose_exactly_without_noise() -> None:
    plan = load_room("office")
    T = np.array([3.0, 2.5, 0.4])
    pts = SimulatedLaser(plan, EXACT).scan(0.0, T).points_xy()
    no_prior = LineIcpConfig(prior_sigma_m=1e9, prior_sigma_rad=1e9)
    res = match_line_map(
        pts, SegmentIndex(plan.segments), T + np.array([0.1, -0.1, 0.03]), no_prior
    )
    assert res.ok and res.converged
    np.testing.assert_allclose(res.T_target_source, T, atol=1e-6)
    # the weak prior on the guess pulls by a negligible amount where the map constrains
    res = match_line_map(pts, SegmentIndex(plan.segments), T + np.array([0.1, -0.1, 0.03]))
    np.testing.assert_allclose(res.T_target_source, T, atol=1e-4)


def test_degenerate_direction_keeps_the_guess() -> None:
    plan = load_room("corridor")
    T = np.array([30.0, 1.25, 0.0])
    pts = SimulatedLaser(plan, EXACT).scan(0.0, T).points_xy()
    walls = plan.segments[np.abs(plan.segments[:, 1] - plan.segments[:, 3]) < 1e-9]
    walls = walls[np.hypot(walls[:, 2] - walls[:, 0], walls[:, 3] - walls[:, 1]) > 10]
    guess = T + np.array([0.4, 0.05, 0.0])  # 0.4 m along the corridor: unobservable
    res = match_line_map(pts, SegmentIndex(walls), guess)
    assert res.ok
    assert abs(res.T_target_source[0] - guess[0]) < 1e-3  # along: the guess is kept
    assert abs(res.T_target_source[1] - T[1]) < 1e-3  # across: corrected


def test_noisy_pose_within_millimetres() -> None:
    plan = load_room("court")
    rng = np.random.default_rng(1)
    laser = SimulatedLaser(plan, seed=2)
    idx = SegmentIndex(plan.segments)
    for _ in range(5):
        T = np.array([rng.uniform(4, 24), rng.uniform(4, 37), rng.uniform(-3, 3)])
        start = T + np.array([0.2, 0.1, -0.05])
        res = match_line_map(laser.scan(0.0, T).points_xy(), idx, start)
        assert res.ok
        assert np.hypot(*(res.T_target_source[:2] - T[:2])) < 0.01


def test_too_few_points_is_a_failed_match_not_garbage() -> None:
    plan = load_room("square-10")
    res = match_line_map(
        np.array([[1.0, 1.0], [2.0, 2.0]]), SegmentIndex(plan.segments), [5.0, 5.0, 0.0]
    )
    assert not res.ok and "too few" in res.reason
    np.testing.assert_allclose(res.T_target_source, [5.0, 5.0, 0.0])
    empty = match_line_map(np.ones((50, 2)), SegmentIndex(np.empty((0, 4))), [0, 0, 0])
    assert not empty.ok


def test_escape_leaves_a_rotational_local_minimum() -> None:
    plan = load_room("rect-12x8")
    T = np.array([6.0, 4.0, 0.0])
    pts = SimulatedLaser(plan, EXACT).scan(0.0, T).points_xy()
    idx = SegmentIndex(plan.segments)
    start = T + np.array([0.0, 0.0, np.deg2rad(40.0)])  # rotated far: plain ICP settles wrong
    plain = match_line_map(pts, idx, start)
    best, restarts = match_with_escape(
        pts, idx, start, escape=replace(LINE_ESCAPE, kick_rad=np.deg2rad(20.0))
    )
    assert restarts >= 1
    assert (
        residual_at(pts, idx, best.T_target_source).mean_distance_m
        <= residual_at(pts, idx, plain.T_target_source).mean_distance_m
    )
    np.testing.assert_allclose(best.T_target_source, T, atol=1e-3)
