"""The gait-adaptive zero-velocity detector: synthetic truth, one setting, causal, bad input."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from freewalk.core.messages import ImuSeries
from freewalk.errors import ConfigError
from freewalk.inertial.adaptive import AdaptiveConfig, clean_phases, detect_adaptive
from freewalk.inertial.gait import stance_intervals
from freewalk.sim.imu_walks import SyntheticWalk, simulate_walk


@cache
def walk(script: str, seed: int = 2) -> SyntheticWalk:
    return simulate_walk(script, seed=seed, head_rate_hz=10.0)


@pytest.mark.parametrize("script", ["turns90", "turn-in-place", "mixed-steps"])
def test_one_setting_finds_every_stance(script: str) -> None:
    w = walk(script)
    st = detect_adaptive(w.foot)
    truth = stance_intervals(w.truth.in_stance)
    found = stance_intervals(st)
    assert len(found) == len(truth), (len(found), len(truth))
    # agreement sample by sample (edges of a stance are ambiguous by a few samples)
    assert np.mean(st == w.truth.in_stance) > 0.9
    # never still while the true foot moves fast
    speed = np.linalg.norm(np.gradient(w.truth.foot_xyz_m, w.truth.t_foot_s, axis=0), axis=1)
    assert speed[st].max() < 0.5


def test_standing_only_is_all_stance() -> None:
    w = walk("turns90")
    still = w.truth.in_stance.copy()
    first = stance_intervals(still)[0]
    a, b = int(first[0]), int(first[1])
    imu = ImuSeries(w.foot.t_s[a:b], w.foot.accel_m_s2[a:b], w.foot.gyro_rad_s[a:b])
    assert detect_adaptive(imu).all()


def test_causal_prefix_agrees() -> None:
    """The threshold only looks back: a prefix gives the same flags (but the SHOE window's W//2)."""
    w = walk("turns90")
    n = 2000
    part = ImuSeries(w.foot.t_s[:n], w.foot.accel_m_s2[:n], w.foot.gyro_rad_s[:n])
    full = detect_adaptive(w.foot)[: n - 40]
    pre = detect_adaptive(part)[: n - 40]
    assert np.mean(full == pre) > 0.999


def test_clean_phases_closes_flicker_and_drops_lulls() -> None:
    t = np.arange(100) * 0.005
    st = np.zeros(100, dtype=bool)
    st[10:30] = True
    st[32:50] = True  # a 10 ms flicker inside one stance: closed
    st[70:72] = True  # a 5 ms lull mid-swing: dropped
    out = clean_phases(st, t, min_stance_s=0.02, min_swing_s=0.05)
    assert stance_intervals(out).tolist() == [[10, 50]]


def test_nan_samples_are_motion_and_bad_config_refused() -> None:
    w = walk("turns90")
    swing = np.flatnonzero(~w.truth.in_stance)
    k = int(swing[len(swing) // 2])
    acc = w.foot.accel_m_s2.copy()
    acc[k : k + 10] = np.nan  # a dropout mid-swing stays swing
    st = detect_adaptive(replace(w.foot, accel_m_s2=acc))
    assert not st[k : k + 10].any()
    with pytest.raises(ConfigError):
        detect_adaptive(w.foot, AdaptiveConfig(alpha=1.5))
    assert detect_adaptive(ImuSeries(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))).size == 0


def test_streaming_flag_is_the_batch_raw_flag_delayed() -> None:
    from freewalk.inertial.adaptive import AdaptiveDetector, adaptive_threshold, log_statistic

    w = walk("turns90")
    cfg = AdaptiveConfig(min_stance_s=0.0)
    n = 1500
    lt = log_statistic(w.foot, cfg)[:n]
    raw = lt < adaptive_threshold(lt, round(cfg.window_s * 200), cfg)
    det = AdaptiveDetector(200.0, cfg)
    flags = np.array([det.update(w.foot.sample(k)) for k in range(n)])
    delay = 2  # W = 5: the batch centres the SHOE window, the stream cannot
    # the batch pads its first windows; past them the two agree sample for sample
    assert np.array_equal(flags[delay + 10 : n], raw[10 : n - delay])
