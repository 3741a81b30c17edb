"""Steer-to-center as the standard toolkits implement it (RDWT / OpenRDW ``SteerToRedirector``).

Hodgson & Bachmann 2013 (S2C), with the toolkits' exact per-frame rule (read in
``USC-ICT-MxR/RDWT`` and ``yaoling1997/OpenRDW`` ``SteerToRedirector.cs``;
shared/reference/redirected-walking.md 1.2)::

    rot_c = curvature * |v|        if |v| > 0.2 m/s           (capped)
    rot_r = g * |omega|            if |omega| >= 1.5 deg/s    (g = 0.49 with, 0.2 against)
    rot   = dir * max(rot_r, rot_c)                          (no baseline: 0 when still)
    if bearing <= 45 deg: rot *= sin(90 deg * bearing / 45 deg)
    if dist <= 1.25 m:    rot *= dist / 1.25
    rot   = 0.875 prev + 0.125 rot                           (per 60 Hz frame)

``dir`` is the side the target lies on (+ = left in our convention, base.py; the
toolkits' ``-sign(signedAngle)`` is the same rule in Unity's left-handed frame).
The gains (curvature, g, caps) come from the limits preset; the thresholds,
dampening and smoothing are the toolkit constants below.  The smoothing factor
is per 60 Hz frame; at another frame rate we use 1 - 0.875^(60 dt), the same time
constant; the smoothed rate is then cut to the frame's allowance
(``Limits.clamp_rate``: the smoothing would otherwise carry a 30 deg/s turning rate
into the first walking frames, beyond the limits).  S2C target
(``S2CRedirector.cs``): the centre; when the bearing to it is
>= 160 deg, a temporary target 4 m away at 90 deg from the heading on the
centre's side, kept until the bearing drops below 160 deg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.redirect.base import (
    Observation,
    RoomBoundary,
    Steering,
    UserMotion,
    bearing_rad,
)
from freewalk.redirect.common import PoseController, outside_room, pose_room


@dataclass(frozen=True)
class SteerToConfig:
    """RDWT/OpenRDW SteerToRedirector, S2CRedirector and S2ORedirector constants."""

    movement_threshold_m_s: float = 0.2
    rotation_threshold_deg_s: float = 1.5
    bearing_damp_deg: float = 45.0
    distance_damp_m: float = 1.25
    smoothing: float = 0.125  # per frame at smoothing_fps
    smoothing_fps: float = 60.0
    temp_target_bearing_deg: float = 160.0  # S2C
    temp_target_distance_m: float = 4.0  # S2C
    orbit_radius_m: float = 5.0  # S2O
    small_room_m: float = 10.0  # S2O (OpenRDW): radius min(w, h) / 5 when a side <= this
    orbit_candidates_deg: float = 60.0  # S2O, inside the orbit


class SteerToController(PoseController[SteerToConfig]):
    """The shared steer-to rule; subclasses choose the target."""

    name = "steer-to"

    def default_config(self) -> SteerToConfig:
        return SteerToConfig()

    def reset_state(self) -> None:
        self._prev = 0.0
        self._temp: np.ndarray | None = None

    def target(self, xy: np.ndarray, heading: float, room: RoomBoundary) -> np.ndarray:
        raise NotImplementedError

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        xy, heading, room = pose_room(self.name, self.room, obs, motion)
        if not room.contains(xy):
            return outside_room(xy, heading, room, self.limits, motion)
        reset = self.resetter.check_pose(xy, heading, room)
        if reset is not None:
            self._prev = 0.0
            return Steering(0.0, reset=reset)
        cfg, lim = self.config, self.limits
        tgt = self.target(xy, heading, room)
        theta = bearing_rad(heading, xy, tgt)
        d = 1.0 if theta >= 0.0 else -1.0
        # Curvature while walking, rotation while turning; the larger one wins.
        v, w = motion.linear_speed_m_s, motion.angular_speed_rad_s
        rot_c = lim.walking_rate_rad_s(v) if abs(v) > cfg.movement_threshold_m_s else 0.0
        moving_head = abs(w) >= math.radians(cfg.rotation_threshold_deg_s)
        rot_r = lim.turning_rate_rad_s(w, d) if moving_head else 0.0
        rot = d * max(rot_r, rot_c)
        # Bearing dampening ("Timofey") and distance dampening.
        b = abs(theta)
        damp_b = math.radians(cfg.bearing_damp_deg)
        if b <= damp_b:
            rot *= math.sin(0.5 * math.pi * b / damp_b)
        dist = math.hypot(float(tgt[0] - xy[0]), float(tgt[1] - xy[1]))
        if dist <= cfg.distance_damp_m:
            rot *= dist / cfg.distance_damp_m
        # Exponential smoothing, with the 60 Hz time constant.
        alpha = 1.0 - (1.0 - cfg.smoothing) ** (motion.dt_s * cfg.smoothing_fps)
        rot = (1.0 - alpha) * self._prev + alpha * rot
        # The smoothing can carry a turning-sized rate into a walking frame: cut it to the
        # frame's allowance (the per-frame limit check; a deviation from the toolkits).
        rot = lim.clamp_rate(rot, v, w)
        self._prev = rot
        return Steering(rot, gains={"curvature": rot_c, "rotation": rot_r}, target_rad=theta)


class S2CController(SteerToController):
    """Steer-to-center: the room centre, with the 160-degree temporary target."""

    name = "s2c"

    def target(self, xy: np.ndarray, heading: float, room: RoomBoundary) -> np.ndarray:
        cfg = self.config
        c = room.center_xy
        theta = bearing_rad(heading, xy, c)
        if abs(theta) < math.radians(cfg.temp_target_bearing_deg):
            self._temp = None
            return c
        if self._temp is None:
            side = 1.0 if theta >= 0.0 else -1.0
            a = heading + side * 0.5 * math.pi
            self._temp = xy + cfg.temp_target_distance_m * np.array([math.cos(a), math.sin(a)])
        return self._temp
