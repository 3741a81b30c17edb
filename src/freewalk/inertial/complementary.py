"""Adaptive-gain quaternion complementary filter (dissertation Ch. II-B, Fig. 18-19).

Bachmann / Yun et al. (refs [29], [30] of the dissertation; Yun et al., IEEE TIM
61(7), 2012).  The dynamic branch integrates the gyro (eq. 2.4-2.5):

    q_dot = 1/2 q (x) (0, omega_b)          omega in the body (FLU) frame, rad/s

which over one step with constant omega is exactly q_w = q (x) exp(omega dt / 2).
The static branch is FQA (:mod:`freewalk.inertial.fqa`).  The filter adds k times
the difference between them (Fig. 18: e(t) = k (q_FQA - q_hat)), so one discrete step is

    q_hat_k = normalise(q_w + min(1, k dt) (q_FQA' - q_w))

with q_FQA' = -q_FQA when q_FQA . q_w < 0 (the q / -q hemisphere check: both are
the same rotation, and the linear blend must not cross the double cover).  The
gain adapts to the gait phase: high in stance (the foot is still, so the
accelerometer sees only gravity), low in swing.  The dissertation gives no values
for k; the defaults below are our choice, made parameters: a time constant of 0.1 s
in stance and k = 0 in swing (the lowest gain: gyro only, because in swing the
accelerometer measures the foot's motion; on the synthetic walks even k = 0.05/s
raised the tilt error from 0.07 to 0.3 deg RMS).  Without a magnetometer FQA's yaw
is taken from q_w, so yaw is pure gyro integration.

All in our frames: q maps the FLU sensor into ENU; accel is the specific force
(+g up at rest).  ``complementary_step`` is the pure step function,
``ComplementaryFilter`` its stateful wrapper, ``complementary_batch`` runs a series.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from freewalk.core.messages import ImuSample, ImuSeries
from freewalk.core.types import FloatArray
from freewalk.geometry.scalar import Quat, quat_mul
from freewalk.inertial.fqa import MAG_NORTH_ENU, fqa_tuple

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ComplementaryConfig:
    """Gains and limits of the adaptive complementary filter.

    gain_stance_per_s / gain_swing_per_s: k of Fig. 18 (1/s) in stance and swing
    ("higher in stance, lower in swing", Ch. II-B; values are ours, 0 = gyro only).
    use_mag: let the magnetometer set yaw (else yaw = gyro only).
    mag_ref: the reference field in ENU (only its horizontal direction matters;
    default magnetic north = +y, i.e. no declination).
    max_dt_s: a gap longer than this re-initialises from FQA (yaw kept) and is counted.
    """

    gain_stance_per_s: float = 10.0
    gain_swing_per_s: float = 0.0
    use_mag: bool = True
    mag_ref: tuple[float, float, float] = MAG_NORTH_ENU
    max_dt_s: float = 0.5


@dataclass(frozen=True)
class OrientationState:
    """The filter's state: q (ENU <- FLU), the last sample time, counters."""

    q: FloatArray
    t_s: float
    n_samples: int = 0
    n_gaps: int = 0
    n_repeats: int = 0
    n_bad: int = 0


def _gyro_step(q: Quat, w: Vec3, dt: float) -> Quat:
    """q (x) exp(omega dt / 2): the exact solution of eq. 2.4 for constant omega."""
    wx, wy, wz = w
    n = math.sqrt(wx * wx + wy * wy + wz * wz)
    h = 0.5 * n * dt
    if n < 1e-12:
        return q
    s = math.sin(h) / n
    return quat_mul(q, (math.cos(h), wx * s, wy * s, wz * s))


def _blend(q_w: Quat, q_s: Quat, alpha: float) -> Quat:
    """normalise(q_w + alpha (q_s' - q_w)) with the hemisphere check on q_s."""
    if q_w[0] * q_s[0] + q_w[1] * q_s[1] + q_w[2] * q_s[2] + q_w[3] * q_s[3] < 0.0:
        q_s = (-q_s[0], -q_s[1], -q_s[2], -q_s[3])
    b = 1.0 - alpha
    r = (
        b * q_w[0] + alpha * q_s[0],
        b * q_w[1] + alpha * q_s[1],
        b * q_w[2] + alpha * q_s[2],
        b * q_w[3] + alpha * q_s[3],
    )
    n = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3])
    return (r[0] / n, r[1] / n, r[2] / n, r[3] / n)


def _finite(v: Vec3) -> bool:
    return math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])


def _core(
    q: Quat | None,
    dt: float,
    a: Vec3,
    w: Vec3,
    m: Vec3 | None,
    in_stance: bool,
    cfg: ComplementaryConfig,
) -> tuple[Quat | None, int]:
    """One step on floats; returns (q, event) with event 0 ok, 1 gap, 2 repeat, 3 bad."""
    if m is not None and (not cfg.use_mag or not _finite(m)):
        m = None
    if q is None or dt > cfg.max_dt_s:
        q0 = fqa_tuple(a, m, q, cfg.mag_ref) if _finite(a) else None
        if q0 is None:
            return q, 3  # an unusable first (or post-gap) sample: counted, state kept
        return q0, (1 if q is not None else 0)
    if not dt > 0.0:
        return q, 2
    if not (_finite(a) and _finite(w)):
        return q, 3
    # dynamic branch: integrate the gyro
    q_w = _gyro_step(q, w, dt)
    # static branch: FQA, with yaw from q_w when there is no magnetometer
    q_s = fqa_tuple(a, m, q_w, cfg.mag_ref)
    if q_s is None:
        return q_w, 3
    # adaptive gain: high in stance, low in swing
    k = cfg.gain_stance_per_s if in_stance else cfg.gain_swing_per_s
    return _blend(q_w, q_s, min(1.0, k * dt)), 0


def initial_state() -> OrientationState:
    """An empty state: the first sample initialises q from FQA."""
    return OrientationState(q=np.full(4, np.nan), t_s=float("nan"))


def complementary_step(
    state: OrientationState,
    sample: ImuSample,
    in_stance: bool,
    config: ComplementaryConfig = ComplementaryConfig(),
) -> OrientationState:
    """Advance the filter by one sample (pure: returns a new state)."""
    q = None if not np.isfinite(state.q[0]) else tuple(state.q.tolist())
    dt = sample.t_s - state.t_s if math.isfinite(state.t_s) else 0.0
    a = tuple(sample.accel_m_s2.tolist())
    w = tuple(sample.gyro_rad_s.tolist())
    m = None if sample.mag_t is None else tuple(sample.mag_t.tolist())
    q_new, ev = _core(q, dt, a, w, m, in_stance, config)
    return OrientationState(
        q=np.full(4, np.nan) if q_new is None else np.array(q_new),
        t_s=max(sample.t_s, state.t_s) if math.isfinite(state.t_s) else sample.t_s,
        n_samples=state.n_samples + 1,
        n_gaps=state.n_gaps + (ev == 1),
        n_repeats=state.n_repeats + (ev == 2),
        n_bad=state.n_bad + (ev == 3),
    )


class ComplementaryFilter:
    """Stateful wrapper for streaming: ``update(sample, in_stance) -> q`` [w, x, y, z]."""

    def __init__(self, config: ComplementaryConfig = ComplementaryConfig()) -> None:
        self.config = config
        self._q: Quat | None = None
        self._t = float("nan")
        self.counts = {"samples": 0, "gaps": 0, "repeats": 0, "bad": 0}

    @property
    def q(self) -> FloatArray:
        return np.full(4, np.nan) if self._q is None else np.array(self._q)

    def update(self, sample: ImuSample, in_stance: bool) -> FloatArray:
        return np.array(self.update_tuple(sample, in_stance))

    def update_tuple(self, sample: ImuSample, in_stance: bool) -> Quat:
        """update() without the array: the fastest streaming call (NaNs before the first fix)."""
        t = sample.t_s
        dt = t - self._t if self._q is not None else 0.0
        m = None if sample.mag_t is None else tuple(sample.mag_t.tolist())
        q, ev = _core(
            self._q,
            dt,
            tuple(sample.accel_m_s2.tolist()),
            tuple(sample.gyro_rad_s.tolist()),
            m,
            in_stance,
            self.config,
        )
        self._q = q
        if not t < self._t:
            self._t = t
        c = self.counts
        c["samples"] += 1
        if ev:
            c[("", "gaps", "repeats", "bad")[ev]] += 1
        return q if q is not None else (math.nan, math.nan, math.nan, math.nan)


def complementary_batch(
    imu: ImuSeries, stance: NDArray[np.bool_], config: ComplementaryConfig = ComplementaryConfig()
) -> FloatArray:
    """The filter over a whole series; (N, 4) quaternions (NaN rows before the first fix)."""
    n = len(imu)
    if stance.shape != (n,):
        raise ValueError(f"stance has shape {stance.shape}, expected ({n},)")
    t = imu.t_s.tolist()
    acc = imu.accel_m_s2.tolist()
    gyr = imu.gyro_rad_s.tolist()
    mag = imu.mag_t.tolist() if (imu.mag_t is not None and config.use_mag) else None
    st = stance.tolist()
    out = np.empty((n, 4))
    q: Quat | None = None
    t_prev = math.nan
    for i in range(n):
        dt = t[i] - t_prev if q is not None else 0.0
        q, _ = _core(q, dt, acc[i], gyr[i], None if mag is None else mag[i], st[i], config)
        if not t[i] < t_prev:
            t_prev = t[i]
        out[i] = q if q is not None else math.nan
    return out
