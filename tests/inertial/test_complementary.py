"""The adaptive complementary filter: gyro propagation, blending, hemisphere, streaming = batch."""

from __future__ import annotations

import numpy as np
import pytest

from freewalk.core.messages import ImuSample, ImuSeries
from freewalk.geometry.quaternion import (
    q_angle_between,
    q_conj,
    q_from_euler,
    q_from_rotvec,
    q_mul,
    q_normalize,
    q_rotate,
    q_to_euler,
)
from freewalk.inertial.complementary import (
    ComplementaryConfig,
    ComplementaryFilter,
    _blend,
    complementary_batch,
    complementary_step,
    initial_state,
)

G = 9.80665
MAG_REF = np.array([0.0, 0.5, -0.8])


def rotating_series(
    n: int = 2000, fs: float = 200.0, seed: int = 0, noise: bool = True
) -> tuple[ImuSeries, np.ndarray]:
    """A seeded tumbling sensor: truth q (N, 4) and its IMU readings (FLU, +g up)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    w = np.column_stack([1.5 * np.sin(1.3 * t), 1.2 * np.cos(0.7 * t), 0.8 * np.sin(0.4 * t)])
    q = np.empty((n, 4))
    q[0] = q_from_euler(0.1, 0.2, 3.0)
    for i in range(1, n):
        q[i] = q_normalize(q_mul(q[i - 1], q_from_rotvec(0.5 * (w[i - 1] + w[i]) / fs)))
    acc = q_rotate(q_conj(q), [0.0, 0.0, G])
    mag = q_rotate(q_conj(q), MAG_REF)
    if noise:
        acc = acc + rng.normal(0.0, 0.02, acc.shape)
        w = w + rng.normal(0.0, 0.002, w.shape)
        mag = mag + rng.normal(0.0, 0.005, mag.shape)
    return ImuSeries(t, acc, w, mag), q


CFG = ComplementaryConfig(mag_ref=(0.0, 0.5, -0.8))


def test_tracks_a_tumbling_sensor_within_half_a_degree() -> None:
    imu, q = rotating_series()
    est = complementary_batch(imu, np.ones(len(imu), dtype=bool), CFG)
    assert np.degrees(q_angle_between(est, q)).max() < 0.5


def test_gyro_only_integrates_exactly() -> None:
    fs, rate = 100.0, 0.7  # rad/s about body z, level: yaw grows linearly
    t = np.arange(101) / fs
    acc = np.tile([0.0, 0.0, G], (101, 1))
    imu = ImuSeries(t, acc, np.tile([0.0, 0.0, rate], (101, 1)))
    cfg = ComplementaryConfig(gain_stance_per_s=0.0, gain_swing_per_s=0.0, use_mag=False)
    est = complementary_batch(imu, np.zeros(101, dtype=bool), cfg)
    assert q_to_euler(est[-1])[2] == pytest.approx(rate * 1.0, abs=1e-9)


def test_hemisphere_check() -> None:
    qa = q_from_euler(0.1, 0.2, 0.3)
    qb = q_from_euler(0.15, 0.25, 0.2)
    plus = _blend(tuple(qa), tuple(qb), 0.3)
    minus = _blend(tuple(qa), tuple(-qb), 0.3)
    assert np.allclose(plus, minus)
    assert q_angle_between(plus, qa) < q_angle_between(qa, qb)


def test_stance_gain_pulls_to_fqa_swing_gain_does_not() -> None:
    imu, q = rotating_series(400, noise=False)
    bias = np.array([0.05, 0.0, 0.0])
    wrong = ImuSeries(imu.t_s, imu.accel_m_s2, imu.gyro_rad_s + bias, imu.mag_t)
    st = complementary_batch(wrong, np.ones(400, dtype=bool), CFG)
    sw = complementary_batch(wrong, np.zeros(400, dtype=bool), CFG)
    assert q_angle_between(st[-1], q[-1]) < 0.3 * q_angle_between(sw[-1], q[-1])


def test_streaming_step_and_batch_agree() -> None:
    imu, _ = rotating_series(300)
    stance = (np.arange(300) // 40) % 2 == 0
    batch = complementary_batch(imu, stance, CFG)
    filt = ComplementaryFilter(CFG)
    state = initial_state()
    for i, s in enumerate(imu):
        a = filt.update(s, bool(stance[i]))
        state = complementary_step(state, s, bool(stance[i]), CFG)
        assert np.allclose(a, batch[i]) and np.allclose(state.q, batch[i])
    assert state.n_samples == 300


def test_bad_samples_are_counted_not_fatal() -> None:
    filt = ComplementaryFilter(ComplementaryConfig(use_mag=False, max_dt_s=0.5))
    up = np.array([0.0, 0.0, G])
    z = np.zeros(3)
    filt.update(ImuSample(0.0, up, z), True)
    filt.update(ImuSample(0.01, up, z), True)
    filt.update(ImuSample(0.01, up, z), True)  # repeated timestamp
    filt.update(ImuSample(0.005, up, z), True)  # backwards
    filt.update(ImuSample(0.02, np.array([np.nan, 0, 0]), z), True)  # NaN
    filt.update(ImuSample(5.0, up, z), True)  # gap: re-initialised
    q = filt.update(ImuSample(5.01, up, z), True)
    assert filt.counts == {"samples": 7, "gaps": 1, "repeats": 2, "bad": 1}
    assert q_angle_between(q, [1.0, 0, 0, 0]) < 1e-9


def test_unusable_first_sample_is_counted() -> None:
    filt = ComplementaryFilter(ComplementaryConfig(use_mag=False))
    z = np.zeros(3)
    assert np.isnan(filt.update(ImuSample(0.0, np.zeros(3), z), True)).all()
    q = filt.update(ImuSample(0.01, np.array([0.0, 0.0, G]), z), True)
    assert q_angle_between(q, [1.0, 0, 0, 0]) < 1e-9
    assert filt.counts["bad"] == 1


def test_stance_shape_must_match() -> None:
    imu, _ = rotating_series(10)
    with pytest.raises(ValueError, match="shape"):
        complementary_batch(imu, np.ones(9, dtype=bool))
