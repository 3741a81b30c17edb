"""The constant-velocity motion prior, kept to what a walking person can do.

The SLAM and localisation cycles predict each pose from the last pose and a
velocity (ours; the dissertation starts every ICP from the last pose):

    T_pred = T_last * exp(v * dt)            v = [vx, vy, omega] in the scanner frame

so the prediction is right whatever the time between the scans (40 Hz, or a
runtime that localises at 5 Hz).  The velocity is measured from consecutive
poses, clamped to ``max_speed_m_s`` and ``max_turn_rad_s`` (defaults: 3 m/s, a
run, and 4 rad/s, a quick turn of the head: a wrong match can imply a motion no
person makes, and repeated it would run away), and filtered with the time
constant ``time_constant_s`` (0.5 s): a match that corrects an accumulated
position error moves the pose by more than the walker moved, and that jump is
not a velocity.  At 40 Hz the filter's gain is 1 - exp(-0.025 / 0.5) = 0.05.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray
from freewalk.geometry.se2 import se2_compose, se2_relative

MAX_SPEED_M_S = 3.0
MAX_TURN_RAD_S = 4.0
TIME_CONSTANT_S = 0.5


def clamp_motion(
    motion: ArrayLike,
    dt_s: float,
    max_speed_m_s: float = MAX_SPEED_M_S,
    max_turn_rad_s: float = MAX_TURN_RAD_S,
) -> FloatArray:
    """The motion [dx, dy, dtheta] over dt_s scaled down to the speed and turn-rate limits."""
    m = np.asarray(motion, dtype=float).copy()
    if not np.isfinite(dt_s) or dt_s <= 0.0:
        return np.zeros(3)
    step = float(np.hypot(m[0], m[1]))
    if step > max_speed_m_s * dt_s:
        m[:2] *= max_speed_m_s * dt_s / step
    m[2] = float(np.clip(m[2], -max_turn_rad_s * dt_s, max_turn_rad_s * dt_s))
    return m


class VelocityPrior:
    """The filtered velocity of the scanner and the prediction it gives."""

    def __init__(
        self,
        max_speed_m_s: float = MAX_SPEED_M_S,
        max_turn_rad_s: float = MAX_TURN_RAD_S,
        time_constant_s: float = TIME_CONSTANT_S,
    ) -> None:
        self.max_speed_m_s, self.max_turn_rad_s = max_speed_m_s, max_turn_rad_s
        self.time_constant_s = time_constant_s
        self.velocity = np.zeros(3)  # [vx, vy, omega] in the scanner frame
        self.t_s: float | None = None
        self.last_dt_s = 0.0

    def reset(self) -> None:
        self.velocity, self.t_s, self.last_dt_s = np.zeros(3), None, 0.0

    def dt(self, t_s: float | None) -> float:
        """Time since the last pose (the last interval when t_s is not known)."""
        if t_s is None or self.t_s is None:
            return self.last_dt_s
        return max(float(t_s) - self.t_s, 0.0)

    def predict(self, T_last: ArrayLike, t_s: float | None = None) -> FloatArray:
        """The last pose moved on by the velocity to time t_s."""
        return se2_compose(np.asarray(T_last, dtype=float), self.velocity * self.dt(t_s))

    def moved(self, T_last: ArrayLike, T_new: ArrayLike, t_s: float) -> None:
        """Update the velocity with the motion from T_last to T_new, observed at t_s."""
        dt = self.dt(t_s) if self.t_s is not None else 0.0
        if dt > 0.0:
            step = clamp_motion(
                se2_relative(T_last, T_new), dt, self.max_speed_m_s, self.max_turn_rad_s
            )
            gain = 1.0 - math.exp(-dt / self.time_constant_s) if self.time_constant_s > 0 else 1.0
            self.velocity = self.velocity + gain * (step / dt - self.velocity)
            self.last_dt_s = dt
        self.t_s = float(t_s)
