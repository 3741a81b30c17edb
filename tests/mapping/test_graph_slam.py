"""Graph SLAM: whole runs on simulated loops and a real benchmark slice; the parts alone."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from freewalk.core.messages import LaserScan
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_inverse, se2_relative
from freewalk.logs.rooms import load_room
from freewalk.mapping.graph_slam import GraphSlamConfig, run_graph_slam
from freewalk.mapping.odometry import OdometryPrior
from freewalk.mapping.pointmap import PointMap, voxel_filter
from freewalk.mapping.register import register
from freewalk.sim.carrier import simulate_walk
from freewalk.sim.laser import SimulatedLaser

pytest.importorskip("gtsam")

pytestmark = pytest.mark.slow  # long: the suite starts it first (tests/conftest.py)


def _in_first_frame(poses: np.ndarray) -> np.ndarray:
    return se2_compose(se2_inverse(poses[0]), poses)


@pytest.fixture(scope="module")
def square_loop() -> tuple[list[LaserScan], np.ndarray]:
    log = simulate_walk(load_room("square-10-furnished"), "loop", 40.0, seed=3)
    assert log.ground_truth is not None
    return log.scans, _in_first_frame(log.ground_truth.poses)


def test_loop_closes_and_the_trajectory_follows_the_graph(square_loop) -> None:  # type: ignore[no-untyped-def]
    scans, truth = square_loop
    res = run_graph_slam(scans)
    P = res.trajectory.poses
    assert len(P) == len(scans) == len(res.records)
    err = np.hypot(*(P[:, :2] - truth[:, :2]).T)
    assert float(np.sqrt(np.mean(err**2))) < 0.03
    assert len(res.loops) >= 1  # the walk passes its start again
    assert sum(not r.ok for r in res.records) == 0
    # every scan's pose is its keyframe's optimised pose and the front end's offset
    r = res.records[-1]
    np.testing.assert_allclose(
        P[-1], se2_compose(res.keyframe_poses[r.keyframe], r.T_kf_laser), atol=1e-12
    )
    # the share of point-to-line pairs is reported (walls: mostly lines)
    assert 0.3 < np.mean([x.line_fraction for x in res.records]) <= 1.0


def test_odometry_prior_from_dead_reckoning(square_loop) -> None:  # type: ignore[no-untyped-def]
    """A walker's dead reckoning (drifting 3 %/m, one jump) through the same interface."""
    scans, truth = square_loop
    t = np.array([s.t_s for s in scans])
    steps = se2_relative(truth[:-1], truth[1:])
    steps[:, :2] *= 1.03
    steps[:, 2] += 0.002
    odo = [np.zeros(3)]
    for k, st in enumerate(steps):
        odo.append(se2_compose(odo[-1], st + (np.array([2.0, 0.0, 0.0]) if k == 400 else 0)))
    prior = OdometryPrior.from_poses(t, np.array(odo))
    assert prior.jumps == 1
    res = run_graph_slam(scans, odometry=prior)
    assert res.odometry_jumps == 1
    err = np.hypot(*(res.trajectory.poses[:, :2] - truth[:, :2]).T)
    assert float(np.sqrt(np.mean(err**2))) < 0.03


def test_odometry_carries_the_pose_across_a_pause_in_the_scans(square_loop) -> None:  # type: ignore[no-untyped-def]
    """The sensor turns in place at 90 deg/s and the scans and odometry messages stop
    for 3 s while it turns 70 deg more (the ACES log's one gap: 3 s, 61 deg).  The
    odometry's net motion across the gap is measured (the wheels integrate through it);
    withheld, the last turn rate held over the gap predicts 270 deg, beyond every search
    about it or about the last pose, and the whole map after the gap is rotated."""
    _, truth = square_loop
    laser = SimulatedLaser(load_room("square-10-furnished"), seed=5)
    dt = laser.config.scan_period_s
    yaw = [0.0] * 20 + [np.radians(90.0) * dt * k for k in range(1, 31)]
    yaw += [yaw[-1] + np.radians(70.0) + np.radians(90.0) * dt * k for k in range(30)]
    t = np.array([dt * k for k in range(50)] + [dt * 49 + 3.0 + dt * k for k in range(30)])
    poses = np.array([[truth[0, 0], truth[0, 1], truth[0, 2] + y] for y in yaw])
    scans = [laser.scan(float(ti), T) for ti, T in zip(t, poses, strict=True)]
    odometry = OdometryPrior.from_poses(t, poses)  # messages with the scans: the same gap
    res = run_graph_slam(scans, GraphSlamConfig(loop_closure=False), odometry=odometry)
    est, want = _in_first_frame(res.trajectory.poses), _in_first_frame(poses)
    err = np.hypot(*(est[:, :2] - want[:, :2]).T)
    yaw_err = np.degrees(np.abs(np.angle(np.exp(1j * (est[:, 2] - want[:, 2])))))
    assert float(err.max()) < 0.05 and float(yaw_err.max()) < 1.0
    assert sum(not r.ok for r in res.records) == 0


@pytest.mark.parametrize("scans_jump", [True, False], ids=["burst", "reset"])
def test_an_odometry_jump_is_a_hypothesis_the_scan_decides(square_loop, scans_jump) -> None:  # type: ignore[no-untyped-def]
    """The sensor turns in place at 90 deg/s.  ``burst``: for 5 scans the log carries a
    stretch from 60 deg back, scans and odometry messages both, then a 0.25 s pause and
    the present again (the Intel log's buffered bursts: at 2125.6 s its odometry steps
    52 deg in 0.3 ms, its scans with it, and returns 0.1 s later).  The step into the
    burst is a jump by the speed limits, the step out is not.  Withheld (before), the last
    turn rate predicts the first burst scan 60 deg off, the search puts it 10 deg off
    (44 % of its points on the map), and every later pose stays 1.4 deg off (on the Intel
    log: 50 deg, the whole map after the burst).  Tried as a hypothesis beside the last
    velocity, the scan takes it.  ``reset``: the odometry alone jumps by
    -60 deg and stays there (the scans do not): the scans refute the hypothesis."""
    _, truth = square_loop
    laser = SimulatedLaser(load_room("square-10-furnished"), seed=5)
    dt = laser.config.scan_period_s
    rate = np.radians(90.0)
    yaw = [0.0] * 20 + [rate * dt * k for k in range(1, 61)]
    burst = [yaw[49] - np.radians(60.0) + rate * dt * k for k in range(5)]
    steps = np.full(len(yaw) + 5, dt)
    steps[0], steps[55] = 0.0, 0.25
    t = np.cumsum(steps)
    turning = rate * np.maximum(t - t[20], 0.0)  # the reset: the scans turn on
    true_yaw = np.array(yaw[:50] + burst + yaw[50:]) if scans_jump else turning
    odo_yaw = true_yaw - np.where(scans_jump | (np.arange(len(t)) < 50), 0.0, np.radians(60.0))
    pose = lambda y: np.array([truth[0, 0], truth[0, 1], truth[0, 2] + y])  # noqa: E731
    poses = np.array([pose(y) for y in true_yaw])
    scans = [laser.scan(float(ti), T) for ti, T in zip(t, poses, strict=True)]
    odometry = OdometryPrior.from_poses(t, np.array([pose(y) for y in odo_yaw]))
    assert odometry.jumps == 1
    res = run_graph_slam(scans, GraphSlamConfig(loop_closure=False), odometry=odometry)
    est, want = _in_first_frame(res.trajectory.poses), _in_first_frame(poses)
    err = np.hypot(*(est[:, :2] - want[:, :2]).T)
    yaw_err = np.degrees(np.abs(np.angle(np.exp(1j * (est[:, 2] - want[:, 2])))))
    assert float(err.max()) < 0.05 and float(yaw_err.max()) < 1.0


def test_scans_without_returns_are_flagged_not_fatal(square_loop) -> None:  # type: ignore[no-untyped-def]
    scans, _ = square_loop
    blind = [
        replace(s, ranges_m=np.full(s.n_beams, np.inf)) if 100 <= i < 105 else s
        for i, s in enumerate(scans[:200])
    ]
    res = run_graph_slam(blind, GraphSlamConfig(loop_closure=False))
    flags = [not r.ok for r in res.records]
    assert flags[100:105] == [True] * 5 and sum(flags) == 5
    assert np.all(np.isfinite(res.trajectory.poses))


def test_register_recovers_a_known_offset() -> None:
    rng = np.random.default_rng(0)
    # an L-shaped room corner plus a pillar: lines and points
    wall = np.vstack(
        [
            np.column_stack([np.linspace(0, 8, 400), np.zeros(400)]),
            np.column_stack([np.zeros(300), np.linspace(0, 6, 300)]),
            np.column_stack(
                [
                    4 + 0.2 * np.cos(np.linspace(0, 6.2, 40)),
                    3 + 0.2 * np.sin(np.linspace(0, 6.2, 40)),
                ]
            ),
        ]
    )
    pmap = PointMap.build(wall)
    T_true = np.array([0.12, -0.08, np.radians(4.0)])
    scan = se2_apply(se2_inverse(T_true), wall) + rng.normal(0, 0.005, wall.shape)
    res = register(voxel_filter(scan, 0.05), pmap, np.zeros(3))
    assert res.ok and res.inlier_fraction > 0.95
    d = se2_relative(T_true, res.T_map_laser)
    assert np.hypot(d[0], d[1]) < 0.01 and abs(d[2]) < np.radians(0.3)
    assert res.line_fraction > 0.5
    assert not register(scan[:5], pmap, np.zeros(3)).ok


def test_real_benchmark_slice(shared_data: Path) -> None:
    """The first 300 scans of MIT CSAIL with its odometry, scored by its relations."""
    from freewalk.logs.relations import read_relations
    from freewalk.logs.sources import load_laser_log
    from freewalk.mapping.relations import relation_errors

    log = load_laser_log(shared_data / "slam-benchmark" / "mit-csail.bag")
    assert log.odometry is not None
    scans = log.scans[:300]
    prior = OdometryPrior.from_poses(log.odometry.t_s, log.odometry.poses, log.T_base_laser)
    res = run_graph_slam(scans, odometry=prior)
    rel = read_relations(shared_data / "slam-benchmark" / "mit-csail.relations")
    m = rel.t2_s <= scans[-1].t_s + 1e-3
    e = relation_errors(
        res.trajectory.t_s,
        res.trajectory.poses,
        rel.t1_s[m],
        rel.t2_s[m],
        rel.motion[m],
        log.T_base_laser,
    )
    assert e.scored > 100
    assert e.trans_mean_m < 0.06 and e.over(1.0) == 0
