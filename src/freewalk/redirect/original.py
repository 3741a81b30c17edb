"""The original redirected-walking mechanism: steer-to-center (dissertation Fig. 21 and 65).

After Razzaque et al. (the dissertation's [42], [44]), Ch. II-D and VI-B.1: three
candidate rates -- a baseline that is injected even when the user stands still
(1.0 deg/s), a rate proportional to |linear velocity| and one proportional to
|angular velocity| -- the largest is taken, scaled by the direction coefficient
sin(angle between the heading and the target), and clamped to a threshold::

    omega = clamp(max(w_base, k_v |v|, k_w |omega_user|) * sin(theta), +-w_max)

theta is the signed bearing of the target from the heading (+ = left, FLU); the
injection's sign is the sign of the real turn it asks for (base.py), so a target
on the left gives a CCW world rotation.  The dissertation's NED angles are
clockwise-positive; sin(theta) is odd, so the mirror maps the rule onto itself.
The gains come from the limits preset (dissertation: 13.0 deg/m, 0.2, 1 deg/s).
The threshold value is not given in the dissertation: ``clamp_deg_s`` = 30 deg/s
(the toolkits' turning cap) is our choice.

Heading straight away from the target gives sin(180 deg) = 0: no steering.  The
multiple-target variant ([44]) keeps a set of targets and, when the bearing to
the current one exceeds ``switch_bearing_deg``, picks the one with the smallest
bearing.  Targets: the centre and four points a quarter of the room's size from
it along the axes (those inside the room) -- our choice, [44]'s layout is not given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.redirect.base import Observation, RoomBoundary, Steering, UserMotion, bearing_rad
from freewalk.redirect.common import PoseController, outside_room, pose_room
from freewalk.redirect.limits import Limits
from freewalk.redirect.resets import Resetter


@dataclass(frozen=True)
class OriginalConfig:
    """Fig. 65 constants that are not perceptual limits."""

    clamp_deg_s: float = 30.0  # "a certain threshold" (Ch. VI-B.1); value is our choice
    multiple_targets: bool = False
    target_offset_frac: float = 0.25  # extra targets at centre +- frac * size along x and y
    switch_bearing_deg: float = 150.0  # "heading directly away" from the current target


class OriginalController(PoseController[OriginalConfig]):
    """Steer-to-center (single or multiple targets), absolute: needs the pose and the room."""

    name = "original"

    def __init__(
        self,
        limits: Limits,
        room: RoomBoundary | None = None,
        config: OriginalConfig | None = None,
        resetter: Resetter | None = None,
    ) -> None:
        super().__init__(limits, room, config, resetter)
        self.name = "original-multi" if self.config.multiple_targets else "original"
        self._targets: dict[int, np.ndarray] = {}

    def default_config(self) -> OriginalConfig:
        return OriginalConfig()

    def reset_state(self) -> None:
        self._current = 0

    def targets(self, room: RoomBoundary) -> np.ndarray:
        """The target locations (K, 2): the centre first."""
        key = id(room)
        if key not in self._targets:
            c = room.center_xy
            pts = [c]
            if self.config.multiple_targets:
                w, h = room.size_xy
                f = self.config.target_offset_frac
                for dx, dy in ((f * w, 0.0), (-f * w, 0.0), (0.0, f * h), (0.0, -f * h)):
                    p = c + np.array([dx, dy])
                    if room.contains(p):
                        pts.append(p)
            self._targets = {key: np.array(pts)}
        return self._targets[key]

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        xy, heading, room = pose_room(self.name, self.room, obs, motion)
        nearest = room.nearest(xy)
        # A user outside the room: defined fallback (steer to the centre, flag it).
        if not room.contains(xy):
            return outside_room(xy, heading, room, self.limits, motion)
        # Reset when within the buffer and heading into a wall.
        reset = self.resetter.check_pose(xy, heading, room, nearest=nearest)
        if reset is not None:
            return Steering(0.0, reset=reset)
        # Target: the centre, or the most convenient of several targets.
        targets = self.targets(room)
        if self._current >= len(targets):
            self._current = 0
        theta = bearing_rad(heading, xy, targets[self._current])
        if len(targets) > 1 and abs(theta) > math.radians(self.config.switch_bearing_deg):
            bearings = [bearing_rad(heading, xy, t) for t in targets]
            self._current = int(np.argmin(np.abs(bearings)))
            theta = bearings[self._current]
        coeff = math.sin(theta)  # direction coefficient (Fig. 65)
        lim = self.limits
        # Three candidates, the largest taken (Fig. 65).
        base = lim.baseline_rad_s
        walk = lim.walking_rate_rad_s(motion.linear_speed_m_s)
        turn = lim.turning_rate_rad_s(motion.angular_speed_rad_s, coeff)
        rate = max(base, walk, turn) * coeff
        # Clamp to the threshold.
        cap = math.radians(self.config.clamp_deg_s)
        rate = max(-cap, min(cap, rate))
        return Steering(
            rate, gains={"baseline": base, "walking": walk, "turning": turn}, target_rad=theta
        )
