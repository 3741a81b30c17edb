"""Simulated walkers: what a user does each frame to follow their virtual path.

Both decide from the user's VIRTUAL pose and the next virtual waypoint, so the
world rotation the controller injects shows up as a bearing error they correct
-- which turns them in the real room.  ``command(T_virtual_base, waypoint_xy,
dt_s) -> (speed_m_s, turn_rate_rad_s)`` is the decision for one frame; the
runtime may reuse it to drive a simulated user.

- ``ToolkitWalker`` (RDWT/OpenRDW ``SimulatedWalker``): turn in place at 90 deg/s
  toward the waypoint; walk at 1.0 m/s only while within 1 deg of its bearing
  (correcting the residual bearing as it walks); waypoint reached within 0.05 m.
- ``HumanWalker``: turns while walking, as people do -- yaw rate proportional to
  the bearing error (gain 2 /s, at most 90 deg/s) and speed 1.0 m/s scaled by
  cos(bearing) (stopping to turn for bearings over 90 deg); reached within 0.3 m.
  A model of our own, in the spirit of steering-law walkers.
- ``human-gentle``: the same with gain 0.5 /s and at most 30 deg/s -- a person
  who drifts round their turns (benchmarks/dissertation_experiments.py asks what
  the dissertation's no-reset walks need of the walker).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError

WALKERS = ("toolkit", "human", "human-gentle")


def _bearing(pose: FloatArray, target_xy: FloatArray) -> tuple[float, float]:
    dx, dy = float(target_xy[0] - pose[0]), float(target_xy[1] - pose[1])
    a = math.atan2(dy, dx) - float(pose[2])
    return math.atan2(math.sin(a), math.cos(a)), math.hypot(dx, dy)


@dataclass(frozen=True)
class ToolkitWalker:
    """Turn in place, then walk straight (the toolkits' simulated user)."""

    speed_m_s: float = 1.0
    turn_rate_deg_s: float = 90.0
    walk_within_deg: float = 1.0
    waypoint_radius_m: float = 0.05
    name: str = "toolkit"

    def reached(self, T_virtual_base: FloatArray, waypoint_xy: FloatArray) -> bool:
        return _bearing(T_virtual_base, waypoint_xy)[1] <= self.waypoint_radius_m

    def command(
        self, T_virtual_base: FloatArray, waypoint_xy: FloatArray, dt_s: float
    ) -> tuple[float, float]:
        """(speed m/s, yaw rate rad/s, + = CCW) for this frame."""
        b, dist = _bearing(T_virtual_base, waypoint_xy)
        w_max = math.radians(self.turn_rate_deg_s)
        w = max(-w_max, min(w_max, b / dt_s))
        if abs(b) > math.radians(self.walk_within_deg):
            return 0.0, w  # turn in place
        return min(self.speed_m_s, dist / dt_s), w


@dataclass(frozen=True)
class HumanWalker:
    """Turn while walking: proportional bearing control and a speed that drops in turns."""

    speed_m_s: float = 1.0
    turn_gain_per_s: float = 2.0
    turn_rate_deg_s: float = 90.0
    waypoint_radius_m: float = 0.3
    name: str = "human"

    def reached(self, T_virtual_base: FloatArray, waypoint_xy: FloatArray) -> bool:
        return _bearing(T_virtual_base, waypoint_xy)[1] <= self.waypoint_radius_m

    def command(
        self, T_virtual_base: FloatArray, waypoint_xy: FloatArray, dt_s: float
    ) -> tuple[float, float]:
        b, dist = _bearing(T_virtual_base, waypoint_xy)
        w_max = math.radians(self.turn_rate_deg_s)
        w = max(-w_max, min(w_max, self.turn_gain_per_s * b, abs(b) / dt_s), -abs(b) / dt_s)
        v = self.speed_m_s * max(0.0, math.cos(b))
        return min(v, dist / dt_s), w


def make_walker(name: str) -> ToolkitWalker | HumanWalker:
    if name == "toolkit":
        return ToolkitWalker()
    if name == "human":
        return HumanWalker()
    if name == "human-gentle":
        return HumanWalker(turn_gain_per_s=0.5, turn_rate_deg_s=30.0, name="human-gentle")
    raise ConfigError(f"unknown walker '{name}'; choose one of {', '.join(WALKERS)}")


def place_path(waypoints_xy: FloatArray, T_start: FloatArray) -> FloatArray:
    """Path waypoints (path frame) placed at the start pose [x, y, theta]."""
    c, s = math.cos(float(T_start[2])), math.sin(float(T_start[2]))
    p = np.asarray(waypoints_xy, dtype=float)
    return np.column_stack(
        [T_start[0] + c * p[:, 0] - s * p[:, 1], T_start[1] + s * p[:, 0] + c * p[:, 1]]
    )
