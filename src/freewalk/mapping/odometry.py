"""Odometry as a motion prior for the scan matcher: one interface for every source.

A robot's wheel odometry (a bag's nav_msgs/Odometry) and a walker's foot-IMU dead
reckoning are both a trajectory T_odom_base over time.  The prior for the laser between
two scan stamps is the odometry's motion carried to the laser by its mounting:

    T_laser1_laser2 = T_base_laser^-1 * (T_odom_base(t1)^-1 T_odom_base(t2)) * T_base_laser

with T_odom_base(t) interpolated linearly (x, y, and the unwrapped heading).  The prior is
withheld (None: the matcher predicts without it) outside the odometry's time span and
across a jump: a step between consecutive odometry poses longer than ``min_jump_m`` and
than ``max_speed_m_s`` times its time step (or turning more than ``min_jump_rad`` and
``max_turn_rad_s`` times its time step).  A gap in the messages is not a gap in the
measurement: the wheels (or the foot's dead reckoning) integrate through it, so the net
motion across a gap is kept unless it is a jump by the same limits (a 3 s gap in the ACES
log's messages, turning 61 deg, is exactly what the matcher needs); ``max_gap_s`` (default
none) withholds it across longer gaps for a source that resets when it pauses.  The floors
matter for logs whose stamps are irregular (intel: samples 0.1 ms apart that move 6 cm).  Jumps are
counted (``jumps``), so the caller can warn once with the number.  Across a jump
``motion(..., across_jumps=True)`` still gives the odometry's motion: the graph SLAM tries
it as a second hypothesis beside the last velocity and the scan decides (the Intel log's
odometry jumps 52 deg in 0.3 ms at 2125.6 s and its scans jump with it: a buffered burst;
a reset jumps alone and its scans refute it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import BoolArray, FloatArray
from freewalk.geometry.se2 import se2_compose, se2_inverse, se2_relative


@dataclass(frozen=True)
class OdometryConfig:
    """Limits of plausible odometry (ours: a walking person or an indoor robot)."""

    max_speed_m_s: float = 5.0
    max_turn_rad_s: float = 2 * np.pi
    max_gap_s: float = float("inf")  # withhold across longer message gaps (none by default)
    min_jump_m: float = 0.3  # a step shorter than this is never a jump (stamp jitter)
    min_jump_rad: float = 0.5


@dataclass
class OdometryPrior:
    """Relative laser motion between two times from an odometry trajectory."""

    t_s: FloatArray
    T_odom_base: FloatArray
    T_base_laser: FloatArray = field(default_factory=lambda: np.zeros(3))
    config: OdometryConfig = field(default_factory=OdometryConfig)
    jumps: int = 0
    _bad: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    _yaw: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=float).reshape(-1)
        P = np.asarray(self.T_odom_base, dtype=float).reshape(-1, 3)
        self.t_s, self.T_odom_base = t, P
        self.T_base_laser = np.asarray(self.T_base_laser, dtype=float).reshape(3)
        self._yaw = np.unwrap(P[:, 2])
        # a jump: a step faster than the limits (or a gap beyond max_gap_s): withheld across it
        dt = np.diff(t)
        step = se2_relative(P[:-1], P[1:]) if len(P) > 1 else np.zeros((0, 3))
        dist = np.hypot(step[:, 0], step[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            cfg = self.config
            fast = ((dist > cfg.min_jump_m) & (dist > cfg.max_speed_m_s * dt)) | (
                (np.abs(step[:, 2]) > cfg.min_jump_rad)
                & (np.abs(step[:, 2]) > cfg.max_turn_rad_s * dt)
            )
        self.jumps = int(np.sum(fast))
        self._bad = fast | (dt > self.config.max_gap_s)

    @classmethod
    def from_poses(
        cls, t_s: ArrayLike, T_odom_base: ArrayLike, T_base_laser: ArrayLike | None = None
    ) -> OdometryPrior:
        return cls(
            np.asarray(t_s, dtype=float),
            np.asarray(T_odom_base, dtype=float),
            np.zeros(3) if T_base_laser is None else np.asarray(T_base_laser, dtype=float),
        )

    def pose_at(self, t_s: float) -> FloatArray | None:
        """T_odom_base at t_s (interpolated); None outside the odometry's span."""
        t = self.t_s
        if len(t) == 0 or t_s < t[0] or t_s > t[-1]:
            return None
        return np.array(
            [
                np.interp(t_s, t, self.T_odom_base[:, 0]),
                np.interp(t_s, t, self.T_odom_base[:, 1]),
                np.interp(t_s, t, self._yaw),
            ]
        )

    def motion(self, t1_s: float, t2_s: float, across_jumps: bool = False) -> FloatArray | None:
        """T_laser(t1)_laser(t2), or None when the odometry cannot tell (span, gap, jump).

        ``across_jumps``: the motion even across a jump (None only outside the span): not
        a prior, a hypothesis for the scans to confirm or refute (a log's buffered burst
        jumps, and its scans with it; a reset jumps alone).
        """
        a, b = self.pose_at(t1_s), self.pose_at(t2_s)
        if a is None or b is None:
            return None
        lo, hi = np.searchsorted(self.t_s, [min(t1_s, t2_s), max(t1_s, t2_s)])
        if not across_jumps and np.any(self._bad[max(lo - 1, 0) : hi]):
            return None
        M = se2_relative(a, b)
        return se2_compose(se2_compose(se2_inverse(self.T_base_laser), M), self.T_base_laser)
