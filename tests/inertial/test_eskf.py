"""The OpenShoe/PyShoe ZUPT error-state Kalman filter against seeded synthetic truth."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from freewalk.core.messages import ImuSeries
from freewalk.errors import ConfigError
from freewalk.inertial.eskf import EskfConfig, ZuptEskf, eskf_navigate, level_quaternion
from freewalk.inertial.evaluation import truth_error
from freewalk.sim.imu_walks import SyntheticWalk, simulate_walk


@cache
def walk(script: str = "turns90", seed: int = 3) -> SyntheticWalk:
    return simulate_walk(script, seed=seed, head_rate_hz=10.0)


def test_level_quaternion_puts_the_specific_force_up() -> None:
    from freewalk.geometry.quaternion import q_rotate

    f = np.array([1.2, -2.0, 9.3])
    up = q_rotate(level_quaternion(f), f)
    assert up[:2] == pytest.approx([0.0, 0.0], abs=1e-9) and up[2] > 0
    with pytest.raises(ConfigError):
        level_quaternion(np.array([np.nan, 0.0, 0.0]))


def test_tracks_the_synthetic_foot_within_one_percent() -> None:
    w = walk()
    z = eskf_navigate(w.foot, w.truth.in_stance)
    err = truth_error(z.positions_m, w.truth.foot_xyz_m)
    # the filter's own footprint distance against the true path, and the whole-run error
    assert err["path_length_truth_m"] > 20
    assert err["mean_error_pct"] < 1.0, err
    assert z.n_strides == int(
        np.sum(np.diff(w.truth.in_stance.astype(int)) == 1) + w.truth.in_stance[0] - 1
    )
    # velocity is pulled to zero in stance: the measurement works
    assert np.abs(z.velocities_m_s[w.truth.in_stance]).max() < 0.05


def test_estimates_a_gyro_bias_with_zaru() -> None:
    """A constant z-gyro bias turns the track; ZARU in stance learns and removes it."""
    w = walk("straight", 1)
    bias = np.array([0.0, 0.0, np.radians(1.0)])
    imu = replace(w.foot, gyro_rad_s=w.foot.gyro_rad_s + bias)
    wide = EskfConfig(init_gyro_bias_rad_s=np.radians(2.0))  # a prior that admits 1 deg/s
    plain = eskf_navigate(imu, w.truth.in_stance, config=wide)
    zaru = eskf_navigate(
        imu, w.truth.in_stance, config=replace(wide, zaru=True, zaru_max_rad_s=0.1)
    )
    # the simulated gyro has its own turn-on bias: compare with the run without the added one
    base = eskf_navigate(w.foot, w.truth.in_stance, config=replace(wide, zaru=True))
    learned = zaru.meta["gyro_bias_rad_s"] - base.meta["gyro_bias_rad_s"]
    assert learned == pytest.approx(bias, abs=np.radians(0.05))
    e_plain = truth_error(plain.positions_m, w.truth.foot_xyz_m)["mean_error_m"]
    e_zaru = truth_error(zaru.positions_m, w.truth.foot_xyz_m)["mean_error_m"]
    assert e_zaru < 0.75 * e_plain


def test_streaming_steps_equal_the_batch() -> None:
    w = walk()
    imu = w.foot
    n = 600
    part = ImuSeries(imu.t_s[:n], imu.accel_m_s2[:n], imu.gyro_rad_s[:n])
    z = eskf_navigate(part, w.truth.in_stance[:n])
    kf = ZuptEskf(z.meta["q"][0], z.gravity_m_s2)
    for k in range(1, n):
        kf.step(
            float(imu.t_s[k] - imu.t_s[k - 1]),
            imu.accel_m_s2[k],
            imu.gyro_rad_s[k],
            bool(w.truth.in_stance[k]),
        )
    assert np.allclose(kf.p, z.positions_m[-1]) and np.allclose(kf.q, z.meta["q"][-1])


def test_bad_inputs_are_counted_or_refused() -> None:
    w = walk()
    acc = w.foot.accel_m_s2.copy()
    acc[500:505] = np.nan
    z = eskf_navigate(replace(w.foot, accel_m_s2=acc), w.truth.in_stance)
    assert z.meta["n_bad_samples"] == 5 and np.all(np.isfinite(z.positions_m))
    with pytest.raises(ValueError):
        eskf_navigate(w.foot, w.truth.in_stance[:-1])
    with pytest.raises(ConfigError):
        eskf_navigate(w.foot, w.truth.in_stance, config=EskfConfig(sigma_zupt_m_s=0.0))
    with pytest.raises(ConfigError):
        EskfConfig(gravity_m_s2=98.0).validated()
    nan_head = w.foot.accel_m_s2.copy()
    nan_head[:40] = np.nan
    with pytest.raises(ConfigError, match="level"):
        eskf_navigate(replace(w.foot, accel_m_s2=nan_head), w.truth.in_stance)


def test_sequential_zupt_and_zaru_equal_the_joint_update() -> None:
    """The streaming filter applies ZUPT then ZARU as two 3 x 3 updates; with independent
    noises that is the joint 6 x 6 update (K = P H^T (H P H^T + R)^-1 on both blocks)."""
    import copy

    imu = walk().foot
    cfg = EskfConfig(zaru=True, zaru_max_rad_s=10.0)
    kf = ZuptEskf(level_quaternion(imu.accel_m_s2[0]), 9.81, cfg)
    for k in range(1, 200):  # propagate only: a full, correlated covariance
        kf.step(0.005, imu.accel_m_s2[k], imu.gyro_rad_s[k], False)
    f, w_m = imu.accel_m_s2[200], imu.gyro_rad_s[200]
    ref = copy.deepcopy(kf)
    ref.step(0.005, f, w_m, False)  # the same propagation, no update
    idx = np.r_[3:6, 12:15]
    r = np.diag([cfg.sigma_zupt_m_s**2] * 3 + [cfg.sigma_zaru_rad_s**2] * 3)
    pht = ref.P[:, idx]
    gain = pht @ np.linalg.inv(pht[idx] + r)
    dx = gain @ np.r_[-ref.v, w_m - ref.b_g]
    p_joint = ref.P - gain @ pht.T
    kf.step(0.005, f, w_m, True)
    scale = np.abs(p_joint).max()
    assert np.abs(kf.P - p_joint).max() < 1e-9 * scale
    assert np.allclose(kf.p, ref.p + dx[0:3], atol=1e-12)
    assert np.allclose(kf.v, ref.v + dx[3:6], atol=1e-12)
    assert np.allclose(kf.b_g, ref.b_g + dx[12:15], atol=1e-12)
    assert kf.n_updates == 2
