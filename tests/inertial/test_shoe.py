"""SHOE (Skog 2010): still -> zero velocity, motion -> not; streaming = delayed batch."""

from __future__ import annotations

import numpy as np
import pytest

from freewalk.core.messages import ImuSeries
from freewalk.errors import ConfigError
from freewalk.inertial.shoe import ShoeConfig, ShoeDetector, detect_zero_velocity, shoe_statistic

G = 9.80665


def walkish(seed: int = 0) -> ImuSeries:
    rng = np.random.default_rng(seed)
    n = 1000
    t = np.arange(n) / 200.0
    moving = (np.arange(n) // 100) % 2 == 1
    acc = np.tile([0.0, 0.0, G], (n, 1)) + rng.normal(0.0, 0.005, (n, 3))
    w = rng.normal(0.0, 0.001, (n, 3))
    acc[moving] += rng.normal(0.0, 3.0, (moving.sum(), 3))
    w[moving] += rng.normal(0.0, 3.0, (moving.sum(), 3))
    return ImuSeries(t, acc, w)


def test_detects_still_and_moving() -> None:
    imu = walkish()
    zv = detect_zero_velocity(imu)
    moving = (np.arange(1000) // 100) % 2 == 1
    inner_still = ~moving & ~np.convolve(moving, np.ones(5), "same").astype(bool)
    assert zv[inner_still].all()
    assert not zv[moving].any()


def test_statistic_is_frame_free() -> None:
    imu = walkish(1)
    flipped = ImuSeries(imu.t_s, imu.accel_m_s2 * [1, -1, -1], imu.gyro_rad_s * [1, -1, -1])
    assert np.allclose(shoe_statistic(imu), shoe_statistic(flipped))


def test_streaming_is_the_batch_delayed_by_half_a_window() -> None:
    imu = walkish(2)
    cfg = ShoeConfig(window=5)
    det = ShoeDetector(cfg)
    stream = np.array([det.update(s) for s in imu])
    batch = detect_zero_velocity(imu, cfg)
    assert np.array_equal(stream[4:], batch[2:-2])


def test_nan_is_motion_and_bad_config_raises() -> None:
    imu = walkish()
    acc = imu.accel_m_s2.copy()
    acc[50] = np.nan
    zv = detect_zero_velocity(ImuSeries(imu.t_s, acc, imu.gyro_rad_s))
    assert not zv[48:53].any()
    with pytest.raises(ConfigError):
        detect_zero_velocity(imu, ShoeConfig(window=0))
