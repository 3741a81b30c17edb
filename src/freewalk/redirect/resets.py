"""Resets: when the user is about to leave the room, stop and turn them in place.

Trigger (OpenRDW ``Resetter.IfCollisionHappens``, RDWT ``ResetTrigger``): the user
is within ``buffer_m`` = 0.5 m of a boundary edge and heading into it (the
nearest boundary point lies less than 90 degrees off the heading).  Absolute
controllers test it on the pose and the room; relative ones on the scan (the
nearest return within the buffer in the front half-plane).

The turn the user makes (``ResetRequest.turn_rad``, real, + = CCW):

- ``2:1`` (Williams et al. 2007; OpenRDW ``TwoOneTurnResetter``): 180 degrees,
  toward the side the wall normal lies on -- except in a corner (below);
- ``reset-to-center`` (R2C; R2MPE ``TurnCenterResetter``): face the room centre,
  or the wall normal when the centre lies into the wall (Thomas & Rosenberg's
  MR2C fallback, without the +-70 degree variant);
- ``reset-to-gradient`` (R2G, Thomas & Rosenberg 2019): face the controller's
  gradient (the APF force), or the wall normal when it points into the wall.

Corner rule (ours, the same for every controller): if the new heading would face
another wall within 1 m, the user turns to face away from all walls within 1 m
instead; without it a 2:1 turn in a corner bounces between the two walls.

While the user turns, ``ResetExecution`` rotates the world so the virtual heading
turns a full 360 degrees with the real turn: the world rotation per frame is
``real_change * (1 - 2 pi / |turn|)`` (-real_change for the 2:1 turn), and the
virtual heading is where it was when the reset ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.errors import ConfigError
from freewalk.geometry.angles import wrap_angle
from freewalk.redirect.base import ResetRequest, RoomBoundary, sign

RESET_KINDS = ("2:1", "reset-to-center", "reset-to-gradient")
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class ResetConfig:
    """Reset strategy and trigger distance (OpenRDW ``RESET_TRIGGER_BUFFER`` = 0.5 m)."""

    kind: str = "2:1"
    buffer_m: float = 0.5
    min_turn_deg: float = 30.0  # choice: never turn less (keeps the world rotation ratio sane)
    corner_radius_m: float = 1.0  # corner rule: walls this close count when choosing the turn

    def __post_init__(self) -> None:
        if self.kind not in RESET_KINDS:
            raise ConfigError(
                f"unknown reset '{self.kind}'; choose one of {', '.join(RESET_KINDS)}"
            )


class Resetter:
    """Decides when to reset and how far to turn."""

    def __init__(self, config: ResetConfig | None = None) -> None:
        self.config = config or ResetConfig()

    def check_pose(
        self,
        xy: np.ndarray,
        heading_rad: float,
        room: RoomBoundary,
        gradient_rad: float | None = None,
        nearest: tuple[float, np.ndarray] | None = None,
    ) -> ResetRequest | None:
        """A reset when the pose is within the buffer of an edge and heading into it."""
        dist, q = nearest if nearest is not None else room.nearest(xy)
        if dist > self.config.buffer_m:
            return None
        to_wall = math.atan2(float(q[1] - xy[1]), float(q[0] - xy[0]))
        if dist > 1e-9 and math.cos(to_wall - heading_rad) <= 0.0:
            return None  # walking away from (or along) the wall
        away = to_wall + math.pi if dist > 1e-9 else heading_rad + math.pi
        center = math.atan2(float(room.center_xy[1] - xy[1]), float(room.center_xy[0] - xy[0]))
        walls = [d for _, d in room.near(xy, self.config.corner_radius_m)]
        return self._request(heading_rad, away, center, gradient_rad, walls)

    def check_scan(self, scan: LaserScan, gradient_rad: float | None = None) -> ResetRequest | None:
        """The same trigger from a scan (body frame): the nearest front return within the buffer."""
        r = scan.ranges_m
        a = scan.angles_rad()
        front = np.isfinite(r) & (np.abs(a) < 0.5 * math.pi) & (r <= self.config.buffer_m)
        if not np.any(front):
            return None
        i = int(np.argmin(np.where(front, r, np.inf)))
        away = float(a[i]) + math.pi  # relative to the heading
        close = np.isfinite(r) & (r <= self.config.corner_radius_m)
        return self._request(0.0, away, None, gradient_rad, [float(x) for x in a[close]])

    def _request(
        self,
        heading: float,
        away: float,
        center: float | None,
        gradient: float | None,
        walls: list[float],
    ) -> ResetRequest:
        """The turn for this strategy; ``walls`` = directions of the walls within the corner
        radius.  Corner rule (our choice, for every controller alike): when the chosen
        heading would face one of those walls, face away from all of them instead -- a
        plain 2:1 turn in a corner otherwise bounces between the two walls."""
        kind = self.config.kind
        target = away
        if kind == "reset-to-center" and center is not None and math.cos(center - away) > 0.0:
            target = center
        elif kind == "reset-to-gradient" and gradient is not None and math.cos(gradient - away) > 0:
            target = gradient
        two_one = kind == "2:1" or (kind == "reset-to-center" and center is None)
        new_heading = heading + math.pi if two_one else target
        if any(math.cos(w - new_heading) > 0.0 for w in walls):
            away_all = math.atan2(
                -sum(math.sin(w) for w in walls), -sum(math.cos(w) for w in walls)
            )
            return self._turn(kind if not two_one else "2:1", heading, away_all, "corner")
        if two_one:
            turn = math.pi * (sign(wrap_angle(away - heading)) or 1.0)
            return ResetRequest(kind="2:1", turn_rad=turn)
        return self._turn(kind, heading, target, "wall ahead")

    def _turn(self, kind: str, heading: float, target: float, reason: str) -> ResetRequest:
        turn = wrap_angle(target - heading)
        floor = math.radians(self.config.min_turn_deg)
        if abs(turn) < floor:
            turn = floor * (sign(turn) or 1.0)
        return ResetRequest(kind=kind, turn_rad=turn, reason=reason)


class ResetExecution:
    """Carries out a reset as the user turns: world rotation per frame, and when it is done."""

    def __init__(self, request: ResetRequest) -> None:
        self.request = request
        self.direction = sign(request.turn_rad) or 1.0
        self.remaining_rad = abs(request.turn_rad)
        self._ratio = _TWO_PI / max(abs(request.turn_rad), 1e-6)  # virtual / real turn

    @property
    def ratio(self) -> float:
        """The virtual turn over the real turn (2 for the 2:1 reset)."""
        return self._ratio

    @property
    def done(self) -> bool:
        return self.remaining_rad <= 1e-9

    def turn_command_rad(self, max_step_rad: float) -> float:
        """The real turn to make this frame (signed), at most max_step_rad."""
        return self.direction * min(self.remaining_rad, max_step_rad)

    def step(self, real_yaw_change_rad: float) -> float:
        """World rotation (rad, + = CCW) for this frame's real turn; advances the reset."""
        # progress is the turn made in the asked direction (a turn the other way undoes it)
        self.remaining_rad = max(0.0, self.remaining_rad - self.direction * real_yaw_change_rad)
        return real_yaw_change_rad * (1.0 - self._ratio)


def turn_away_request(
    xy: np.ndarray, heading_rad: float, room: RoomBoundary, kind: str = "forced"
) -> ResetRequest:
    """A reset that turns the user to face straight away from the nearest wall (>= 30 deg)."""
    dist, q = room.nearest(xy)
    if dist > 1e-9:
        away = math.atan2(float(xy[1] - q[1]), float(xy[0] - q[0]))
        if not room.contains(xy):
            away += math.pi  # outside: the room lies the other way
    else:
        away = math.atan2(float(room.center_xy[1] - xy[1]), float(room.center_xy[0] - xy[0]))
    turn = wrap_angle(away - heading_rad)
    if abs(turn) < math.radians(30.0):
        turn = math.radians(30.0) * (sign(turn) or 1.0)
    return ResetRequest(kind=kind, turn_rad=turn, reason="wall contact")
