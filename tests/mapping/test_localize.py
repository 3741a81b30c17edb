"""Localisation against a fixed map (Ch. IV-C)."""

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.geometry.se2 import se2_compose, se2_inverse
from freewalk.logs.rooms import load_room
from freewalk.mapping.linemap import LineMap
from freewalk.mapping.localize import Localizer, localize_scans
from freewalk.sim.carrier import simulate_walk


def test_localises_a_walk_against_the_true_plan() -> None:
    plan = load_room("hive")
    log = simulate_walk(plan, "random", 8.0, seed=4)
    assert log.ground_truth is not None
    gt = log.ground_truth.poses
    traj, results = localize_scans(LineMap(plan.segments), log.scans, gt[0])
    assert len(traj) == len(log.scans) and all(r.ok for r in results)
    err = np.hypot(*(traj.poses[:, :2] - gt[:, :2]).T)
    assert np.sqrt(np.mean(err**2)) < 0.01


def test_empty_scan_keeps_the_prediction_and_flags_it() -> None:
    plan = load_room("square-10")
    loc = Localizer(LineMap(plan.segments), T_init=[5.0, 5.0, 0.0])
    empty = LaserScan(
        t_s=1.0, angle_min_rad=-1.0, angle_increment_rad=0.01, ranges_m=np.full(200, np.inf)
    )
    res = loc.update(empty)
    assert not res.ok and "too few" in res.reason
    np.testing.assert_allclose(res.T_map_laser, [5.0, 5.0, 0.0])


def test_map_in_another_frame() -> None:
    plan = load_room("rect-12x8")
    T_map_world = np.array([1.0, -2.0, 0.5])
    line_map = LineMap(plan.segments).transformed(T_map_world)
    log = simulate_walk(plan, "loop", 3.0, seed=1)
    assert log.ground_truth is not None
    gt_map = se2_compose(T_map_world, log.ground_truth.poses)
    traj, _ = localize_scans(line_map, log.scans, gt_map[0])
    err = se2_compose(se2_inverse(gt_map[-1]), traj.poses[-1])
    assert np.hypot(err[0], err[1]) < 0.01
