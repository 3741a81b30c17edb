"""The foot-only locomotion mapping on real motion-capture walks (PyShoe Vicon, VN-100).

Whole-run properties: the virtual body's path, aligned on the start point and initial
heading as the PyShoe authors align theirs, stays near the mocap foot path, and the
body's facing turns as far, and the same way, as the foot.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from freewalk.inertial.evaluation import align_start_heading
from freewalk.locomotion.interface import run_locomotion
from freewalk.logs.sources import load_imu_log


def _run(path: Path) -> tuple[np.ndarray, np.ndarray, float, float]:
    log = load_imu_log(path)
    imu = log.imu
    gt = np.asarray(log.meta["truth_positions_m"])
    t = np.arange(imu.t_s[0], imu.t_s[-1], 1.0 / 60.0)
    frames = run_locomotion(imu, None, t)
    step = np.array([[*f.step_position_xy_m, 0.0] for f in frames])
    truth = np.column_stack([np.interp(t, imu.t_s, gt[:, k]) for k in range(3)])
    est, ref, _ = align_start_heading(step, truth)
    err = np.linalg.norm(est[:, :2] - ref[:, :2], axis=1)
    body_turn = math.degrees(frames[-1].body_yaw_rad)
    foot_turn = math.degrees(frames[-1].real_heading_rad)
    return err, ref, body_turn, foot_turn


@pytest.mark.parametrize(
    ("walk", "max_mean_m", "min_turn_deg"),
    [
        # running in tight circles: 10-60 ms stances, 40-140 deg of turn per stride
        ("2017-11-27-11-13-41", 1.0, 700.0),
        ("2017-11-27-11-25-12", 1.5, 0.0),
        # walking in circles
        ("2017-11-22-11-22-03", 0.5, 700.0),
    ],
)
def test_virtual_path_follows_the_mocap(
    shared_data: Path, walk: str, max_mean_m: float, min_turn_deg: float
) -> None:
    err, _ref, body_turn, foot_turn = _run(shared_data / "imu" / "pyshoe-vicon" / f"{walk}.mat")
    # circles: several full turns; the body's facing follows the foot's, unwrapped
    assert abs(foot_turn) >= min_turn_deg
    assert body_turn == pytest.approx(foot_turn, abs=15.0)
    assert float(err.mean()) < max_mean_m
