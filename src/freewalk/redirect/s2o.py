"""Steer-to-orbit as the toolkits implement it (RDWT / OpenRDW ``S2ORedirector``).

Hodgson & Bachmann 2013 (S2O); the shared steer-to rule is in s2c.py.  The orbit
is a circle about the room centre of radius 5 m, or min(w, h) / 5 when either
side is <= 10 m (OpenRDW; RDWT always uses 5 m).  Inside the orbit the two
candidate targets lie on it at +-60 deg about the centre-to-user direction;
outside it they are the tangent points (alpha = acos(r / d)).  The candidate
with the smaller bearing is chosen, every frame.
"""

from __future__ import annotations

import math

import numpy as np

from freewalk.redirect.base import RoomBoundary, bearing_rad
from freewalk.redirect.s2c import SteerToController


class S2OController(SteerToController):
    """Steer-to-orbit."""

    name = "s2o"

    def orbit_radius_m(self, room: RoomBoundary) -> float:
        w, h = room.size_xy
        if min(w, h) <= self.config.small_room_m:
            return min(w, h) / 5.0
        return self.config.orbit_radius_m

    def target(self, xy: np.ndarray, heading: float, room: RoomBoundary) -> np.ndarray:
        c = room.center_xy
        r = self.orbit_radius_m(room)
        dx, dy = float(xy[0] - c[0]), float(xy[1] - c[1])
        d = math.hypot(dx, dy)
        phi = math.atan2(dy, dx) if d > 1e-9 else heading
        alpha = math.radians(self.config.orbit_candidates_deg) if d < r else math.acos(r / d)
        best, best_b = c, math.inf
        for s in (1.0, -1.0):
            p = c + r * np.array([math.cos(phi + s * alpha), math.sin(phi + s * alpha)])
            b = abs(bearing_rad(heading, xy, p))
            if b < best_b:
                best, best_b = p, b
        return best
