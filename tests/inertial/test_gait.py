"""Gait-phase detection (eq. 5.2): threshold semantics, guards, streaming = batch."""

from __future__ import annotations

import numpy as np
import pytest

from freewalk.core.messages import ImuSeries
from freewalk.errors import ConfigError
from freewalk.inertial.gait import (
    GaitConfig,
    GaitPhaseDetector,
    detect_stance,
    omega_xy,
    stance_intervals,
)

G = 9.80665


def series(w: np.ndarray, fs: float = 100.0, acc: np.ndarray | None = None) -> ImuSeries:
    n = w.shape[0]
    a = np.tile([0.0, 0.0, G], (n, 1)) if acc is None else acc
    return ImuSeries(np.arange(n) / fs, a, w)


def test_threshold_is_on_x_and_y_only() -> None:
    w = np.zeros((50, 3))
    w[:, 2] = 5.0  # turning in place on the ground: still stance
    w[:, 0] = 0.6
    w[:, 1] = 0.7  # |w_xy| = 0.92 < 1.0
    assert detect_stance(series(w), GaitConfig(min_stance_s=0.0)).all()
    w[:, 1] = 0.9  # |w_xy| = 1.08 > 1.0
    assert not detect_stance(series(w), GaitConfig(min_stance_s=0.0)).any()
    assert omega_xy(series(w))[0] == pytest.approx(np.hypot(0.6, 0.9))


def test_minimum_stance_duration_rejects_short_lulls() -> None:
    w = np.full((100, 3), 3.0)
    w[40:43] = 0.0  # 30 ms lull at 100 Hz
    w[60:90] = 0.0  # 300 ms stance
    st = detect_stance(series(w), GaitConfig(min_stance_s=0.05))
    assert not st[40:43].any()
    assert not st[60:65].any() and st[65:90].all()


def test_hysteresis_holds_between_thresholds() -> None:
    w = np.zeros((6, 3))
    w[:, 0] = [0.5, 1.5, 0.9, 0.9, 0.7, 0.9]
    st = detect_stance(series(w), GaitConfig(release_rad_s=0.8, min_stance_s=0.0))
    assert st.tolist() == [True, False, False, False, True, True]


def test_accel_gate() -> None:
    acc = np.tile([0.0, 0.0, G], (10, 1))
    acc[5] = [0.0, 0.0, G + 5.0]
    st = detect_stance(
        series(np.zeros((10, 3)), acc=acc), GaitConfig(min_stance_s=0.0, accel_tol_m_s2=2.0)
    )
    assert st.tolist() == [True] * 5 + [False] + [True] * 4


@pytest.mark.parametrize(
    "cfg",
    [
        GaitConfig(),
        GaitConfig(release_rad_s=0.6, min_stance_s=0.03),
        GaitConfig(min_stance_s=0.0, accel_tol_m_s2=1.5),
    ],
)
def test_streaming_equals_batch(cfg: GaitConfig) -> None:
    rng = np.random.default_rng(11)
    n = 3000
    w = rng.normal(0.0, 1.0, (n, 3)) * np.abs(np.sin(np.arange(n) / 40.0))[:, None] * 1.5
    w[100] = np.nan
    acc = np.tile([0.0, 0.0, G], (n, 1)) + rng.normal(0.0, 1.0, (n, 3))
    t = np.arange(n) / 200.0
    t[500] = t[499]  # a repeated timestamp
    imu = ImuSeries(t, acc, w)
    det = GaitPhaseDetector(cfg)
    stream = np.array([det.update(s) for s in imu])
    assert np.array_equal(stream, detect_stance(imu, cfg))
    assert 0.05 < stream.mean() < 0.95
    assert not stream[100]


@pytest.mark.parametrize(
    "cfg",
    [
        GaitConfig(threshold_rad_s=0.0),
        GaitConfig(release_rad_s=2.0),
        GaitConfig(min_stance_s=-1.0),
        GaitConfig(accel_tol_m_s2=0.0),
    ],
)
def test_invalid_config(cfg: GaitConfig) -> None:
    with pytest.raises(ConfigError):
        GaitPhaseDetector(cfg)


def test_stance_intervals() -> None:
    s = np.array([1, 1, 0, 0, 1, 0, 1, 1, 1], dtype=bool)
    assert stance_intervals(s).tolist() == [[0, 2], [4, 5], [6, 9]]
    assert stance_intervals(np.zeros(3, dtype=bool)).shape == (0, 2)
    assert detect_stance(ImuSeries(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))).size == 0
