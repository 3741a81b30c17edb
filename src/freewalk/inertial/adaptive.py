"""A zero-velocity detector whose threshold follows the gait: one setting for walking and running.

The SHOE/GLRT statistic T_k (Skog et al. 2010, ``shoe.py``) separates a still
foot from a moving one by decades, but where the boundary lies moves with the
gait: a running foot's short stance, full of heel-strike impacts, scores
several decades higher than a walking foot's (on the PyShoe Vicon walks the
per-walk best SHOE threshold spans 10^4.3 to 10^7.0).  So the threshold is set
from the recent gait itself, on a log scale, by

    L_k    = log10 T_k                                            (statistic)
    lo_k   = min  L_j over the last ``window_s`` seconds           (stance floor)
    hi_k   = max  L_j over the same window                         (swing energy)
    thr_k  = clip(lo_k + alpha (hi_k - lo_k), floor, ceiling)      (adaptive threshold)
    still_k = L_k < thr_k

i.e. a fixed fraction ``alpha`` of the way from the quietest to the most
energetic sample of the last strides.  When the foot has stood for a whole
window (hi - lo small) the clip keeps everything under ``floor`` still and
never accepts anything above ``ceiling``.  The windows trail the sample, so the
rule is causal (the streaming and batch forms agree; the SHOE window's own
W//2-sample centring is the only look-ahead).

**The stance floor of slow walks** (``stance_hold_s``).  lo_k is meant to be the
quiet level of the last stance.  In a slow shuffle or pivot a "swing" lasts
1.5-2 s, longer than the window, so the window can hold no stance at all: lo then
rises to the slow swing's own level (10^3.8-10^4.5), the threshold follows it, and
the slow motion is called still (on the PyShoe walks it covered 7-26 % of the walk
the authors' labels call motion).  So the quietest level of the most recent
stance (a run of raw still flags) is held for ``stance_hold_s`` after that stance
ended:

    lo_k = min(lo_k, m_s)   if the last stance ended at most stance_hold_s ago
                            (m_s: the minimum of L over that stance)

Held longer, it breaks the other way: a stand followed by running keeps the
standing floor, the threshold stays low, and the first running stances (10^5+,
full of impacts) are missed (2017-11-27-11-19-16, the first running stance 1.9 s
after a 2.8 s stand).  The hold is sequential (each flag depends on the stances
before it), so the batch runs the same per-sample loop as the streaming detector.

An optional accelerometer gate (``accel_tol_m_s2``) also requires
| |a| - g | to be small, with g the median |a| of the samples the threshold
calls still (on the GX5 walks the statistic dips mid-swing while the foot
accelerates; see gait.py).

Stride counting: a stance shorter than ``min_stance_s`` is dropped (a mid-swing
lull) and a "swing" shorter than ``min_swing_s`` between two stances is closed
(a flicker inside one stance, or a shuffle that does not move the foot), so
turns, shuffles and stops neither add nor drop strides.

``alpha``, ``floor``, ``stance_hold_s`` and ``min_stance_s`` are chosen in
``benchmarks/inertial.py`` by leave-one-out over the shared real walks; the defaults
below are that benchmark's in-sample pick on all walks (its out-of-sample figures are
the ones to quote).  The candidate values (the hold's 2 s among them) were proposed
after looking at the worst walks.  ``window_s`` (1.5 s: about one stride at a slow
walk), ``ceiling`` and ``min_swing_s`` were set by hand, not tuned.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from freewalk.core.messages import ImuSample, ImuSeries
from freewalk.core.types import BoolArray, FloatArray
from freewalk.errors import ConfigError
from freewalk.inertial.gait import stance_intervals
from freewalk.inertial.shoe import ShoeConfig, ShoeWindow, shoe_statistic


@dataclass(frozen=True)
class AdaptiveConfig:
    """The gait-adaptive SHOE threshold (see the module docstring for each symbol)."""

    alpha: float = 0.3
    window_s: float = 1.5
    floor: float = 3.75  # log10 T: always still below this
    ceiling: float = 6.5  # log10 T: never still above this
    # the last stance's quiet level stays the floor lo for this long after it (0: off)
    stance_hold_s: float = 2.0
    window_shoe_s: float = 0.025  # SHOE window (5 samples at 200 Hz)
    min_stance_s: float = 0.02
    min_swing_s: float = 0.08
    accel_tol_m_s2: float | None = None  # also require | |a| - g | <= this (None: off)
    shoe: ShoeConfig = field(default_factory=ShoeConfig)

    def validated(self) -> AdaptiveConfig:
        if not (0 < self.alpha < 1 and self.window_s > 0 and self.floor <= self.ceiling):
            raise ConfigError(f"invalid adaptive detector parameters: {self}")
        if (
            self.min_stance_s < 0
            or self.min_swing_s < 0
            or self.window_shoe_s <= 0
            or self.stance_hold_s < 0
        ):
            raise ConfigError(f"invalid adaptive detector durations: {self}")
        return self


def log_statistic(imu: ImuSeries, config: AdaptiveConfig) -> FloatArray:
    """log10 of the SHOE statistic, with its window set in seconds for the series' rate."""
    rate = imu.rate_hz if len(imu) > 1 and np.isfinite(imu.rate_hz) else 200.0
    w = max(1, round(config.window_shoe_s * rate))
    shoe = ShoeConfig(
        window=w,
        sigma_a_m_s2=config.shoe.sigma_a_m_s2,
        sigma_w_rad_s=config.shoe.sigma_w_rad_s,
        gamma=config.shoe.gamma,
        gravity_m_s2=config.shoe.gravity_m_s2,
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        lt = np.log10(shoe_statistic(imu, shoe))
    return np.asarray(np.where(np.isfinite(lt), lt, np.inf), dtype=float)  # NaN: motion


def adaptive_threshold(log_t: FloatArray, n_window: int, config: AdaptiveConfig) -> FloatArray:
    """thr_k from the trailing min and max of log T over ``n_window`` samples."""
    n = log_t.shape[0]
    n_window = max(1, min(int(n_window), max(n, 1)))
    finite = np.where(np.isfinite(log_t), log_t, config.ceiling + 10.0)
    origin = (n_window - 1) // 2  # shift the centred filter so it only looks back
    from scipy.ndimage import maximum_filter1d, minimum_filter1d  # 0.3 s to import: on use

    lo = minimum_filter1d(finite, n_window, mode="nearest", origin=origin)
    hi = maximum_filter1d(finite, n_window, mode="nearest", origin=origin)
    thr = lo + config.alpha * (hi - lo)
    return np.asarray(np.clip(thr, config.floor, config.ceiling), dtype=float)


class ThresholdState:
    """The per-sample threshold: trailing min / max of log T (monotonic deques, O(1)
    amortised) and the held quiet level of the last stance.  ``step(x)`` takes log T
    (``inf`` or NaN: motion) and returns the raw still flag.  The batch (with a hold)
    and the streaming detector both run this, so they agree sample for sample."""

    def __init__(self, n_window: int, n_hold: int, config: AdaptiveConfig) -> None:
        self.config = config
        self._n = max(1, int(n_window))
        self._n_hold = int(n_hold)
        self._motion = config.ceiling + 10.0  # a NaN or infinite statistic: motion
        self._lo: deque[tuple[int, float]] = deque()
        self._hi: deque[tuple[int, float]] = deque()
        self._k = 0
        self._in_stance = False
        self._cur_min = math.inf  # the minimum of the stance in progress
        self._held_min = math.inf  # ... of the last finished stance
        self._held_end = -(1 << 62)  # the sample after it

    def step(self, lt: float) -> bool:
        c = self.config
        x = lt if lt < math.inf else self._motion  # NaN compares False: motion
        k = self._k
        self._k = k + 1
        lo, hi = self._lo, self._hi
        while lo and lo[-1][1] >= x:
            lo.pop()
        lo.append((k, x))
        if lo[0][0] <= k - self._n:
            lo.popleft()
        while hi and hi[-1][1] <= x:
            hi.pop()
        hi.append((k, x))
        if hi[0][0] <= k - self._n:
            hi.popleft()
        vlo, vhi = lo[0][1], hi[0][1]
        if k - self._held_end <= self._n_hold and self._held_min < vlo:
            vlo = self._held_min
        thr = min(max(vlo + c.alpha * (vhi - vlo), c.floor), c.ceiling)
        still = x < thr
        if still:
            self._cur_min = x if not self._in_stance else min(self._cur_min, x)
            self._in_stance = True
        elif self._in_stance:
            self._in_stance = False
            self._held_min = self._cur_min
            self._held_end = k
        return still


def raw_flags(log_t: FloatArray, rate_hz: float, config: AdaptiveConfig) -> BoolArray:
    """log T < thr for every sample, before the stride clean-up."""
    n_window = round(config.window_s * rate_hz)
    if config.stance_hold_s <= 0:  # no hold: the vectorised form
        return np.asarray(log_t < adaptive_threshold(log_t, n_window, config), dtype=bool)
    state = ThresholdState(n_window, round(config.stance_hold_s * rate_hz), config)
    return np.array([state.step(x) for x in log_t.tolist()], dtype=bool)


def clean_phases(
    stance: BoolArray, t_s: FloatArray, min_stance_s: float, min_swing_s: float
) -> BoolArray:
    """Close swings shorter than min_swing_s, then drop stances shorter than min_stance_s."""
    out = np.asarray(stance, dtype=bool).copy()
    iv = stance_intervals(out)
    for (_, b), (a2, _) in itertools.pairwise(iv):
        if t_s[a2] - t_s[b - 1] < min_swing_s:
            out[b:a2] = True
    for a, b in stance_intervals(out):
        if t_s[b - 1] - t_s[a] < min_stance_s:
            out[a:b] = False
    return out


def detect_adaptive(imu: ImuSeries, config: AdaptiveConfig = AdaptiveConfig()) -> BoolArray:
    """Stance flags with the gait-adaptive threshold, then the stride-count clean-up."""
    c = config.validated()
    n = len(imu)
    if n == 0:
        return np.zeros(0, dtype=bool)
    lt = log_statistic(imu, c)
    rate = imu.rate_hz if n > 1 and np.isfinite(imu.rate_hz) else 200.0
    still = raw_flags(lt, rate, c)
    if c.accel_tol_m_s2 is not None:  # the accelerometer gate of gait.py, same g
        g = float(np.median(np.linalg.norm(imu.accel_m_s2[still], axis=1))) if still.any() else 9.81
        with np.errstate(invalid="ignore"):
            still &= np.abs(np.linalg.norm(imu.accel_m_s2, axis=1) - g) <= c.accel_tol_m_s2
    t = np.maximum.accumulate(imu.t_s)
    return clean_phases(still, t, c.min_stance_s, c.min_swing_s)


class AdaptiveDetector:
    """Streaming form of the adaptive threshold: ``update(sample) -> bool`` (the raw flag).

    The SHOE statistic of the W most recent samples is the batch's centred statistic of
    sample k - (W - 1 - (W - 1) // 2), so the flag returned at sample k is the batch's
    ``log T < thr`` for that sample (a delay of W//2 samples, 10 ms at 200 Hz).  The
    trailing min / max use monotonic deques (O(1) amortised).  The batch's stride clean-up
    (``clean_phases``) needs the next samples and is not part of the streaming flag;
    ``min_stance_s`` is applied causally here (a stance counts once it has lasted that long).
    """

    def __init__(self, rate_hz: float, config: AdaptiveConfig = AdaptiveConfig()) -> None:
        c = config.validated()
        self.config = c
        w = max(1, round(c.window_shoe_s * rate_hz))
        self._shoe = ShoeWindow(replace(c.shoe, window=w))
        self._state = ThresholdState(
            round(c.window_s * rate_hz), round(c.stance_hold_s * rate_hz), c
        )
        self._k = 0
        self._since = -1
        self._dt = 1.0 / rate_hz

    def update(self, sample: ImuSample) -> bool:
        ax, ay, az = sample.accel_m_s2.tolist()
        wx, wy, wz = sample.gyro_rad_s.tolist()
        t_stat = self._shoe.push(ax, ay, az, wx, wy, wz)
        lt = math.log10(t_stat) if t_stat > 0.0 and t_stat < math.inf else math.inf
        k = self._k
        self._k = k + 1
        if not self._state.step(lt):
            self._since = -1
            return False
        if self._since < 0:
            self._since = k
        return (k - self._since) * self._dt >= self.config.min_stance_s
