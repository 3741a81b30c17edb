"""The real-time point-based SLAM cycle: simulation, bad scans, and two real log slices."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from freewalk.core.messages import LaserScan
from freewalk.errors import ConfigError
from freewalk.geometry.se2 import se2_compose, se2_inverse
from freewalk.logs.carmen import read_carmen
from freewalk.logs.rooms import load_room
from freewalk.mapping.merge import MergeConfig
from freewalk.mapping.metrics import evaluate
from freewalk.mapping.slam_point import PointSlam, PointSlamConfig, run_point_slam
from freewalk.sim.laser import SimulatedLaser


def _walk(n: int = 80, seed: int = 2) -> tuple[list[LaserScan], np.ndarray]:
    """A straight-then-turning walk at 1.2 m/s in the office, 40 Hz."""
    plan = load_room("office")
    laser = SimulatedLaser(plan, seed=seed)
    c = np.asarray(plan.center, dtype=float)
    pose = np.array([c[0] - 1.0, c[1], 0.0])
    scans, gt = [], []
    for i in range(n):
        scans.append(laser.scan(i / 40.0, pose))
        gt.append(pose.copy())
        pose = se2_compose(pose, np.array([0.03, 0.0, np.deg2rad(0.6 if i > n // 2 else 0.0)]))
    return scans, np.array(gt)


def test_simulated_walk_is_tracked() -> None:
    scans, gt = _walk()
    calls: list[tuple[int, int]] = []
    traj, map_xy, steps = run_point_slam(scans, on_progress=lambda d, t: calls.append((d, t)))
    assert calls[-1] == (len(scans), len(scans))
    assert all(s.ok for s in steps) and len(traj) == len(scans)
    # the trajectory is in the first scan's frame
    assert np.allclose(traj.poses[0], 0.0)
    gt0 = se2_compose(se2_inverse(gt[0])[None, :], gt)
    e = evaluate(traj.poses, gt0)
    assert e.rel_step_m.mean < 0.005 and e.end_point_m < 0.05
    assert map_xy.shape[1] == 2 and len(map_xy) >= len(scans[0].points_xy())


def test_empty_scan_is_flagged_and_the_prior_kept() -> None:
    scans, gt = _walk(30)
    empty = LaserScan(
        t_s=scans[10].t_s,
        angle_min_rad=scans[10].angle_min_rad,
        angle_increment_rad=scans[10].angle_increment_rad,
        ranges_m=np.full(scans[10].n_beams, np.inf),
    )
    scans[10] = empty
    slam = PointSlam()
    steps = [slam.update(s) for s in scans]
    assert not steps[10].ok and "valid points" in steps[10].reason
    assert all(s.ok for i, s in enumerate(steps) if i != 10)
    # the prior (constant velocity) carried the pose over the gap
    gap = se2_compose(se2_inverse(steps[9].T_map_laser), steps[10].T_map_laser)
    assert np.linalg.norm(gap[:2] - [0.03, 0.0]) < 0.01
    gt0 = se2_compose(se2_inverse(gt[0])[None, :], gt)
    assert np.linalg.norm(steps[-1].T_map_laser[:2] - gt0[-1, :2]) < 0.05


def test_first_scan_empty_then_start() -> None:
    scans, _ = _walk(5)
    empty = LaserScan(
        t_s=0.0, angle_min_rad=-1.0, angle_increment_rad=0.01, ranges_m=np.full(200, np.nan)
    )
    slam = PointSlam()
    assert not slam.update(empty).ok
    assert slam.update(scans[0]).ok and len(slam.map_xy) > 0


def test_config_validation() -> None:
    with pytest.raises(ConfigError):
        PointSlamConfig(coarse_search="sometimes")
    with pytest.raises(ConfigError):
        PointSlamConfig(polish="plane")


def test_freiburg_slice(shared_data: Path) -> None:
    log = read_carmen(shared_data / "carmen" / "freiburg-079-corrected.log.gz")
    assert log.ground_truth is not None
    n = 150
    traj, _, steps = run_point_slam(log.scans[:n])
    e = evaluate(traj.poses, log.ground_truth.poses[:n])
    assert sum(not s.ok for s in steps) == 0
    assert e.rel_step_m.mean < 0.03 and e.ate_m.rmse < 0.15


def test_intel_keyframe_slice(shared_data: Path) -> None:
    """Keyframes ~1 m / 20 deg apart: the coarse search makes the match (scan-to-scan map)."""
    log = read_carmen(shared_data / "carmen" / "intel-corrected.log.gz")
    assert log.ground_truth is not None
    n = 40
    cfg = PointSlamConfig(merge=MergeConfig(keep_radius_m=0.0))
    traj, _, steps = run_point_slam(log.scans[:n], cfg)
    e = evaluate(traj.poses, log.ground_truth.poses[:n])
    assert sum(s.searched for s in steps) > n // 2
    assert e.rel_step_m.median < 0.05 and e.ate_m.rmse < 0.5
