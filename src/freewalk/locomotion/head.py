"""The head mechanism: the virtual head's roll, pitch and yaw (dissertation Ch. V-C).

Input per head sample: the head orientation q (FLU -> ENU; the InertiaCube2+'s own
estimate, which the dissertation adopts directly), its time step, the change of the virtual
body's yaw since the previous head sample and, for the discrepancy correction, the foot's
yaw and gait phase.  :func:`head_step` is pure over the small :class:`HeadState`.

Angles are Z-Y-X Euler angles of q in ENU/FLU.  Against the dissertation's NED/FRD: roll
keeps its sign (both x axes point forward and both rolls lower the right side), pitch and
yaw change sign (FRD pitch is nose-up positive, ours nose-down; NED yaw is clockwise, ours
counter-clockwise).  Every equation below is a difference, a sum or a symmetric clamp, so
each keeps its form with our angles.

* Roll (Ch. V-C): the device's roll, directly.
* Pitch (eq. 5.11-5.12): P_k = P_{k-1} + clamp(beta_k - beta_{k-1}, +-120 deg/s dt), the
  excess dropped, then realigned toward the real pitch by at most 5 deg/s dt.
* Yaw (eq. 5.13-5.15): Delta a_rh = clamp(a_rh,k - a_rh,k-1, +-600 deg/s dt);
  Y_k = Y_{k-1} + Delta a_rh - Delta a_vb (the virtual head's yaw relative to the body).
* Discrepancy (eq. 5.16-5.20), in stance: the real relative yaw a_rh - a_foot (the foot's
  yaw stands for the body's) minus Y is the discrepancy e; eq. 5.20 subtracts it from the
  body's yaw change, and eq. 5.15 then adds it to Y: Y += e, D -= e, so the virtual head's
  world yaw D + Y does not jump.  (Eq. 5.17 compares a_rh/rb at frame k with Y at k-1; we
  compare both at k, which removes a one-frame lag.)  ``boresight``: the two sensors' yaw
  references need not agree (a foot IMU without magnetometer starts at yaw 0), so by
  default the real relative yaw at the first stance is taken as 0 (the user starts looking
  straight ahead) - our choice, a parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from freewalk.errors import ConfigError
from freewalk.geometry.angles import wrap_angle

DEG = math.pi / 180.0
Quat = tuple[float, float, float, float]


@dataclass(frozen=True)
class HeadConfig:
    """pitch_rate_limit_deg_s (120) and pitch_realign_deg_s (5): eq. 5.11-5.12;
    yaw_rate_limit_deg_s (600): eq. 5.13; discrepancy_correction: eq. 5.16-5.20;
    boresight: zero the real head/foot yaw offset at the first stance (our choice)."""

    pitch_rate_limit_deg_s: float = 120.0
    pitch_realign_deg_s: float = 5.0
    yaw_rate_limit_deg_s: float = 600.0
    discrepancy_correction: bool = True
    boresight: bool = True

    def validated(self) -> HeadConfig:
        for name in ("pitch_rate_limit_deg_s", "yaw_rate_limit_deg_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"head.{name} must be > 0")
        if not self.pitch_realign_deg_s >= 0:
            raise ConfigError("head.pitch_realign_deg_s must be >= 0")
        return self


class HeadState(NamedTuple):
    roll_rad: float = 0.0
    pitch_rad: float = 0.0  # P, virtual
    yaw_rel_rad: float = 0.0  # Y, virtual head yaw relative to the virtual body
    real_pitch_rad: float = math.nan
    real_yaw_rad: float = math.nan
    yaw_offset_rad: float = math.nan  # boresight: real head yaw - foot yaw at first stance


def quat_euler(q: Quat) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of q, Z-Y-X, ENU/FLU (pitch > 0 is nose down)."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sp = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if sp > 1.0 else (-1.0 if sp < -1.0 else sp))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def _clamp(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


def head_step(
    s: HeadState,
    q: Quat,
    dt: float,
    d_body_yaw_rad: float,
    foot_yaw_rad: float | None,
    in_stance: bool,
    cfg: HeadConfig,
) -> tuple[HeadState, float]:
    """One head sample; returns (state, body-yaw correction to add to D) - pure."""
    roll, beta, alpha = quat_euler(q)
    if math.isnan(s.real_yaw_rad):
        # the first sample: the virtual head starts level with the real pitch, yaw 0
        return HeadState(roll, beta, 0.0, beta, alpha, s.yaw_offset_rad), 0.0
    dt = max(dt, 0.0)
    # eq. 5.11-5.12: relative pitch, 120 deg/s clamp (excess dropped)
    p = s.pitch_rad + _clamp(beta - s.real_pitch_rad, cfg.pitch_rate_limit_deg_s * DEG * dt)
    # ... and the 5 deg/s realignment toward the real pitch
    p += _clamp(beta - p, cfg.pitch_realign_deg_s * DEG * dt)
    # eq. 5.13: the real head's yaw change, 600 deg/s clamp
    da = _clamp(wrap_angle(alpha - s.real_yaw_rad), cfg.yaw_rate_limit_deg_s * DEG * dt)
    # eq. 5.14-5.15: the virtual head's yaw relative to the virtual body
    y = wrap_angle(s.yaw_rel_rad + da - d_body_yaw_rad)
    off = s.yaw_offset_rad
    corr = 0.0
    if cfg.discrepancy_correction and in_stance and foot_yaw_rad is not None:
        if math.isnan(off):
            off = wrap_angle(alpha - foot_yaw_rad - y) if cfg.boresight else 0.0
        # eq. 5.16: the real head's yaw relative to the real body (= foot)
        real_rel = wrap_angle(alpha - foot_yaw_rad - off)
        # eq. 5.17: the discrepancy; eq. 5.18-5.20 move it from the body into Y
        e = wrap_angle(real_rel - y)
        y = wrap_angle(y + e)
        corr = -e
    return HeadState(roll, p, y, beta, alpha, off), corr
