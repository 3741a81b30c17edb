"""SRL, the reinforcement-learned steering of Strauss et al. (IEEE TVCG 2020), as OpenRDW runs it.

OpenRDW ``DeepLearning_Redirector.cs`` (shared/reference/redirected-walking.md 1.7;
shared/data/rdw/openrdw-srlnet/README.md):

1. state = the user's real (x, y) scaled from the room's bounding box to [0, 1]
   and heading (deg, CCW from +x, in [-180, 180]) scaled to [0, 1]; the network
   input is the last 10 states, oldest first (30 values); at the start and after
   every reset the history is 10 copies of the current state;
2. every 20 toolkit frames (60 Hz: 1/3 s; we keep that time spacing) a new state
   is appended and the network run; its action mean ``a`` in [-1, 1]^3 is held in
   between;
3. gains: translation ``g_t`` from [-1, 1] to [t_min - 1, t_max - 1] (added to 1),
   rotation ``g_r`` to [-g_against, +g_with] (injection ``g_r * omega``, + = with the
   turn), curvature ``g_c`` to [-1/R, +1/R] rad/m (injection ``g_c * |v|``); the
   three come from the limits preset (OpenRDW: 0.86-1.26, -0.2/+0.49, R = 7.5 m).

Unity's ground plane (x, z) is the map's (x, y) and its injected rotations, like
ours, are signed so that + steers the user left (s2c.py), so the signs carry
over.  The sum of the rotation and curvature injections is cut to the frame's
allowance (``Limits.clamp_rate``).  The network is a callable ``policy(x) ->
action`` (x: (30,) float32) so that this module stays pure; sim/srl_net.py loads
OpenRDW's ONNX files with onnxruntime (the ``srl`` extra) from a path the user
gives and picks the one for the room's width.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np

from freewalk.redirect.base import Observation, RoomBoundary, Steering, UserMotion
from freewalk.redirect.common import outside_room, pose_room
from freewalk.redirect.limits import Limits
from freewalk.redirect.resets import Resetter

Policy = Callable[[np.ndarray], np.ndarray]
HISTORY = 10
QUERY_PERIOD_S = 20.0 / 60.0  # every 20 frames at the toolkit's 60 Hz


def srl_state(xy: np.ndarray, heading_rad: float, room: RoomBoundary) -> tuple[float, float, float]:
    """(x, y, heading) scaled to [0, 1] over the room's bounding box and [-180, 180] deg."""
    lo, hi = room.polygon.min(axis=0), room.polygon.max(axis=0)
    span = np.maximum(hi - lo, 1e-9)
    h = math.degrees(math.atan2(math.sin(heading_rad), math.cos(heading_rad)))
    return (
        float((xy[0] - lo[0]) / span[0]),
        float((xy[1] - lo[1]) / span[1]),
        (h + 180.0) / 360.0,
    )


def srl_network_width(room: RoomBoundary) -> int:
    """The OpenRDW network for a room: the width in {10, ..., 50} m nearest the mean side."""
    w, h = room.size_xy
    box = 0.5 * (w + h)
    return min((10, 20, 30, 40, 50), key=lambda n: (abs(n - box), n))


class SrlController:
    """Run the learned policy on the pose history; apply its three gains."""

    name = "srl"
    needs_scan = False
    needs_pose = True

    def __init__(
        self,
        limits: Limits,
        policy: Policy,
        room: RoomBoundary | None = None,
        resetter: Resetter | None = None,
    ) -> None:
        self.limits = limits
        self.policy = policy
        self.room = room
        self.resetter = resetter or Resetter()
        self.reset_state()

    def reset_state(self) -> None:
        self._states: deque[tuple[float, float, float]] = deque(maxlen=HISTORY)
        self._action = np.zeros(3)
        self._since_query_s = math.inf

    def _query(self, state: tuple[float, float, float]) -> None:
        if not self._states:
            self._states.extend([state] * HISTORY)  # start / after a reset
        self._states.append(state)
        x = np.asarray(self._states, dtype=np.float32).reshape(-1)
        a = np.asarray(self.policy(x), dtype=float).reshape(-1)
        self._action = np.clip(a[:3], -1.0, 1.0) if np.all(np.isfinite(a[:3])) else np.zeros(3)

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        xy, heading, room = pose_room(self.name, self.room, obs, motion)
        if not room.contains(xy):
            return outside_room(xy, heading, room, self.limits, motion)
        reset = self.resetter.check_pose(xy, heading, room)
        if reset is not None:
            self._states.clear()  # the history restarts after the reset
            self._since_query_s = math.inf
            return Steering(0.0, reset=reset)
        # The network, every 1/3 s on the last ten states.
        self._since_query_s += motion.dt_s
        if self._since_query_s >= QUERY_PERIOD_S - 1e-9:
            self._query(srl_state(xy, heading, room))
            self._since_query_s = 0.0
        a_t, a_r, a_c = (float(v) for v in self._action)
        lim = self.limits
        # Linear maps from [-1, 1] to the preset's gain ranges.
        t_lo, t_hi = lim.translation_gain_min - 1.0, lim.translation_gain_max - 1.0
        g_t = t_lo + (a_t + 1.0) * 0.5 * (t_hi - t_lo)
        g_r = -lim.rotation_gain_against + (a_r + 1.0) * 0.5 * (
            lim.rotation_gain_with + lim.rotation_gain_against
        )
        k = 1.0 / lim.curvature_radius_m
        g_c = -k + (a_c + 1.0) * k
        v, w = motion.linear_speed_m_s, motion.angular_speed_rad_s
        rate = lim.clamp_rate(g_r * w + g_c * abs(v), v, w)
        return Steering(
            rate,
            gains={"translation": g_t, "rotation": g_r, "curvature": g_c},
            translation_gain=lim.clamp_translation_gain(1.0 + g_t),
        )
