"""Real-time line-based SLAM on a simulated walk; bad scans are flagged, not fatal."""

import gzip
from pathlib import Path

import numpy as np
import pytest

from freewalk.core.messages import LaserScan
from freewalk.errors import ConfigError
from freewalk.geometry.se2 import se2_compose, se2_inverse
from freewalk.logs.rooms import load_room
from freewalk.logs.sources import load_laser_log
from freewalk.mapping.metrics import evaluate
from freewalk.mapping.slam_line import LineSlam, LineSlamConfig, run_line_slam
from freewalk.sim.carrier import simulate_walk


def _truth_in_first_frame(poses: np.ndarray) -> np.ndarray:
    return se2_compose(se2_inverse(poses[0]), poses)


@pytest.mark.parametrize("rule", ["view", "replace", "anchor"])
def test_loop_in_the_hive_closes_within_centimetres(rule: str) -> None:
    log = simulate_walk(load_room("hive"), "loop", 12.0, seed=2)
    assert log.ground_truth is not None
    line_map, traj, flags = run_line_slam(log.scans, LineSlamConfig(merge_rule=rule))
    gt = _truth_in_first_frame(log.ground_truth.poses)
    err = np.hypot(*(traj.positions_xy - gt[:, :2]).T)
    assert not flags.any()
    assert err.max() < 0.05
    assert len(line_map) >= 4 and line_map.frame == "map"


def test_empty_scan_keeps_the_motion_prior_and_is_flagged() -> None:
    log = simulate_walk(load_room("square-10"), "loop", 4.0, seed=3)
    s = log.scans[40]
    scans = list(log.scans)
    scans[40] = LaserScan(
        t_s=s.t_s,
        angle_min_rad=s.angle_min_rad,
        angle_increment_rad=s.angle_increment_rad,
        ranges_m=np.full(s.n_beams, np.nan),
    )
    slam = LineSlam()
    steps = [slam.update(sc) for sc in scans]
    assert not steps[40].ok and "too few valid points" in steps[40].reason
    assert all(st.ok for i, st in enumerate(steps) if i != 40)
    # the flagged pose is the constant-velocity prediction, close to the truth
    assert log.ground_truth is not None
    gt = _truth_in_first_frame(log.ground_truth.poses)
    assert np.hypot(*(steps[40].T_map_laser[:2] - gt[40, :2])) < 0.02
    assert np.hypot(*(steps[-1].T_map_laser[:2] - gt[-1, :2])) < 0.03


def test_unknown_merge_rule_is_a_config_error() -> None:
    log = simulate_walk(load_room("square-10"), "loop", 2.0, seed=3)
    with pytest.raises(ConfigError):
        run_line_slam(log.scans[:30], LineSlamConfig(merge_rule="nope", merge_every_m=0.0))


def test_real_log_slice_fr079(shared_data: Path, tmp_path: Path) -> None:
    """The first 60 scans (5.4 m) of the dense Freiburg 079 log, against its corrected poses."""
    lines, kept = [], 0
    with gzip.open(shared_data / "carmen/freiburg-079-corrected.log.gz", "rt") as fh:
        for line in fh:
            if line.startswith(("PARAM", "FLASER")):
                lines.append(line)
                kept += line.startswith("FLASER")
                if kept == 60:
                    break
    path = tmp_path / "fr079.log"
    path.write_text("".join(lines))
    log = load_laser_log(path)
    assert log.ground_truth is not None and len(log.scans) == 60
    _, traj, flags = run_line_slam(log.scans)
    errors = evaluate(traj.poses, log.ground_truth.poses)
    assert not flags.any()
    assert errors.ate_m.rmse < 0.05  # measured 0.017 m
    assert errors.rel_step_m.mean < 0.03  # measured 0.018 m per step
