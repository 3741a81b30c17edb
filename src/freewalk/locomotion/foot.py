"""The foot mechanism: stance turns the virtual body, swing moves it (dissertation Ch. V-B).

Inputs per foot-IMU sample: the foot orientation q (FLU sensor -> ENU, from the adaptive
complementary filter), the gyro and accelerometer (FLU), the time step and the gait phase.
The state is a small immutable tuple; :func:`foot_step` is pure.

Translation of each equation from the dissertation's NED/FRD into our ENU/FLU:

* Stance, facing (eq. 5.3-5.4): Delta a = a_k - a_{k-1}, D_k = D_{k-1} + Delta a, with
  |Delta a| <= 600 deg/s * dt.  Both yaws change sign between NED (clockwise from north) and
  ENU (counter-clockwise from east), so the equations keep their form with ENU yaws:
  D is the virtual body's yaw, counter-clockwise, relative to its start.
  Clamp: the dissertation compares consecutive frames; the foot's yaw change made in swing
  only reaches the stance that follows it, so a literal clamp would drop most of a walking
  turn.  Default ``yaw_clamp="carry"`` is a rate limiter in display time: the foot's yaw at
  the last stance sample is the target, and D moves towards it by at most 600 deg/s * dt on
  every sample, stance or swing (a running stance lasts 10-60 ms, which would let through
  only 6-36 deg of a 70 deg stride turn).  The target and the reference are unwrapped
  (the foot's yaw is unwrapped sample by sample), so a backlog of more than 180 deg is
  still carried the way the foot turned: wrapping it sent D the other way on every
  running turn of the motion-capture walks.  ``"drop"`` is the literal reading (each
  stance sample's change clamped, the excess lost).
* Swing, acceleration to the world (eq. 5.1): NED a_n = q a_b q* + g (0, 0, +g): at rest
  the NED sensor reads -g on its down axis.  In ENU the sensor reads +g up, so
  a_n = q a_b q* - (0, 0, g).  Only the horizontal components are used below, and gravity
  has none, so they are the first two rows of R(q) a_b.
* Into the user's frame (eq. 5.5-5.6): a rotation by -a about the vertical.  In ENU that is
  R_z(-a) with a the ENU yaw, giving (forward, left) instead of the dissertation's
  (forward, right).  Which a: the body's facing changes only in stance, so by default a is
  the foot's yaw at the last stance sample (``swing_yaw="start"``): the swing is integrated
  in one fixed frame and the virtual move is the foot's real move rotated by D - a.  With
  the literal current yaw (``"current"``) a foot that turns while it swings integrates in a
  rotating frame, and on the simulator's walking 90-degree turns that overstates the
  distance by ~10%.
* Integration (eq. 5.7-5.10): v_k = v_{k-1} + (a_{k-1} + a_k) dt / 2 (trapezoidal),
  x_k = v_k dt, per sample; v = 0 at the start of every swing.  The increment is rotated
  by D into the virtual world.
* Step direction (Fig. 60): at the first swing sample the dissertation's FRD gyro gives
  omega_y < 0 for a forward step and omega_x > 0 for a step to the right.  FLU flips y and z
  (omega_y,FLU = -omega_y,FRD; x is unchanged), so: forward <=> omega_y > 0, backward <=>
  omega_y < 0, right <=> omega_x > 0 (the translation's y must be <= 0), left <=>
  omega_x < 0.  The dominant axis names the step; an axis is sign-constrained when its rate
  is at least ``minor_axis_ratio`` of the dominant one (the dominant axis always is), and
  increments of the opposite sign are dropped ("opposite-signed drift removed").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from freewalk.errors import ConfigError
from freewalk.geometry.angles import wrap_angle

DEG = math.pi / 180.0

DIRECTIONS = ("none", "forward", "backward", "left", "right")
Quat = tuple[float, float, float, float]


@dataclass(frozen=True)
class FootConfig:
    """yaw_rate_limit_deg_s: eq. 5.4's 600 deg/s; yaw_clamp: "carry" (rate limiter, our
    default) or "drop" (literal); minor_axis_ratio: when the second axis is sign-constrained
    too (our choice); constrain_signs: the drift removal of Ch. V-B.4 on/off;
    max_dt_s: a longer gap between samples ends the swing integration (counted);
    swing_yaw: the yaw of eq. 5.5 - "start" (the foot's yaw at swing start, i.e. the
    user's frame as the last stance set it; our default) or "current" (literal);
    sign_min_rate_rad_s: the step direction is read at the first swing sample whose
    |omega_xy| reaches this (normally the very first one, which the 1 rad/s gait threshold
    put in swing); drift_learning_rate: 0 = off (the dissertation); > 0 learns a constant
    swing acceleration bias (user frame) from the velocity left at the end of past swings,
    which should be zero, and subtracts it in later swings (an extension of ours; causal)."""

    yaw_rate_limit_deg_s: float = 600.0
    yaw_clamp: str = "carry"
    minor_axis_ratio: float = 0.5
    constrain_signs: bool = True
    max_dt_s: float = 0.2
    swing_yaw: str = "start"
    sign_min_rate_rad_s: float = 0.5
    drift_learning_rate: float = 0.0

    def validated(self) -> FootConfig:
        if self.yaw_clamp not in ("carry", "drop"):
            raise ConfigError(f"foot.yaw_clamp must be 'carry' or 'drop', got {self.yaw_clamp!r}")
        if not self.yaw_rate_limit_deg_s > 0:
            raise ConfigError("foot.yaw_rate_limit_deg_s must be > 0")
        if self.swing_yaw not in ("start", "current"):
            raise ConfigError(
                f"foot.swing_yaw must be 'start' or 'current', got {self.swing_yaw!r}"
            )
        if not 0.0 <= self.drift_learning_rate <= 1.0:
            raise ConfigError("foot.drift_learning_rate must be in [0, 1]")
        if not self.max_dt_s > 0:
            raise ConfigError("foot.max_dt_s must be > 0")
        return self


class FootState(NamedTuple):
    """D (virtual body yaw), the applied foot-yaw reference, the swing integrator, the
    virtual position in the locomotion world frame, and the step bookkeeping."""

    body_yaw_rad: float = 0.0
    yaw_ref_rad: float = math.nan
    in_swing: bool = False
    vx: float = 0.0
    vy: float = 0.0
    ax_prev: float = 0.0
    ay_prev: float = 0.0
    sign_x: int = 0
    sign_y: int = 0
    direction: int = 0
    x_m: float = 0.0
    y_m: float = 0.0
    n_steps: int = 0
    swing_yaw_rad: float = 0.0
    drift_x: float = 0.0  # learned swing drift (m/s^2, user frame), optional
    drift_y: float = 0.0
    t_swing_s: float = 0.0
    xr_m: float = 0.0  # the real foot's dead reckoning in the foot IMU's level frame
    yr_m: float = 0.0
    yaw_unwrapped_rad: float = math.nan  # the foot's yaw, unwrapped sample by sample
    yaw_target_rad: float = math.nan  # the unwrapped foot yaw at the last stance sample


def quat_yaw(q: Quat) -> float:
    """ENU yaw (counter-clockwise about +z) of the sensor's x axis (Z-Y-X Euler)."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def horizontal_accel(q: Quat, accel: tuple[float, float, float]) -> tuple[float, float]:
    """eq. 5.1's horizontal rows of R(q) a_b: the specific force in the level frame (gravity
    is vertical, so it has no part in them)."""
    w, x, y, z = q
    fx, fy, fz = accel
    return (
        (1.0 - 2.0 * (y * y + z * z)) * fx
        + 2.0 * (x * y - w * z) * fy
        + 2.0 * (x * z + w * y) * fz,
        2.0 * (x * y + w * z) * fx
        + (1.0 - 2.0 * (x * x + z * z)) * fy
        + 2.0 * (y * z - w * x) * fz,
    )


def swing_signs(wx: float, wy: float, minor_axis_ratio: float) -> tuple[int, int, int]:
    """(sign_x, sign_y, direction) from the gyro at swing start (see module docstring)."""
    sx = 1 if wy > 0.0 else -1  # forward <=> omega_y,FLU > 0
    sy = -1 if wx > 0.0 else 1  # right (-y) <=> omega_x > 0
    if abs(wy) >= abs(wx):
        direction = 1 if sx > 0 else 2
        if abs(wx) < minor_axis_ratio * abs(wy):
            sy = 0
    else:
        direction = 4 if sy < 0 else 3
        if abs(wy) < minor_axis_ratio * abs(wx):
            sx = 0
    return sx, sy, direction


def _yaw_limit(target: float, ref: float, lim: float) -> float:
    """The change of the applied yaw reference towards ``target``, at most ``lim`` either way."""
    d = target - ref
    return lim if d > lim else (-lim if d < -lim else d)


def foot_step(
    s: FootState,
    q: Quat,
    gyro: tuple[float, float, float],
    accel: tuple[float, float, float],
    dt: float,
    in_stance: bool,
    cfg: FootConfig,
) -> FootState:
    """One foot sample; pure.  dt <= 0 or > max_dt_s integrates nothing (a gap)."""
    alpha = quat_yaw(q)
    yu0 = s.yaw_unwrapped_rad
    yu = alpha if math.isnan(yu0) else yu0 + wrap_angle(alpha - yu0)
    lim = cfg.yaw_rate_limit_deg_s * DEG * max(dt, 0.0)
    if in_stance:
        if math.isnan(s.yaw_ref_rad):
            return s._replace(
                yaw_ref_rad=yu,
                in_swing=False,
                swing_yaw_rad=alpha,
                yaw_unwrapped_rad=yu,
                yaw_target_rad=yu,
            )
        # eq. 5.3-5.4: the foot's yaw change since the reference, clamped at 600 deg/s
        dc = _yaw_limit(yu, s.yaw_ref_rad, lim)
        ref = s.yaw_ref_rad + dc if cfg.yaw_clamp == "carry" else yu
        bx, by = s.drift_x, s.drift_y
        if s.in_swing and cfg.drift_learning_rate > 0.0 and s.t_swing_s > 0.0:
            # optional: a swing must end at rest, so v_end / T estimates the drift left
            k = cfg.drift_learning_rate / s.t_swing_s
            bx, by = bx + k * s.vx, by + k * s.vy
        return FootState(
            s.body_yaw_rad + dc,
            ref,
            False,
            0.0,
            0.0,
            0.0,
            0.0,
            s.sign_x,
            s.sign_y,
            s.direction,
            s.x_m,
            s.y_m,
            s.n_steps,
            alpha,
            bx,
            by,
            0.0,
            s.xr_m,
            s.yr_m,
            yu,
            yu,
        )
    if math.isnan(s.yaw_ref_rad):
        return s._replace(yaw_unwrapped_rad=yu)  # no stance seen yet: a walk starts standing
    # the rate limiter keeps moving D towards the last stance's yaw during the swing
    body_yaw, ref = s.body_yaw_rad, s.yaw_ref_rad
    if cfg.yaw_clamp == "carry" and ref != s.yaw_target_rad:
        dc = _yaw_limit(s.yaw_target_rad, ref, lim)
        body_yaw, ref = body_yaw + dc, ref + dc
    anx, any_ = horizontal_accel(q, accel)
    # eq. 5.5-5.6: rotate by -alpha into the user's (forward, left) frame
    yaw = s.swing_yaw_rad if cfg.swing_yaw == "start" else alpha
    ca, sa = math.cos(yaw), math.sin(yaw)
    au = ca * anx + sa * any_
    al = -sa * anx + ca * any_
    if not s.in_swing:
        # swing start: velocity from rest; the direction is not known yet
        s = s._replace(in_swing=True, vx=0.0, vy=0.0, sign_x=0, sign_y=0, direction=0)
        s = s._replace(n_steps=s.n_steps + 1, t_swing_s=0.0)
    if s.direction == 0 and math.hypot(gyro[0], gyro[1]) >= cfg.sign_min_rate_rad_s:
        # the first clearly rotating swing sample: signs from the gyro (Fig. 60)
        sx, sy, direction = swing_signs(gyro[0], gyro[1], cfg.minor_axis_ratio)
        s = s._replace(sign_x=sx, sign_y=sy, direction=direction)
    if not 0.0 < dt <= cfg.max_dt_s:
        return s._replace(
            ax_prev=au, ay_prev=al, body_yaw_rad=body_yaw, yaw_ref_rad=ref, yaw_unwrapped_rad=yu
        )
    # eq. 5.7-5.8: trapezoidal velocity; eq. 5.9-5.10: translation
    vx = s.vx + (0.5 * (s.ax_prev + au) - s.drift_x) * dt
    vy = s.vy + (0.5 * (s.ay_prev + al) - s.drift_y) * dt
    dx, dy = vx * dt, vy * dt
    # drop opposite-signed increments (Ch. V-B.4)
    if cfg.constrain_signs:
        if s.sign_x * dx < 0.0:
            dx = 0.0
        if s.sign_y * dy < 0.0:
            dy = 0.0
    # into the virtual world by the virtual body's facing D (and into the real one by the
    # foot's own yaw, the frame the increment was integrated in: the real dead reckoning)
    cd, sd = math.cos(body_yaw), math.sin(body_yaw)
    return FootState(
        body_yaw,
        ref,
        True,
        vx,
        vy,
        au,
        al,
        s.sign_x,
        s.sign_y,
        s.direction,
        s.x_m + cd * dx - sd * dy,
        s.y_m + sd * dx + cd * dy,
        s.n_steps,
        s.swing_yaw_rad,
        s.drift_x,
        s.drift_y,
        s.t_swing_s + dt,
        s.xr_m + ca * dx - sa * dy,
        s.yr_m + sa * dx + ca * dy,
        yu,
        s.yaw_target_rad,
    )
