"""APF redirection for irregular rooms (Messinger et al., IEEE VR 2019), as OpenRDW codes it.

OpenRDW ``MessingerAPF_Redirector.cs`` (shared/reference/redirected-walking.md 1.5):
every wall and obstacle edge is split into pieces of at most 1 m; each piece whose
inward normal faces the user pushes with::

    f_i = C * L_i * d_hat_i / |d_i|^lambda,   C = 0.00897, lambda = 2.656

(d_i from the piece's nearest point to the user); the total force is normalised
and the user is steered toward it.  Walking rate = curvature x |v|, scaled up
near walls: with m the nearest distance and R the curvature radius, when m < R,
``t = 1 - m / R`` and ``rate = (1 - t) rate + t M`` (M = 15 deg/s), capped at M.
Rotation = max(baseline, g x |omega|) (capped); the larger of the two applies.
The paper's 1.5 deg/s baseline is replaced by the limits preset's baseline, so
that every controller runs at the same limits; the proximity scaling is applied
only while walking (>= 0.1 m/s, the APF family's threshold), since the code's
form would otherwise turn a standing user at up to 15 deg/s -- our reading.
The scaled rate is then cut to the frame's allowance (``Limits.clamp_rate``): at
1 m/s the scaling asks up to 15 deg/s, a 3.8 m radius, beyond the 7.5 m of the
``imperceptible`` preset, which every controller must keep to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.redirect.base import Observation, RoomBoundary, Steering, UserMotion, edges
from freewalk.redirect.common import PoseController, outside_room, pose_room


@dataclass(frozen=True)
class MessingerApfConfig:
    """OpenRDW MessingerAPF_Redirector constants."""

    c: float = 0.00897
    wall_exponent: float = 2.656
    max_piece_m: float = 1.0
    proximity_rate_deg_s: float = 15.0  # M
    walking_threshold_m_s: float = 0.1


def split_pieces(room: RoomBoundary, max_len_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Boundary pieces (P, 4) of at most max_len_m and their inward normals (P, 2).

    Walkable-area edges are counter-clockwise, so inward is to their left;
    obstacle edges are counter-clockwise too, so the free side is to their right.
    """
    out, normals = [], []
    groups = [(edges(room.polygon), 1.0)] + [(edges(o), -1.0) for o in room.obstacles]
    for segs, side in groups:
        for x1, y1, x2, y2 in segs:
            length = math.hypot(x2 - x1, y2 - y1)
            k = max(1, math.ceil(length / max_len_m))
            t = np.linspace(0.0, 1.0, k + 1)
            px, py = x1 + t * (x2 - x1), y1 + t * (y2 - y1)
            out.append(np.column_stack([px[:-1], py[:-1], px[1:], py[1:]]))
            n = side * np.array([-(y2 - y1), x2 - x1]) / max(length, 1e-12)
            normals.append(np.tile(n, (k, 1)))
    return np.vstack(out), np.vstack(normals)


class MessingerApfController(PoseController[MessingerApfConfig]):
    """Steer along the normalised APF force of the room's boundary pieces."""

    name = "apf-messinger"
    _cache: tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def default_config(self) -> MessingerApfConfig:
        return MessingerApfConfig()

    def reset_state(self) -> None:
        """Stateless."""

    def _pieces(self, room: RoomBoundary) -> tuple[np.ndarray, ...]:
        if self._cache is None or self._cache[0] != id(room):
            p, n = split_pieces(room, self.config.max_piece_m)
            a, e = p[:, 0:2], p[:, 2:4] - p[:, 0:2]
            ee = np.einsum("ij,ij->i", e, e)
            self._cache = (id(room), a, e, np.where(ee > 0, ee, 1.0), np.sqrt(ee), n)
        return self._cache[1:]

    def force(self, xy: np.ndarray, room: RoomBoundary) -> tuple[np.ndarray, float, np.ndarray]:
        """(unit force (2,), nearest distance, nearest point)."""
        a, e, ee, length, n = self._pieces(room)
        s = np.clip(np.einsum("ij,ij->i", xy - a, e) / ee, 0.0, 1.0)
        q = a + s[:, None] * e
        dvec = xy - q
        d = np.maximum(np.hypot(dvec[:, 0], dvec[:, 1]), 1e-6)
        facing = np.einsum("ij,ij->i", n, xy - (a + 0.5 * e)) > 0.0
        w = np.where(facing, self.config.c * length / d ** (self.config.wall_exponent + 1.0), 0.0)
        f = (dvec * w[:, None]).sum(axis=0)
        norm = math.hypot(float(f[0]), float(f[1]))
        i = int(np.argmin(d))
        return (f / norm if norm > 0 else f), float(d[i]), q[i]

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        xy, heading, room = pose_room(self.name, self.room, obs, motion)
        if not room.contains(xy):
            return outside_room(xy, heading, room, self.limits, motion)
        f, m, q = self.force(xy, room)
        f_rad = math.atan2(float(f[1]), float(f[0]))
        reset = self.resetter.check_pose(xy, heading, room, gradient_rad=f_rad, nearest=(m, q))
        if reset is not None:
            return Steering(0.0, reset=reset)
        theta = math.atan2(math.sin(f_rad - heading), math.cos(f_rad - heading))
        d = 1.0 if theta >= 0.0 else -1.0
        cfg, lim = self.config, self.limits
        v = motion.linear_speed_m_s
        big_m = math.radians(cfg.proximity_rate_deg_s)
        rot_c = lim.walking_rate_rad_s(v)
        radius = lim.curvature_radius_m
        if abs(v) >= cfg.walking_threshold_m_s and m < radius:
            t = 1.0 - m / radius
            rot_c = (1.0 - t) * rot_c + t * big_m  # proximity scaling
        rot_c = min(rot_c, big_m, math.radians(lim.walk_cap_deg_s))
        rot_r = max(lim.baseline_rad_s, lim.turning_rate_rad_s(motion.angular_speed_rad_s, d))
        rate = lim.clamp_rate(d * max(rot_c, rot_r), v, motion.angular_speed_rad_s)
        return Steering(rate, gains={"curvature": rot_c, "rotation": rot_r}, target_rad=theta)
