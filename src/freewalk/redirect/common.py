"""What the absolute controllers share: one constructor, the pose, the room, the outside-room
fallback."""

from __future__ import annotations

import math
from typing import Generic, TypeVar

import numpy as np

from freewalk.errors import ConfigError
from freewalk.redirect.base import Observation, RoomBoundary, Steering, UserMotion, bearing_rad
from freewalk.redirect.limits import Limits
from freewalk.redirect.resets import Resetter

ConfigT = TypeVar("ConfigT")


class PoseController(Generic[ConfigT]):
    """The base of the absolute controllers (they read the pose and the room, not the scan).

    One constructor for all of them: the limits, the room (None = given per frame in
    ``Observation.room``), the controller's config (None = ``default_config()``) and the
    reset trigger (None = the 2:1 ``Resetter``); then ``reset_state()``.
    """

    name = "pose-controller"
    needs_scan = False
    needs_pose = True

    def __init__(
        self,
        limits: Limits,
        room: RoomBoundary | None = None,
        config: ConfigT | None = None,
        resetter: Resetter | None = None,
    ) -> None:
        self.limits = limits
        self.room = room
        self.config: ConfigT = config if config is not None else self.default_config()
        self.resetter = resetter or Resetter()
        self.reset_state()

    def default_config(self) -> ConfigT:
        """The controller's config when none is given."""
        raise NotImplementedError

    def reset_state(self) -> None:
        """Between runs (stateless unless a controller says otherwise)."""


def pose_room(
    name: str, room: RoomBoundary | None, obs: Observation, motion: UserMotion
) -> tuple[np.ndarray, float, RoomBoundary]:
    """(xy, heading, room) for an absolute controller; ConfigError when either is missing."""
    boundary = obs.room if obs.room is not None else room
    if boundary is None:
        raise ConfigError(f"controller '{name}' needs the room boundary (give room=...)")
    if obs.T_map_base is None:
        raise ConfigError(f"controller '{name}' needs the user's pose in the room (T_map_base)")
    T = obs.T_map_base
    heading = float(T[2]) if motion.heading_rad is None else float(motion.heading_rad)
    return np.asarray(T[:2], dtype=float), heading, boundary


def outside_room(
    xy: np.ndarray, heading: float, room: RoomBoundary, limits: Limits, motion: UserMotion
) -> Steering:
    """Defined behaviour for a user outside the room: steer to the centre, flag the fault.

    The rate is the largest the limits allow for this motion (at least the baseline),
    signed toward the centre; no reset is requested (there is no wall to turn from).
    """
    th = bearing_rad(heading, xy, room.center_xy)
    s = 1.0 if th >= 0.0 else -1.0
    rate = max(
        limits.baseline_rad_s,
        limits.walking_rate_rad_s(motion.linear_speed_m_s),
        limits.turning_rate_rad_s(motion.angular_speed_rad_s, s),
    )
    if not math.isfinite(rate):
        rate = limits.baseline_rad_s
    return Steering(
        injected_yaw_rate_rad_s=s * rate * abs(math.sin(th / 2.0)),
        target_rad=th,
        fault="outside-room",
    )
