"""Gait-phase detection: stance when the foot's angular rate about x and y is small.

Dissertation Ch. V-B.2, eq. 5.2: |omega_xy| = sqrt(omega_x^2 + omega_y^2); the foot
is in swing when |omega_xy| > 1.0 rad/s, otherwise in stance.  The z rate is not
used, so a foot turning in place on the ground stays in stance.  The magnitude is
the same in FRD and FLU (y and z only change sign), so eq. 5.2 needs no translation.

A bare threshold chatters around heel strike and toe-off, so two guards are added
(our choice, parameters; off = the dissertation's rule):

* hysteresis: enter swing above ``threshold_rad_s``, leave it only below
  ``release_rad_s`` (<= threshold);
* minimum stance duration: the quiet state must have lasted ``min_stance_s``
  before the sample counts as stance (a brief lull mid-swing is not a ZUPT);
* an optional accelerometer gate: quiet also needs | |a| - g | <= ``accel_tol_m_s2``.
  On the real GX5 walks the pitch rate crosses zero mid-swing, so |omega_xy| alone
  dips below 1 rad/s for 5-80 ms while the foot moves at several m/s; there
  | |a| - g | is 2-30 m/s^2, against 0.3-2.3 m/s^2 in true stance.  None (the
  default) is the dissertation's rule; ``ZUPT_GAIT`` below is the setting the
  foot dead reckoning uses.

The rule is causal, so the streaming detector and the vectorised batch agree
sample for sample.  Repeated or non-monotonic timestamps do not advance the
duration counter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from freewalk.core.messages import ImuSample, ImuSeries
from freewalk.core.types import BoolArray
from freewalk.errors import ConfigError


@dataclass(frozen=True)
class GaitConfig:
    """threshold_rad_s: eq. 5.2's 1.0 rad/s; release_rad_s: hysteresis (None = threshold);
    min_stance_s: the quiet time before stance is declared (0 = the bare rule)."""

    threshold_rad_s: float = 1.0
    release_rad_s: float | None = None
    min_stance_s: float = 0.05
    accel_tol_m_s2: float | None = None
    gravity_m_s2: float = 9.80665

    def validated(self) -> GaitConfig:
        rel = self.threshold_rad_s if self.release_rad_s is None else self.release_rad_s
        if not (self.threshold_rad_s > 0 and 0 < rel <= self.threshold_rad_s):
            raise ConfigError(
                f"gait thresholds must satisfy 0 < release ({rel}) <= "
                f"threshold ({self.threshold_rad_s}) rad/s"
            )
        if self.accel_tol_m_s2 is not None and not self.accel_tol_m_s2 > 0:
            raise ConfigError(f"accel_tol_m_s2 must be > 0, got {self.accel_tol_m_s2}")
        if not self.min_stance_s >= 0:
            raise ConfigError(f"min_stance_s must be >= 0, got {self.min_stance_s}")
        return self

    @property
    def release(self) -> float:
        return self.threshold_rad_s if self.release_rad_s is None else self.release_rad_s


class GaitPhaseDetector:
    """Streaming detector: ``update(sample) -> True`` while the foot is in stance."""

    def __init__(self, config: GaitConfig = GaitConfig()) -> None:
        self.config = config.validated()
        self._quiet = True  # hysteresis state (starts quiet: a walk starts standing)
        self._quiet_since = math.nan
        self._t = -math.inf

    def update(self, sample: ImuSample) -> bool:
        g = sample.gyro_rad_s
        dev = 0.0
        if self.config.accel_tol_m_s2 is not None:
            a = sample.accel_m_s2
            dev = abs(
                math.sqrt(float(a[0]) ** 2 + float(a[1]) ** 2 + float(a[2]) ** 2)
                - self.config.gravity_m_s2
            )
        return self.update_rate(sample.t_s, math.hypot(float(g[0]), float(g[1])), dev)

    def update_rate(self, t_s: float, w_xy_rad_s: float, accel_dev_m_s2: float = 0.0) -> bool:
        """The same rule from a time, |omega_xy| (eq. 5.2) and | |a| - g |."""
        c = self.config
        t = t_s if t_s > self._t else self._t  # never step back in time
        self._t = t
        tol = c.accel_tol_m_s2
        if not w_xy_rad_s <= c.threshold_rad_s or (tol is not None and not accel_dev_m_s2 <= tol):
            self._quiet = False  # NaN counts as motion
        elif w_xy_rad_s < c.release or (self._quiet and w_xy_rad_s <= c.threshold_rad_s):
            if not self._quiet or math.isnan(self._quiet_since):
                self._quiet_since = t
            self._quiet = True
        if not self._quiet:
            self._quiet_since = math.nan
            return False
        return t - self._quiet_since >= c.min_stance_s


def omega_xy(imu: ImuSeries) -> NDArray[np.float64]:
    """|omega_xy| (eq. 5.2) of every sample, rad/s."""
    return np.asarray(np.hypot(imu.gyro_rad_s[:, 0], imu.gyro_rad_s[:, 1]), dtype=float)


def detect_stance(imu: ImuSeries, config: GaitConfig = GaitConfig()) -> BoolArray:
    """Stance flags for a whole series (vectorised; equal to GaitPhaseDetector's)."""
    c = config.validated()
    n = len(imu)
    if n == 0:
        return np.zeros(0, dtype=bool)
    w = omega_xy(imu)
    t = np.maximum.accumulate(imu.t_s)
    # hysteresis: +1 forces quiet, -1 forces motion, 0 keeps the previous state
    event = np.zeros(n, dtype=np.int8)
    event[w < c.release] = 1
    motion = ~(w <= c.threshold_rad_s)
    if c.accel_tol_m_s2 is not None:
        dev = np.abs(np.linalg.norm(imu.accel_m_s2, axis=1) - c.gravity_m_s2)
        motion |= ~(dev <= c.accel_tol_m_s2)
    event[motion] = -1
    idx = np.where(event != 0, np.arange(n), -1)
    last = np.maximum.accumulate(idx)
    quiet = np.where(last >= 0, event[np.maximum(last, 0)] == 1, True)
    # time since the current quiet run began
    start = np.r_[True, ~quiet[:-1]] & quiet
    run_start = np.maximum.accumulate(np.where(start, np.arange(n), 0))
    return np.asarray(quiet & (t - t[run_start] >= c.min_stance_s), dtype=bool)


def stance_intervals(stance: BoolArray) -> NDArray[np.int64]:
    """(K, 2) [first, last+1) index pairs of each run of stance samples."""
    s = np.asarray(stance, dtype=bool)
    d = np.diff(np.r_[0, s.astype(np.int8), 0])
    return np.column_stack([np.flatnonzero(d == 1), np.flatnonzero(d == -1)]).astype(np.int64)
