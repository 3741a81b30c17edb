"""Multi-user APF redirection and resetting (Bachmann, Hodgson, Hoffbauer, Messinger, TVCG 2019).

As ``imec-idlab/pm4vr`` ``algorithm.py`` codes it, with its equation numbers
(shared/reference/redirected-walking.md 1.4):

- (eq. 2-5) ``D`` = the sum of the user's distances to every wall segment and
  every other user;
- (eq. 6) wall vector ``w_i = d_hat_i D / |d_i|`` (d_i from the segment's nearest
  point to the user);
- (eq. 3) ``kappa = clip((cos a_user + cos a_other) / 2, 0, 1)``, the angles
  between each user's heading and the line to the other (written here with the
  parentheses pm4vr's code lacks);
- (eq. 7) user vector ``u_j = kappa h_hat_j D / (|h_j| gamma)``, gamma = 1.5;
- (eq. 1) ``F = sum w_i + sum u_j``; the user is steered toward F;
- (eq. 8-12) walking rate ``v / r`` (r = the preset's curvature radius) when
  v >= 0.1 m/s, scaled by ``|F| 2.5 / 15`` (eq. 10), capped at 15 deg/s (eq. 11);
  the head-rotation term of the limits preset (pm4vr: x0.85 / x1.3, still a TODO
  there); ``max(baseline, moving, rotation)`` (eq. 12; the preset's baseline
  replaces pm4vr's 1.5 deg/s so every controller runs at the same limits);
- APF-R reset: turn to face F (OpenRDW ``APF_Resetter``), the wall normal when F
  points into the wall; a user closer than the person buffer ahead resets too.

Cut to the frame's allowance (``Limits.clamp_rate``) like every controller: eq. 10
can raise the walking rate above the preset's curvature.  The other users come in
``Observation.others_xy`` / ``others_velocity_xy`` (their headings from the
velocity; a standing user has no heading, cos = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.redirect.base import Observation, ResetRequest, RoomBoundary, Steering, UserMotion
from freewalk.redirect.common import PoseController, outside_room, pose_room


@dataclass(frozen=True)
class BachmannApfConfig:
    """pm4vr constants."""

    gamma: float = 1.5
    scale_multiplier: float = 2.5
    force_norm: float = 15.0  # t_a_norm
    max_rate_deg_s: float = 15.0
    walking_threshold_m_s: float = 0.1
    person_trigger_m: float = 1.0  # centres closer than this, heading at them: reset


def person_ahead(
    xy: np.ndarray, heading: float, others: np.ndarray | None, trigger_m: float
) -> np.ndarray | None:
    """The nearest other user within trigger_m whose bearing is under 89 deg, else None."""
    if others is None or len(others) == 0:
        return None
    best, best_d = None, trigger_m
    for p in others:
        dx, dy = float(p[0] - xy[0]), float(p[1] - xy[1])
        d = math.hypot(dx, dy)
        if d < best_d and (dx * math.cos(heading) + dy * math.sin(heading)) > d * math.cos(
            math.radians(89.0)
        ):
            best, best_d = np.asarray(p, dtype=float), d
    return best


class BachmannApfController(PoseController[BachmannApfConfig]):
    """Steer along the multi-user potential field's force; reset toward it."""

    name = "apf-bachmann"

    def default_config(self) -> BachmannApfConfig:
        return BachmannApfConfig()

    def reset_state(self) -> None:
        """Stateless."""

    def force(
        self, xy: np.ndarray, heading: float, room: RoomBoundary, obs: Observation
    ) -> np.ndarray:
        """F (eq. 1) in the map frame."""
        a, b = room.segments[:, 0:2], room.segments[:, 2:4]
        e = b - a
        ee = np.maximum(np.einsum("ij,ij->i", e, e), 1e-12)
        s = np.clip(np.einsum("ij,ij->i", xy - a, e) / ee, 0.0, 1.0)
        dvec = xy - (a + s[:, None] * e)
        dw = np.maximum(np.hypot(dvec[:, 0], dvec[:, 1]), 1e-6)
        others = obs.others_xy if obs.others_xy is not None else np.zeros((0, 2))
        hvec = xy - np.asarray(others, dtype=float).reshape(-1, 2)
        du = np.maximum(np.hypot(hvec[:, 0], hvec[:, 1]), 1e-6)
        big_d = float(dw.sum() + du.sum())  # (eq. 2-5)
        f = (dvec / dw[:, None] * (big_d / dw)[:, None]).sum(axis=0)  # (eq. 6)
        vel = obs.others_velocity_xy
        for j in range(len(du)):
            to_other = -hvec[j] / du[j]
            cos_user = math.cos(heading) * to_other[0] + math.sin(heading) * to_other[1]
            cos_other = 0.0
            if vel is not None:
                sp = math.hypot(float(vel[j][0]), float(vel[j][1]))
                if sp > 1e-6:
                    cos_other = float(-(vel[j][0] * to_other[0] + vel[j][1] * to_other[1]) / sp)
            kappa = min(1.0, max(0.0, 0.5 * (cos_user + cos_other)))  # (eq. 3)
            f += kappa * hvec[j] / du[j] * big_d / (du[j] * self.config.gamma)  # (eq. 7)
        return f

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        xy, heading, room = pose_room(self.name, self.room, obs, motion)
        if not room.contains(xy):
            return outside_room(xy, heading, room, self.limits, motion)
        cfg, lim = self.config, self.limits
        f = self.force(xy, heading, room, obs)
        f_rad = math.atan2(float(f[1]), float(f[0]))
        # APF-R: walls within the buffer or a user within the person trigger.
        reset = self.resetter.check_pose(xy, heading, room, gradient_rad=f_rad)
        other = person_ahead(xy, heading, obs.others_xy, cfg.person_trigger_m)
        if reset is None and other is not None:
            reset = self._face(heading, f_rad, xy, other)
        if reset is not None:
            return Steering(0.0, reset=reset)
        theta = math.atan2(math.sin(f_rad - heading), math.cos(f_rad - heading))
        d = 1.0 if theta >= 0.0 else -1.0
        v, w = motion.linear_speed_m_s, motion.angular_speed_rad_s
        moving = lim.walking_rate_rad_s(v) if abs(v) >= cfg.walking_threshold_m_s else 0.0
        moving *= math.hypot(float(f[0]), float(f[1])) * cfg.scale_multiplier / cfg.force_norm
        moving = min(moving, math.radians(cfg.max_rate_deg_s))  # (eq. 10-11)
        rot = lim.turning_rate_rad_s(w, d)
        rate = lim.clamp_rate(d * max(lim.baseline_rad_s, moving, rot), v, w)  # (eq. 12)
        return Steering(rate, gains={"moving": moving, "rotation": rot}, target_rad=theta)

    def _face(
        self, heading: float, f_rad: float, xy: np.ndarray, other: np.ndarray
    ) -> ResetRequest:
        """Face F, or straight away from the other user when F points at them."""
        away = math.atan2(float(xy[1] - other[1]), float(xy[0] - other[0]))
        target = f_rad if math.cos(f_rad - away) > 0.0 else away
        turn = math.atan2(math.sin(target - heading), math.cos(target - heading))
        floor = math.radians(self.resetter.config.min_turn_deg)
        if abs(turn) < floor:
            turn = floor if turn >= 0.0 else -floor
        return ResetRequest(kind="apf-r", turn_rad=turn, reason="person ahead")
