"""The redirection controller interface shared by every controller, the simulator and the runtime.

Sign convention (one for the whole package).  Every frame a controller returns
``Steering.injected_yaw_rate_rad_s``: the rate at which the **virtual world is
rotated about the user**, positive = counter-clockwise seen from above (REP 103
yaw, frame ``map``).  The user's virtual heading is their real heading minus the
accumulated world rotation, so a positive (CCW) injection makes their virtual
heading drift clockwise; to keep walking along their virtual path they turn
**counter-clockwise (left) in the real room** by the same amount.  Hence the
sign of the injection is the sign of the real turn the controller wants:
positive steers the user left, negative right.  ``rotate_world_about_user``
applies one frame of it to ``T_virtual_world_map`` (the transform the
controller owns, docs/conventions.md) so that the user's virtual position is unchanged
and their virtual heading decreases by ``rate * dt``.

Controllers are absolute (they read ``Observation.T_map_base`` and the room) or
relative (they read ``Observation.scan``, the laser frame being the body frame,
FLU).  A reset is requested through ``Steering.reset`` (see resets.py); the
caller turns the user and rotates the world with ``ResetExecution``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.geometry.se2 import se2_compose, se2_inverse
from freewalk.redirect.limits import Limits
from freewalk.world.floorplan import FloorPlan, polygon_edges


@dataclass(frozen=True)
class UserMotion:
    """The user's real motion this frame (body frame rates, map-frame heading)."""

    t_s: float
    dt_s: float
    linear_speed_m_s: float  # |v| of the body over the floor
    angular_speed_rad_s: float  # signed yaw rate, + = CCW (left)
    heading_rad: float | None = None  # real heading in ``map`` when known


@dataclass(frozen=True, eq=False)
class RoomBoundary:
    """What an absolute controller knows of the room, as plain arrays (frame ``map``).

    ``segments`` (M, 4) are the edges a walker must keep off (walkable area and
    obstacles), ``polygon`` the walkable area, ``center_xy`` its centroid.
    """

    segments: FloatArray
    polygon: FloatArray
    center_xy: FloatArray
    obstacles: tuple[FloatArray, ...] = ()
    name: str = "room"

    @classmethod
    def from_plan(cls, plan: FloorPlan) -> RoomBoundary:
        return cls(
            segments=plan.boundary_segments(),
            polygon=plan.walk_area,
            center_xy=plan.center,
            obstacles=tuple(plan.obstacles),
            name=plan.name,
        )

    @classmethod
    def from_polygon(cls, polygon: FloatArray, name: str = "room") -> RoomBoundary:
        poly = np.asarray(polygon, dtype=float)
        return cls.from_plan(FloorPlan(name=name, walls=poly))

    @property
    def size_xy(self) -> tuple[float, float]:
        lo, hi = self.polygon.min(axis=0), self.polygon.max(axis=0)
        return float(hi[0] - lo[0]), float(hi[1] - lo[1])

    def __post_init__(self) -> None:
        # Plain-float copies for the per-frame tests (faster than numpy for a few edges).
        rings = [self.polygon, *self.obstacles]
        object.__setattr__(self, "_rings", [np.asarray(r, dtype=float).tolist() for r in rings])
        object.__setattr__(self, "_segs", np.asarray(self.segments, dtype=float).tolist())

    def contains(self, xy: FloatArray) -> bool:
        """True when the point is in the walkable area and outside every obstacle."""
        x, y = float(xy[0]), float(xy[1])
        rings: list[list[list[float]]] = self._rings  # type: ignore[attr-defined]
        return _in_ring(x, y, rings[0]) and not any(_in_ring(x, y, r) for r in rings[1:])

    def nearest(self, xy: FloatArray) -> tuple[float, FloatArray]:
        """Distance (m) to the nearest boundary point and that point (2,)."""
        x, y = float(xy[0]), float(xy[1])
        best, bx, by = math.inf, x, y
        for x1, y1, x2, y2 in self._segs:  # type: ignore[attr-defined]
            ex, ey = x2 - x1, y2 - y1
            ee = ex * ex + ey * ey
            s = ((x - x1) * ex + (y - y1) * ey) / ee if ee > 0.0 else 0.0
            s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
            qx, qy = x1 + s * ex, y1 + s * ey
            d = (qx - x) * (qx - x) + (qy - y) * (qy - y)
            if d < best:
                best, bx, by = d, qx, qy
        return math.sqrt(best), np.array([bx, by])

    def near(self, xy: FloatArray, radius_m: float) -> list[tuple[float, float]]:
        """(distance, direction from the user rad) of each edge's nearest point within radius_m."""
        x, y = float(xy[0]), float(xy[1])
        out = []
        for x1, y1, x2, y2 in self._segs:  # type: ignore[attr-defined]
            ex, ey = x2 - x1, y2 - y1
            ee = ex * ex + ey * ey
            s = ((x - x1) * ex + (y - y1) * ey) / ee if ee > 0.0 else 0.0
            s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
            dx, dy = x1 + s * ex - x, y1 + s * ey - y
            d = math.hypot(dx, dy)
            if d <= radius_m and d > 1e-9:
                out.append((d, math.atan2(dy, dx)))
        return out


def _in_ring(x: float, y: float, ring: list[list[float]]) -> bool:
    """Even-odd point-in-polygon test."""
    inside = False
    x1, y1 = ring[-1]
    for x2, y2 in ring:
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
        x1, y1 = x2, y2
    return inside


def boundary_of(plan_or_polygon: FloorPlan | FloatArray | RoomBoundary) -> RoomBoundary:
    """A RoomBoundary from a FloorPlan, a polygon (K, 2) or itself."""
    if isinstance(plan_or_polygon, RoomBoundary):
        return plan_or_polygon
    if isinstance(plan_or_polygon, FloorPlan):
        return RoomBoundary.from_plan(plan_or_polygon)
    return RoomBoundary.from_polygon(np.asarray(plan_or_polygon, dtype=float))


@dataclass(frozen=True, eq=False)
class Observation:
    """What a controller may know this frame; each controller reads only its part."""

    scan: LaserScan | None = None  # laser frame = body frame (FLU)
    T_map_base: FloatArray | None = None  # [x, y, theta] of the user in the room
    room: RoomBoundary | None = None  # overrides the room given at construction
    T_virtual_base: FloatArray | None = None  # [x, y, theta] of the user in the virtual world
    virtual_world: RoomBoundary | None = None  # its walls (None = an open virtual world)
    others_xy: FloatArray | None = None  # (K, 2) other walkers in the room (frame map)
    others_velocity_xy: FloatArray | None = None  # (K, 2) their velocities (m/s)


@dataclass(frozen=True)
class ResetRequest:
    """Stop the virtual path and turn the user in place by ``turn_rad`` (real, signed, + = CCW).

    While the user turns, the world is rotated so that the virtual heading turns a
    full 360 degrees in the same direction (2:1 for a 180-degree turn): the
    virtual heading is unchanged when the reset ends.
    """

    kind: str  # "2:1", "reset-to-center", "reset-to-gradient"
    turn_rad: float
    reason: str = "wall ahead"


@dataclass(frozen=True)
class Steering:
    """A controller's output for one frame."""

    injected_yaw_rate_rad_s: float  # world rotation about the user, + = CCW (module docstring)
    gains: dict[str, float] = field(default_factory=dict)  # the candidate rates used (rad/s)
    reset: ResetRequest | None = None
    target_rad: float | None = None  # bearing of the target from the heading, + = left
    fault: str | None = None  # e.g. "scan-no-returns", "scan-invalid", "outside-room"
    translation_gain: float = 1.0  # virtual / real distance walked


class ResetChecker(Protocol):
    """The reset trigger a controller carries (``freewalk.redirect.resets.Resetter``)."""

    def check_scan(self, scan: LaserScan) -> ResetRequest | None: ...

    def check_pose(
        self, xy: FloatArray, heading_rad: float, room: RoomBoundary
    ) -> ResetRequest | None: ...


@runtime_checkable
class Controller(Protocol):
    """What the session (``freewalk.runtime.session``) asks of a redirection controller.

    - ``name``; ``needs_scan`` (a relative controller: reads ``Observation.scan``, the laser
      frame being the body frame) or ``needs_pose`` (an absolute one: reads
      ``Observation.T_map_base`` and its room); a controller that does not read the scan
      still gets the session's scan safety reset from ``resetter``.
    - ``limits``: the perceptual limits it draws its rates from.  The session clamps
      every frame's world rotation to ``max(baseline, walking term, turning term)`` of
      these limits for that frame's real motion (``runtime.session.allowed_rate_rad_s``),
      whatever ``step`` returns, and counts the frames it had to clamp.
    - ``resetter``: the reset trigger (walls ahead in the scan, or the pose in the room
      while the laser is out).
    - ``step(motion, obs)`` once per display frame, with ``UserMotion`` from the user's
      real, continuous motion (the head's yaw rate, the real track's speed, the real
      heading in the map) -- never the stepwise body yaw of Ch. V.  It returns a
      ``Steering``: the injected rate (rad/s, + = the world turns CCW), or a reset request.
    - ``reset_state()`` between runs; optionally ``prepare()``, a one-off set-up the session
      runs before its first frame rather than in it (``lookahead``'s tables).
    """

    name: str
    needs_scan: bool
    needs_pose: bool

    @property
    def limits(self) -> Limits: ...

    @property
    def resetter(self) -> ResetChecker: ...

    def step(self, motion: UserMotion, obs: Observation) -> Steering: ...

    def reset_state(self) -> None: ...


def rotate_world_about_user(
    T_virtual_world_map: FloatArray, T_map_base: FloatArray, dyaw_rad: float
) -> FloatArray:
    """One frame of injection: rotate the virtual world CCW by dyaw about the user.

    Returns the new ``T_virtual_world_map`` (map -> virtual_world).  The user's
    virtual position is unchanged and their virtual heading decreases by dyaw.
    """
    T_vw_base = se2_compose(T_virtual_world_map, T_map_base)
    T_vw_base_new = np.array([T_vw_base[0], T_vw_base[1], T_vw_base[2] - dyaw_rad])
    return se2_compose(T_vw_base_new, se2_inverse(T_map_base))


def sign(x: float) -> float:
    """+1.0, -1.0 or 0.0."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def bearing_rad(heading_rad: float, from_xy: FloatArray, to_xy: FloatArray) -> float:
    """Signed angle (+ = left) from the heading to the direction from -> to, in (-pi, pi]."""
    a = math.atan2(float(to_xy[1] - from_xy[1]), float(to_xy[0] - from_xy[0])) - heading_rad
    return math.atan2(math.sin(a), math.cos(a))


def edges(polygon: FloatArray) -> FloatArray:
    """The closed polygon's edges (K, 4)."""
    return polygon_edges(np.asarray(polygon, dtype=float))
