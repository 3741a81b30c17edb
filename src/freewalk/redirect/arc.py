"""ARC, the alignment-based redirection controller (Williams, Bera, Manocha, IEEE TVCG 2021).

The rule as the authors' simulator codes it (pasumi ``src/arc.cpp``;
shared/reference/redirected-walking.md 1.8).  Each frame, free distances are
cast forward (N), right (E) and left (W) from the physical pose in the room and
from the virtual pose in the virtual world; the signed losses are
``l_k = d_k(physical) - d_k(virtual)`` and ``loss = |l_N| + |l_E| + |l_W|``:

- ``loss < 0.1`` (``REDIRECTION_LOSS_THRESHOLD``): no redirection;
- turning: rotation gain (virtual / real) ``g = 0.875 g_prev + 0.125 g*`` with
  ``g* = 0.67`` when the loss rose since the last frame and ``1.24`` otherwise;
  the injection is ``(1 - g) omega`` (base.py: virtual heading = real - injected);
- walking: curve toward the side whose loss is larger (``l_W > l_E`` -> left) at
  ``min(1, |l_side|)`` x the curvature of the limits preset (pasumi: 7.5 m), and a
  translation gain ``clamp(d_N(physical) / d_N(virtual), 0.86, 1.26)``.

In an open virtual world (no walls) every virtual distance is ``open_distance_m``
(30 m, the laser's range: the virtual free distance of an unbounded world, cut
to what a sensor could see), so the target becomes the largest physical free
distance; with a walled virtual world (sim/virtual_worlds.py) the controller
aligns the two.  Reset R2FD (``src/reset_to_forward_distance.cpp``): of 20
sampled headings facing away from the nearest wall, the one whose physical
free distance best matches the virtual free distance ahead.

Our readings: "turning" is a yaw rate >= 1.5 deg/s while slower than 0.1 m/s
(pasumi's walker never turns while walking; ours corrects its bearing while
walking, and those frames count as walking); the rates are cut to the limits
preset like every controller (``Limits.clamp_rate``), which also bounds ARC's
1.24 gain to the preset's 20 % against the turn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.redirect.base import (
    Observation,
    ResetRequest,
    RoomBoundary,
    Steering,
    UserMotion,
)
from freewalk.redirect.common import PoseController, outside_room, pose_room
from freewalk.world.raycast import cast_rays


@dataclass(frozen=True)
class ArcConfig:
    """pasumi ARC constants."""

    loss_threshold_m: float = 0.1  # REDIRECTION_LOSS_THRESHOLD
    rotation_gain_min: float = 0.67
    rotation_gain_max: float = 1.24
    rotation_smoothing: float = 0.125  # ROTA_GAIN_SMOOTHING
    open_distance_m: float = 30.0  # virtual free distance in an open world (our choice)
    walking_threshold_m_s: float = 0.1
    turning_threshold_deg_s: float = 1.5
    reset_samples: int = 20  # R2FD SAMPLE_RATE


def free_distances(
    segments: np.ndarray, T: np.ndarray, angles_rad: np.ndarray, cap_m: float
) -> np.ndarray:
    """Free distance (m, at most cap_m) from pose T = [x, y, theta] at each relative angle."""
    a = float(T[2]) + angles_rad
    d = cast_rays(np.asarray(T[:2], dtype=float), np.column_stack([np.cos(a), np.sin(a)]), segments)
    return np.minimum(d, cap_m)


_NEW = np.array([0.0, -0.5 * math.pi, 0.5 * math.pi])  # north, east (right), west (left)


class ArcController(PoseController[ArcConfig]):
    """Align the physical free distances N/E/W with the virtual ones."""

    name = "arc"

    def default_config(self) -> ArcConfig:
        return ArcConfig()

    def reset_state(self) -> None:
        self._prev_loss = -1.0
        self._prev_gain = 1.0

    def _virtual(self, obs: Observation, angles: np.ndarray) -> np.ndarray:
        """Virtual free distances at the angles (open world: open_distance_m)."""
        cap = self.config.open_distance_m
        if obs.virtual_world is None or obs.T_virtual_base is None:
            return np.full(len(angles), cap)
        return free_distances(obs.virtual_world.segments, obs.T_virtual_base, angles, cap)

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        xy, heading, room = pose_room(self.name, self.room, obs, motion)
        if not room.contains(xy):
            return outside_room(xy, heading, room, self.limits, motion)
        cfg, lim = self.config, self.limits
        T = np.array([xy[0], xy[1], heading])
        # Reset: R2FD instead of the room's default turn.
        nearest = room.nearest(xy)
        if self.resetter.check_pose(xy, heading, room, nearest=nearest) is not None:
            self.reset_state()
            return Steering(0.0, reset=self._r2fd(T, room, obs, nearest[1]))
        # Losses: physical minus virtual free distance, N / E / W.
        phys = free_distances(room.segments, T, _NEW, cfg.open_distance_m)
        l_n, l_e, l_w = phys - self._virtual(obs, _NEW)
        loss = abs(l_n) + abs(l_e) + abs(l_w)
        prev, self._prev_loss = self._prev_loss, loss
        v, w = motion.linear_speed_m_s, motion.angular_speed_rad_s
        if loss < cfg.loss_threshold_m:
            return Steering(0.0, gains={"loss": loss})
        turning = abs(v) < cfg.walking_threshold_m_s
        if turning and abs(w) >= math.radians(cfg.turning_threshold_deg_s):
            # Turning: slow the turn when it makes the alignment worse, speed it up otherwise.
            g_star = cfg.rotation_gain_min if loss > prev else cfg.rotation_gain_max
            g = (1.0 - cfg.rotation_smoothing) * self._prev_gain + cfg.rotation_smoothing * g_star
            self._prev_gain = g
            rate = lim.clamp_rate((1.0 - g) * w, v, w)
            return Steering(rate, gains={"loss": loss, "rotation_gain": g})
        if turning:
            return Steering(0.0, gains={"loss": loss})
        # Walking: curve toward the more misaligned side; translation gain from the front.
        if l_w == l_e:
            side, scale = 0.0, 0.0
        else:
            side, scale = (1.0, l_w) if l_w > l_e else (-1.0, l_e)
        curvature = min(1.0, abs(scale)) * lim.walking_rate_rad_s(v)
        virt_n = float(self._virtual(obs, _NEW[:1])[0])
        gt = lim.clamp_translation_gain(float(phys[0]) / max(virt_n, 1e-6))
        rate = lim.clamp_rate(side * curvature, v, w)
        return Steering(rate, gains={"loss": loss, "curvature": curvature}, translation_gain=gt)

    def _r2fd(
        self, T: np.ndarray, room: RoomBoundary, obs: Observation, q: np.ndarray
    ) -> ResetRequest:
        """Reset to forward distance: the away-facing heading whose free distance best
        matches the virtual one ahead."""
        cfg = self.config
        n = cfg.reset_samples
        absolute = 2.0 * math.pi * np.arange(n) / n
        normal = np.asarray(T[:2], dtype=float) - np.asarray(q, dtype=float)
        nn = math.hypot(float(normal[0]), float(normal[1]))
        if nn < 1e-9:
            normal, nn = room.center_xy - np.asarray(T[:2]), 1.0
        facing = (np.cos(absolute) * normal[0] + np.sin(absolute) * normal[1]) / nn > 1e-6
        rel = absolute - float(T[2])
        phys = free_distances(room.segments, T, rel, math.inf)
        virt_n = float(self._virtual(obs, np.zeros(1))[0])
        loss = np.where(facing, np.abs(phys - virt_n), np.inf)
        i = int(np.argmin(loss))
        turn = math.atan2(math.sin(rel[i]), math.cos(rel[i]))
        floor = math.radians(self.resetter.config.min_turn_deg)
        if abs(turn) < floor:
            turn = floor if turn >= 0.0 else -floor
        return ResetRequest(kind="r2fd", turn_rad=turn, reason="wall ahead")
