"""The foot pipeline on real walks (stride counts, footprint error) and its evaluation helpers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from freewalk.core.messages import ImuSeries
from freewalk.errors import ConfigError
from freewalk.inertial.pipeline import (
    FootTrack,
    FootTrackConfig,
    footprint_error,
    heading_offset,
    loop_closure_error,
    merge_still_swings,
    track_foot,
)
from freewalk.inertial.strapdown import zupt_navigate
from freewalk.logs.sources import load_imu_log

from .test_strapdown import strides


@pytest.mark.parametrize(
    ("walk", "detector", "max_pct"),
    [(31, "zupt", 1.0), (35, "zupt", 3.0), (35, "adaptive", 2.0), (34, "adaptive", 1.0)],
)
def test_real_walks_find_every_stride(
    shared_data: Path, walk: int, detector: str, max_pct: float
) -> None:
    log = load_imu_log(shared_data / f"imu/gait-driven/SensorConnectData_{walk}.csv.gz")
    tr = track_foot(log.imu, FootTrackConfig(detector=detector))
    e = footprint_error(
        tr, np.asarray(log.meta["footprints_m"]), np.asarray(log.meta["footprint_strides"])
    )
    assert e["strides_detected"] == e["strides_truth"]
    assert e["mean_error_pct"] < max_pct
    # the GX5 is strapped on backwards: the direction of travel is about 180 deg from x
    assert abs(abs(tr.heading_offset_rad) - np.pi) < np.radians(35.0)


@pytest.mark.parametrize("walk", [31, 32, 34, 35, 45])
def test_default_counts_every_stride_on_every_walk(shared_data: Path, walk: int) -> None:
    """One setting, walking and running: no stride added or dropped (31 and 45 had rocks of
    the planted foot counted as strides before the fourth pass)."""
    log = load_imu_log(shared_data / f"imu/gait-driven/SensorConnectData_{walk}.csv.gz")
    tr = track_foot(log.imu)
    e = footprint_error(
        tr, np.asarray(log.meta["footprints_m"]), np.asarray(log.meta["footprint_strides"])
    )
    assert e["strides_detected"] == e["strides_truth"]
    assert e["mean_error_pct"] < 2.0
    off = track_foot(log.imu, FootTrackConfig(merge_move_m=0.0))
    assert off.zupt.n_strides >= tr.zupt.n_strides


def test_a_short_swing_that_does_not_move_is_merged() -> None:
    t = np.arange(10) * 0.05
    stance = np.array([1, 1, 1, 0, 1, 1, 0, 0, 0, 1], dtype=bool)
    p = np.zeros((10, 3))
    p[6:, 0] = [0.3, 0.6, 0.9, 1.0]  # the second swing moves 1 m
    out, n = merge_still_swings(t, stance, p, FootTrackConfig())
    assert n == 1 and out[:6].all() and not out[6:9].any()
    # a slow swing (longer than merge_swing_s) is a stride even when it barely moves
    out, n = merge_still_swings(t, stance, p, FootTrackConfig(merge_swing_s=0.05))
    assert n == 0 and (out == stance).all()


def test_dissertation_rule_alone_miscounts_real_strides(shared_data: Path) -> None:
    """Why the dead-reckoning detector adds guards: the bare rule fires mid-swing."""
    log = load_imu_log(shared_data / "imu/gait-driven/SensorConnectData_32.csv.gz")
    bare = track_foot(log.imu, FootTrackConfig(detector="gait"))
    ours = track_foot(log.imu)
    assert bare.zupt.n_strides > 61 and ours.zupt.n_strides == 61


def test_exact_track_has_zero_error_and_heading_offset() -> None:
    imu, stance, q = strides(4, yaw=0.4)
    z = zupt_navigate(imu, stance, q)
    assert heading_offset(z) == pytest.approx(0.0, abs=0.02)
    # the same walk with the sensor mounted backwards (yaw + pi): offset pi
    imu_b, stance_b, q_b = strides(4, yaw=0.4)
    flip = np.array([0.0, 0.0, 0.0, 1.0])  # q about z by pi, applied on the body side
    from freewalk.geometry.quaternion import q_mul, q_rotate

    q_back = q_mul(q_b, flip)
    acc = q_rotate(np.array([0.0, 0.0, 0.0, 1.0]), imu_b.accel_m_s2)  # body vectors rotate too
    zb = zupt_navigate(ImuSeries(imu_b.t_s, acc, imu_b.gyro_rad_s), stance_b, q_back)
    assert abs(abs(heading_offset(zb)) - np.pi) < 0.02
    # the known stance, orientation and track: the footprints match the truth
    tr = FootTrack(stance, q, z, heading_offset(z))
    fp = np.array([[0.7 * k * np.cos(0.4), 0.7 * k * np.sin(0.4)] for k in range(5)])
    e = footprint_error(tr, fp @ np.array([[0.0, -1.0], [1.0, 0.0]]), np.arange(5))  # rotated
    assert e["mean_error_m"] < 0.02 and e["strides_detected"] == e["strides_truth"] == 4
    assert e["alignment_deg"] == pytest.approx(-90.0, abs=0.5)
    lp = loop_closure_error(tr)
    assert lp["end_to_start_m"] == pytest.approx(2.8, abs=0.03)
    assert lp["error_pct"] == pytest.approx(100.0, abs=1.0)


def test_bad_config_and_input() -> None:
    imu, _, _ = strides(1)
    with pytest.raises(ConfigError, match="unknown stance detector"):
        track_foot(imu, FootTrackConfig(detector="nope"))
    with pytest.raises(ConfigError, match="at least 2"):
        track_foot(ImuSeries(imu.t_s[:1], imu.accel_m_s2[:1], imu.gyro_rad_s[:1]))
    with pytest.raises(ConfigError, match="usable accelerometer"):
        track_foot(ImuSeries(imu.t_s, imu.accel_m_s2 * np.nan, imu.gyro_rad_s))


def test_a_foot_that_only_fidgets_stays_put(shared_data: Path) -> None:
    """PyShoe 2018-02-09-11-16-53: 61 s in which the foot never gets 0.11 m from its start
    (mocap) but rocks and slides 1-4 cm at a time, in 'swings' of up to 3.4 s.  With the
    fourth pass limited to swings under 0.3 s, 23 such fidgets were integrated into 0.31 m
    of drift (ARMSE 0.169 m against the authors' 0.026 m); merged at any length, the
    track stays at its start."""
    from freewalk.inertial.evaluation import truth_error

    log = load_imu_log(shared_data / "imu/pyshoe-vicon/2018-02-09-11-16-53.mat")
    truth = np.asarray(log.meta["truth_positions_m"])
    assert np.linalg.norm(truth[:, :2] - truth[0, :2], axis=1).max() < 0.11
    tr = track_foot(log.imu)
    p = tr.zupt.positions_m
    assert np.linalg.norm(p[:, :2] - p[0, :2], axis=1).max() < 0.11
    assert truth_error(p, truth)["armse_2d_m"] < 1.5 * float(log.meta["authors_best_error_m"])
    short = track_foot(log.imu, FootTrackConfig(merge_swing_s=0.3))
    assert short.zupt.n_strides > tr.zupt.n_strides
