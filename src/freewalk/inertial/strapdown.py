"""Zero-velocity-update strapdown navigation of a foot-mounted IMU (dissertation Fig. 17, 19).

The steps of Fig. 17, in our frames (FLU sensor, level ENU world, z up):

1. rotate the specific force into the world: a_w = q (0, a_b) q*      (eq. 5.1)
2. remove gravity: the specific force at rest is +g up, so a = a_w - (0, 0, g)
   (eq. 5.1 in NED adds g = (0, 0, g) because there the sensor reads -g on its
   down axis; in ENU the sign of the correction flips with the axis).
3. integrate to velocity (trapezoid), v = 0 at every stance sample (the ZUPT);
4. the velocity left at the end of each swing is the integrated error: remove it
   linearly over that swing (the de-drift of Foxlin 2005 / xio Gait-Tracking);
5. integrate velocity to position (trapezoid), origin at the first sample.

Gravity: by default g is the median |a| over the stance samples, which also
absorbs an accelerometer scale error (a parameter: give ``gravity_m_s2`` to fix it).
Strides are stance-to-stance: one footprint per stance interval, at the position
where the foot came to rest.  The whole computation is vectorised.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from freewalk.core.messages import ImuSeries
from freewalk.core.types import BoolArray, FloatArray
from freewalk.geometry.quaternion import q_to_euler, q_to_matrix
from freewalk.inertial.gait import stance_intervals


@dataclass(frozen=True)
class ZuptConfig:
    """gravity_m_s2: None = estimate from stance (|a| median); dedrift: step 4 on/off;
    max_dt_s: longer sample gaps are integrated as this long and counted."""

    gravity_m_s2: float | None = None
    dedrift: bool = True
    max_dt_s: float = 0.1


@dataclass(frozen=True, eq=False)
class ZuptResult:
    """Dead-reckoned foot track in a level ENU frame whose origin is the first sample."""

    t_s: FloatArray
    positions_m: FloatArray  # (N, 3)
    velocities_m_s: FloatArray  # (N, 3)
    stance: BoolArray  # (N,)
    stance_intervals: NDArray[np.int64]  # (K, 2) [first, last + 1)
    stride_t_s: FloatArray  # (K,) time the foot came to rest
    stride_positions_m: FloatArray  # (K, 3) one footprint per stance
    stride_yaw_rad: FloatArray  # (K,) foot heading (ENU, CCW) at mid-stance
    gravity_m_s2: float
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def n_strides(self) -> int:
        """Stance-to-stance strides (footprints minus one)."""
        return max(0, int(self.stride_positions_m.shape[0]) - 1)

    @property
    def stride_lengths_m(self) -> FloatArray:
        """Horizontal length of each stride."""
        d = np.diff(self.stride_positions_m[:, :2], axis=0)
        return np.asarray(np.linalg.norm(d, axis=1), dtype=float)

    @property
    def distance_m(self) -> float:
        """Distance walked: the sum of the horizontal stride lengths."""
        return float(self.stride_lengths_m.sum())


def _trapezoid_cumulative(y: FloatArray, dt: FloatArray) -> FloatArray:
    """Cumulative trapezoid integral of y (N, 3) with steps dt (N-1,); starts at 0."""
    inc = 0.5 * (y[1:] + y[:-1]) * dt[:, None]
    return np.vstack([np.zeros((1, y.shape[1])), np.cumsum(inc, axis=0)])


def zupt_velocity(
    acc_w: FloatArray, t_s: FloatArray, stance: BoolArray, dt: FloatArray, dedrift: bool = True
) -> FloatArray:
    """Steps 3-4: velocity (N, 3) from world accelerations, zero in stance, de-drifted."""
    n = acc_w.shape[0]
    idx = np.arange(n)
    V = _trapezoid_cumulative(acc_w, dt)
    # the stance sample each swing started from (or 0 when the series starts in swing)
    anchor = np.maximum.accumulate(np.where(stance, idx, 0))
    v = V - V[anchor]
    if dedrift:
        # the stance sample each swing ends at (n when it never ends)
        nxt = np.minimum.accumulate(np.where(stance, idx, n)[::-1])[::-1]
        ends = (~stance) & (nxt < n)
        e = nxt[ends]
        s0 = anchor[ends]
        frac = (t_s[ends] - t_s[s0]) / np.maximum(t_s[e] - t_s[s0], 1e-9)
        v[ends] -= (V[e] - V[s0]) * frac[:, None]
    v[stance] = 0.0
    return v


def zupt_navigate(
    imu: ImuSeries, stance: BoolArray, q: FloatArray, config: ZuptConfig = ZuptConfig()
) -> ZuptResult:
    """Dead-reckon the foot from its IMU, stance flags and orientation q (N, 4) (ENU <- FLU)."""
    n = len(imu)
    stance = np.asarray(stance, dtype=bool)
    if stance.shape != (n,) or q.shape != (n, 4):
        raise ValueError(f"stance {stance.shape} and q {q.shape} must match {n} samples")
    t = np.maximum.accumulate(imu.t_s) if n else imu.t_s
    dt_raw = np.diff(t)
    n_gaps = int(np.sum(dt_raw > config.max_dt_s))
    dt = np.minimum(dt_raw, config.max_dt_s)
    # 1. rotate the specific force into the level world frame (eq. 5.1)
    acc_w = np.einsum("nij,nj->ni", q_to_matrix(q), imu.accel_m_s2)
    bad = ~np.all(np.isfinite(acc_w), axis=1)
    acc_w[bad] = 0.0
    # 2. remove gravity (+g up at rest in ENU)
    g = config.gravity_m_s2
    if g is None:
        norms = np.linalg.norm(imu.accel_m_s2[stance & ~bad], axis=1)
        g = float(np.median(norms)) if norms.size else 9.80665
    acc_w[:, 2] -= g
    acc_w[bad] = 0.0
    # 3-4. integrate to velocity with ZUPT and linear de-drift over each swing
    v = zupt_velocity(acc_w, t, stance, dt, config.dedrift)
    # 5. integrate to position, origin at the first sample
    p = _trapezoid_cumulative(v, dt)
    return zupt_result(t, p, v, stance, q, g, {"n_gaps": n_gaps, "n_bad_samples": int(bad.sum())})


def zupt_result(
    t_s: FloatArray,
    p: FloatArray,
    v: FloatArray,
    stance: BoolArray,
    q: FloatArray,
    gravity_m_s2: float,
    meta: dict[str, object],
) -> ZuptResult:
    """A ZuptResult from a track: one footprint per stance, heading at mid-stance."""
    iv = stance_intervals(stance)
    mid = (iv[:, 0] + iv[:, 1] - 1) // 2 if len(iv) else np.zeros(0, dtype=np.int64)
    return ZuptResult(
        t_s=t_s,
        positions_m=p,
        velocities_m_s=v,
        stance=stance,
        stance_intervals=iv,
        stride_t_s=t_s[iv[:, 0]] if len(iv) else np.zeros(0),
        stride_positions_m=p[iv[:, 0]] if len(iv) else np.zeros((0, 3)),
        stride_yaw_rad=q_to_euler(q[mid])[:, 2] if len(iv) else np.zeros(0),
        gravity_m_s2=gravity_m_s2,
        meta=meta,
    )
