"""The gait-adaptive zero-velocity detector: synthetic truth, one setting, causal, bad input."""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from pathlib import Path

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


def test_a_slow_swing_longer_than_the_window_is_motion() -> None:
    """Strides (stance 10^1.7, swing 10^6), then a slow shuffle: 2 s of log T at 4.0-4.4,
    longer than the 1.5 s window.  Without the hold the window's minimum rises to the
    shuffle's own level and the threshold follows it into the motion; holding the last
    stance's quiet level keeps it at the floor, so the whole shuffle is motion."""
    from freewalk.inertial.adaptive import ThresholdState

    rate = 200
    rng = np.random.default_rng(3)
    stride = np.r_[np.full(80, 1.7), np.full(140, 6.0)]  # 0.4 s stance, 0.7 s swing
    slow = 4.2 + 0.2 * np.sin(np.arange(400) * 0.3)  # a 2 s shuffle
    lt = np.r_[np.tile(stride, 4), np.full(80, 1.7), slow] + rng.normal(0, 0.02, 1360)
    shuffle = slice(1360 - 400, 1360)
    for hold_s, expect_still in ((0.0, True), (2.0, False)):
        cfg = AdaptiveConfig(stance_hold_s=hold_s)
        st = ThresholdState(round(cfg.window_s * rate), round(hold_s * rate), cfg)
        flags = np.array([st.step(x) for x in lt.tolist()])
        assert flags[shuffle].any() == expect_still, hold_s
        assert flags[880:960].all()  # the last stance before the shuffle
    # the batch runs the same state machine
    from freewalk.inertial.adaptive import raw_flags

    cfg = AdaptiveConfig()
    st = ThresholdState(round(cfg.window_s * rate), round(cfg.stance_hold_s * rate), cfg)
    assert np.array_equal(raw_flags(lt, rate, cfg), [st.step(x) for x in lt.tolist()])


def test_slow_walk_is_tracked_with_the_stance_hold(shared_data: Path) -> None:
    """PyShoe 2018-02-09-11-19-39: slow steps whose swings last 1.5-2 s.  Without the
    stance hold the slow swings were called still and the track is more than 3x the
    dataset authors' per-walk best; with it, under 3x.  At floor 3.5: the default floor,
    3.75, calls those swings still by itself (4.5x with the hold; see docs/inertial.md)."""
    from freewalk.inertial.evaluation import truth_error
    from freewalk.inertial.pipeline import FootTrackConfig, track_foot
    from freewalk.logs.sources import load_imu_log

    log = load_imu_log(shared_data / "imu/pyshoe-vicon/2018-02-09-11-19-39.mat")
    truth = np.asarray(log.meta["truth_positions_m"])
    best = float(log.meta["authors_best_error_m"])

    def error(cfg: AdaptiveConfig) -> float:
        tr = track_foot(log.imu, FootTrackConfig(adaptive=cfg))
        return float(truth_error(tr.zupt.positions_m, truth)["armse_2d_m"])

    held = AdaptiveConfig(floor=3.5)
    assert held.stance_hold_s > 0
    assert error(held) < 3.0 * best < error(replace(held, stance_hold_s=0.0))
    # the detector before the hold (alpha 0.2, floor 3.75, 40 ms) is above 3x as well
    before = AdaptiveConfig(alpha=0.2, floor=3.75, min_stance_s=0.04, stance_hold_s=0.0)
    assert error(before) > 3.0 * best
