from __future__ import annotations

import numpy as np

from freewalk.logs.rooms import load_room
from freewalk.sim.laser import LaserConfig, SimulatedLaser


def test_utm30lx_geometry() -> None:
    scan = SimulatedLaser(load_room("square-10"), seed=0).scan(0.0, [5, 5, 0])
    assert scan.n_beams == 1081
    assert np.isclose(np.degrees(scan.angle_max_rad - scan.angle_min_rad), 270.0)
    assert np.isclose(scan.angles_rad()[540], 0.0)
    assert np.isclose(scan.time_increment_s * 1440, 0.025)


def test_true_ranges_in_a_square() -> None:
    laser = SimulatedLaser(load_room("square-10"))
    r = laser.true_ranges([5, 5, 0])
    assert np.isclose(r[540], 5.0)  # ahead
    assert np.isclose(r[180], 5.0)  # right (-90 deg)
    assert np.isclose(r[900], 5.0)  # left (+90 deg)
    assert np.isclose(r[360], 5 * np.sqrt(2))  # -45 deg: the corner


def test_noise_matches_datasheet_and_is_seeded() -> None:
    plan = load_room("square-10")
    a = SimulatedLaser(plan, seed=3).scan(0.0, [5, 5, 0.1])
    b = SimulatedLaser(plan, seed=3).scan(0.0, [5, 5, 0.1])
    assert a == b
    truth = SimulatedLaser(plan).true_ranges([5, 5, 0.1])
    err = a.ranges_m - truth
    assert 0.006 < np.std(err) < 0.014
    assert np.max(np.abs(err)) < 0.06


def test_no_return_is_inf_and_too_close_is_minus_inf() -> None:
    big = load_room("rect-100x2")
    scan = SimulatedLaser(big, seed=0).scan(0.0, [50, 1, 0])
    assert np.isposinf(scan.ranges_m[540])  # 50 m ahead: beyond 30 m
    tiny = SimulatedLaser(load_room("rect-0.1x0.1"), seed=0).scan(0.0, [0.05, 0.05, 0])
    assert np.all(np.isneginf(tiny.ranges_m))
    assert scan.points_xy().shape[0] == int(np.isfinite(scan.ranges_m).sum())


def test_skew_moves_later_beams() -> None:
    plan = load_room("square-10")
    cfg = LaserConfig(skew=True)
    laser = SimulatedLaser(plan, cfg)
    still = laser.true_ranges([5, 5, 0], twist_laser=[0, 0, 0])
    moving = laser.true_ranges([5, 5, 0], twist_laser=[0, 0, 2.0])
    assert np.isclose(still[0], moving[0])
    assert not np.isclose(still[-1], moving[-1])


def test_spurious_returns_are_short() -> None:
    plan = load_room("square-10")
    cfg = LaserConfig(spurious_probability=0.2, sigma_near_m=0.0, sigma_far_m=0.0)
    scan = SimulatedLaser(plan, cfg, seed=1).scan(0.0, [5, 5, 0])
    truth = SimulatedLaser(plan).true_ranges([5, 5, 0])
    short = scan.ranges_m < truth - 1e-9
    assert 0.1 < short.mean() < 0.3
