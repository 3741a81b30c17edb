"""Push/Pull Reactive APF redirection (Thomas & Rosenberg, IEEE VR 2019), as OpenRDW codes it.

OpenRDW ``ThomasAPF_Redirector.cs`` (shared/reference/redirected-walking.md 1.3):
the push term of the potential ``U(x) = sum_ob 1 / ||x - x_ob||`` over the nearest
point ``x_ob`` of every boundary and obstacle edge; its negative gradient::

    ng = normalize( sum_ob (x - x_ob) / ||x - x_ob||^3 )

The user is steered toward ng: ``dir`` = the side ng lies on (+ = left),
curvature = curvature x |v|, rotation = g x |omega| (g = with/against gain), both
capped; only the larger is applied.  No thresholds, no baseline, no smoothing.
A translation gain of x0.86 (OpenRDW ``MIN_TRANS_GAIN`` = -0.14, virtual / real)
is applied while walking against the gradient (dot(ng, heading) < 0), as in the
OpenRDW code.  ng also serves the reset-to-gradient strategy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.redirect.base import Observation, Steering, UserMotion
from freewalk.redirect.common import PoseController, outside_room, pose_room


@dataclass(frozen=True)
class ThomasApfConfig:
    """OpenRDW constants of the Thomas APF redirector."""

    translation_gain_against: float = 0.86  # 1 + MIN_TRANS_GAIN


def push_gradient(xy: np.ndarray, segments: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """(unit negative gradient (2,), nearest distance, nearest point) of the push potential."""
    x, y = float(xy[0]), float(xy[1])
    gx = gy = 0.0
    best, bx, by = math.inf, x, y
    for x1, y1, x2, y2 in segments.tolist():
        ex, ey = x2 - x1, y2 - y1
        ee = ex * ex + ey * ey
        s = ((x - x1) * ex + (y - y1) * ey) / ee if ee > 0.0 else 0.0
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        dx, dy = x - (x1 + s * ex), y - (y1 + s * ey)  # from the nearest point to the user
        d = max(math.hypot(dx, dy), 1e-6)
        gx += dx / d**3
        gy += dy / d**3
        if d < best:
            best, bx, by = d, x - dx, y - dy
    n = math.hypot(gx, gy)
    g = np.array([gx / n, gy / n]) if n > 0 else np.zeros(2)
    return g, best, np.array([bx, by])


class ThomasApfController(PoseController[ThomasApfConfig]):
    """Steer along the negative gradient of the wall push potential."""

    name = "apf-thomas"

    def default_config(self) -> ThomasApfConfig:
        return ThomasApfConfig()

    def reset_state(self) -> None:
        """Stateless."""

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        xy, heading, room = pose_room(self.name, self.room, obs, motion)
        if not room.contains(xy):
            return outside_room(xy, heading, room, self.limits, motion)
        # Negative gradient of the push potential.
        ng, dist, q = push_gradient(xy, room.segments)
        grad_rad = math.atan2(float(ng[1]), float(ng[0]))
        reset = self.resetter.check_pose(
            xy, heading, room, gradient_rad=grad_rad, nearest=(dist, q)
        )
        if reset is not None:
            return Steering(0.0, reset=reset, target_rad=grad_rad - heading)
        theta = math.atan2(math.sin(grad_rad - heading), math.cos(grad_rad - heading))
        d = 1.0 if theta >= 0.0 else -1.0
        # The larger of curvature and rotation, signed toward ng.
        rot_c = self.limits.walking_rate_rad_s(motion.linear_speed_m_s)
        rot_r = self.limits.turning_rate_rad_s(motion.angular_speed_rad_s, d)
        against = math.cos(theta) < 0.0 and motion.linear_speed_m_s > 0.0
        gt = self.config.translation_gain_against if against else 1.0
        return Steering(
            d * max(rot_c, rot_r),
            gains={"curvature": rot_c, "rotation": rot_r},
            target_rad=theta,
            translation_gain=gt,
        )
