"""ZUPT strapdown (Fig. 17): seeded synthetic strides with known displacement, de-drift, inputs."""

from __future__ import annotations

import numpy as np
import pytest

from freewalk.core.messages import ImuSeries
from freewalk.geometry.quaternion import q_conj, q_from_euler, q_rotate
from freewalk.inertial.pipeline import FootTrackConfig, footprint_error, track_foot
from freewalk.inertial.strapdown import ZuptConfig, zupt_navigate, zupt_velocity

G = 9.80665
FS = 200.0


def strides(
    n_strides: int = 5, length_m: float = 0.7, yaw: float = 0.4, bias: float = 0.0, seed: int = 0
) -> tuple[ImuSeries, np.ndarray, np.ndarray]:
    """Stance 0.4 s, swing 0.6 s with a(t) = A sin(2 pi t / T) forward: each swing moves
    the foot A T^2 / (2 pi) along the heading ``yaw``; returns (imu, stance, q)."""
    rng = np.random.default_rng(seed)
    ts, tw = 0.4, 0.6
    amp = length_m * 2 * np.pi / tw**2
    acc_w, stance = [], []
    for _ in range(n_strides):
        acc_w += [np.zeros(3)] * int(ts * FS)
        stance += [True] * int(ts * FS)
        for k in range(int(tw * FS)):
            f = amp * np.sin(2 * np.pi * (k + 0.5) / (tw * FS))
            acc_w.append(np.array([f * np.cos(yaw), f * np.sin(yaw), 0.0]))
            stance.append(False)
    acc_w += [np.zeros(3)] * int(ts * FS)
    stance += [True] * int(ts * FS)
    n = len(acc_w)
    q = np.tile(q_from_euler(0.05, -0.1, yaw), (n, 1))
    spec = np.array(acc_w) + np.array([0.0, 0.0, G])  # specific force: +g up
    acc_b = q_rotate(q_conj(q), spec) + bias + rng.normal(0.0, 0.01, (n, 3))
    imu = ImuSeries(np.arange(n) / FS, acc_b, np.zeros((n, 3)))
    return imu, np.array(stance), q


def test_known_strides_are_recovered() -> None:
    imu, stance, q = strides()
    r = zupt_navigate(imu, stance, q, ZuptConfig(gravity_m_s2=G))
    assert r.n_strides == 5
    assert np.allclose(r.stride_lengths_m, 0.7, atol=0.01)
    assert r.distance_m == pytest.approx(3.5, rel=0.01)
    end = r.positions_m[-1]
    assert np.allclose(end[:2], 3.5 * np.array([np.cos(0.4), np.sin(0.4)]), atol=0.03)
    assert abs(end[2]) < 0.02
    assert np.all(r.velocities_m_s[stance] == 0.0)
    assert np.allclose(r.stride_yaw_rad, 0.4)


def test_dedrift_removes_an_accelerometer_bias() -> None:
    imu, stance, q = strides(bias=0.15)
    fixed = zupt_navigate(imu, stance, q, ZuptConfig(gravity_m_s2=G))
    raw = zupt_navigate(imu, stance, q, ZuptConfig(gravity_m_s2=G, dedrift=False))
    truth = 3.5 * np.array([np.cos(0.4), np.sin(0.4)])
    err_fixed = np.linalg.norm(fixed.positions_m[-1, :2] - truth)
    err_raw = np.linalg.norm(raw.positions_m[-1, :2] - truth)
    assert err_fixed < 0.03 < err_raw


def test_gravity_is_estimated_from_stance() -> None:
    imu, stance, q = strides()
    r = zupt_navigate(imu, stance, q)
    assert r.gravity_m_s2 == pytest.approx(G, abs=0.01)


def test_velocity_segments_by_hand() -> None:
    acc = np.zeros((6, 3))
    acc[1:4, 0] = 1.0
    stance = np.array([True, False, False, False, True, True])
    t = np.arange(6, dtype=float)
    v = zupt_velocity(acc, t, stance, np.ones(5), dedrift=False)
    assert v[:, 0].tolist() == [0.0, 0.5, 1.5, 2.5, 0.0, 0.0]
    vd = zupt_velocity(acc, t, stance, np.ones(5), dedrift=True)
    # drift at touchdown was 3.0 over 4 s: removed linearly
    assert np.allclose(vd[:, 0], [0.0, 0.5 - 0.75, 1.5 - 1.5, 2.5 - 2.25, 0.0, 0.0])


def test_bad_inputs() -> None:
    imu, stance, q = strides(2)
    with pytest.raises(ValueError, match="match"):
        zupt_navigate(imu, stance[:-1], q)
    acc = imu.accel_m_s2.copy()
    acc[30] = np.nan
    t = imu.t_s.copy()
    t[200:] += 1.0  # a 1 s gap in the middle of a swing
    r = zupt_navigate(ImuSeries(t, acc, imu.gyro_rad_s), stance, q)
    assert r.meta == {"n_gaps": 1, "n_bad_samples": 1}
    assert np.all(np.isfinite(r.positions_m))


def test_simulated_straight_walk_end_to_end() -> None:
    from freewalk.sim.imu_walks import simulate_walk

    w = simulate_walk("straight", seed=1)
    tr = track_foot(w.foot, FootTrackConfig())
    assert tr.zupt.n_strides == len(w.steps)
    true_len = w.footprint_length_m()
    assert tr.zupt.distance_m == pytest.approx(true_len, rel=0.02)
    fp = np.array([w.steps[0].start_xy_m] + [s.end_xy_m for s in w.steps])
    err = footprint_error(tr, fp - fp[0], np.arange(len(fp)))
    assert err["mean_error_pct"] < 2.0
