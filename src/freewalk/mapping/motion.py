"""The constant-velocity motion prior, kept to what a walking person can do.

The SLAM and localisation cycles predict each pose with the last motion (ours;
the dissertation starts every ICP from the last pose).  A wrong match can leave a
motion no person makes (a slide along a corridor); repeated, it would run away.
The motion is therefore clamped to ``max_speed_m_s`` and ``max_turn_rad_s`` over
the time between the two scans (defaults: 3 m/s, a run, and 4 rad/s, a quick
turn of the head).  It is also smoothed (``smooth_motion``): a match that corrects
an accumulated position error moves the pose by more than the walker moved, and
that jump is not a velocity.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
MAX_SPEED_M_S = 3.0
MAX_TURN_RAD_S = 4.0


def clamp_motion(motion: ArrayLike, dt_s: float, max_speed_m_s: float = MAX_SPEED_M_S,
                 max_turn_rad_s: float = MAX_TURN_RAD_S) -> FloatArray:
    """The motion [dx, dy, dtheta] scaled down to the speed and turn-rate limits."""
    m = np.asarray(motion, dtype=float).copy()
    if not np.isfinite(dt_s) or dt_s <= 0.0:
        return np.zeros(3)
    step = float(np.hypot(m[0], m[1]))
    if step > max_speed_m_s * dt_s:
        m[:2] *= max_speed_m_s * dt_s / step
    m[2] = float(np.clip(m[2], -max_turn_rad_s * dt_s, max_turn_rad_s * dt_s))
    return m


def smooth_motion(previous: ArrayLike, measured: ArrayLike, gain: float) -> FloatArray:
    """previous + gain * (measured - previous): a first-order filter of the motion."""
    p = np.asarray(previous, dtype=float)
    return np.asarray(p + gain * (np.asarray(measured, dtype=float) - p), dtype=float)
