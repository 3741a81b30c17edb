"""The simulated Hokuyo UTM-30LX, built from its datasheet.

1081 beams over 270 degrees (0.25 degree steps, step 540 straight ahead), 0.1-30 m,
one 360-degree mirror turn every 25 ms (40 Hz) of which 270 degrees are measured,
so consecutive beams are 25 ms / 1440 apart.  Accuracy per the datasheet: +-30 mm
from 0.1 to 10 m and +-50 mm from 10 to 30 m; we read the +- bounds as 3 sigma of a
Gaussian range error (a choice: the datasheet does not name the distribution).
No return beyond 30 m is +inf; closer than 0.1 m is -inf (REP 117).  Optional:
skew from the carrier's motion during the sweep, spurious short returns (dust,
mixed pixels, a passer-by).  The same seed gives the same scans.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.world.floorplan import FloorPlan
from freewalk.world.raycast import cast_rays, cast_rays_circles


@dataclass(frozen=True)
class LaserConfig:
    """UTM-30LX parameters (Hokuyo UTM-30LX datasheet); every field may be changed."""

    n_beams: int = 1081
    angle_min_rad: float = math.radians(-135.0)
    angle_increment_rad: float = math.radians(0.25)
    range_min_m: float = 0.1
    range_max_m: float = 30.0
    scan_period_s: float = 0.025  # 40 Hz
    steps_per_turn: int = 1440  # time between beams = scan_period / steps_per_turn
    sigma_near_m: float = 0.010  # +-30 mm (3 sigma) for 0.1-10 m
    sigma_far_m: float = 0.050 / 3.0  # +-50 mm (3 sigma) for 10-30 m
    near_limit_m: float = 10.0
    skew: bool = False  # move the origin beam by beam during the sweep
    spurious_probability: float = 0.0  # per beam: a short return uniform in [min, true]

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.scan_period_s

    @property
    def time_increment_s(self) -> float:
        return self.scan_period_s / self.steps_per_turn


class SimulatedLaser:
    """Scans of a floor plan from given poses of the scanner in the ``map`` frame."""

    def __init__(self, plan: FloorPlan, config: LaserConfig | None = None, seed: int = 0) -> None:
        self.plan = plan
        self.config = config or LaserConfig()
        self._rng = np.random.default_rng(seed)
        c = self.config
        self._angles = c.angle_min_rad + c.angle_increment_rad * np.arange(c.n_beams)
        self._beam_dt = c.time_increment_s * np.arange(c.n_beams)

    def true_ranges(
        self,
        T_map_laser: ArrayLike,
        twist_laser: ArrayLike | None = None,
        circles: FloatArray | None = None,
    ) -> FloatArray:
        """Noise-free ranges (m, +inf where nothing is hit) from a pose [x, y, theta].

        twist_laser = (vx, vy, omega) in the scanner frame moves the origin during
        the sweep when ``skew`` is on.  ``circles`` (K, 3) [x, y, radius] are other
        people in the room (upright cylinders, frame ``map``), seen like the walls.
        """
        T = np.asarray(T_map_laser, dtype=float)
        n = self.config.n_beams
        if self.config.skew and twist_laser is not None:
            vx, vy, om = (float(v) for v in np.asarray(twist_laser, dtype=float))
            dt = self._beam_dt
            th = T[2] + om * dt
            c, s = np.cos(T[2]), np.sin(T[2])
            ox = T[0] + c * vx * dt - s * vy * dt
            oy = T[1] + s * vx * dt + c * vy * dt
            origins = np.column_stack([ox, oy])
        else:
            th = np.full(n, T[2])
            origins = np.broadcast_to(T[:2], (n, 2))
        heading = th + self._angles
        dirs = np.column_stack([np.cos(heading), np.sin(heading)])
        r = cast_rays(np.ascontiguousarray(origins), dirs, self.plan.segments)
        if circles is not None and len(circles):
            r = np.minimum(r, cast_rays_circles(np.ascontiguousarray(origins), dirs, circles))
        return r

    def scan(
        self,
        t_s: float,
        T_map_laser: ArrayLike,
        twist_laser: ArrayLike | None = None,
        circles: FloatArray | None = None,
    ) -> LaserScan:
        """One noisy scan stamped t_s (the time of the first beam); circles: other people."""
        c = self.config
        r = self.true_ranges(T_map_laser, twist_laser, circles)
        sigma = np.where(r <= c.near_limit_m, c.sigma_near_m, c.sigma_far_m)
        noisy = r + self._rng.standard_normal(r.shape) * sigma
        if c.spurious_probability > 0.0:
            spur = self._rng.random(r.shape) < c.spurious_probability
            short = c.range_min_m + self._rng.random(r.shape) * (
                np.minimum(r, c.range_max_m) - c.range_min_m
            )
            noisy = np.where(spur, short, noisy)
        out = np.where(~np.isfinite(r) | (noisy > c.range_max_m), np.inf, noisy)
        out = np.where(out < c.range_min_m, -np.inf, out)
        return LaserScan(
            t_s=float(t_s),
            angle_min_rad=c.angle_min_rad,
            angle_increment_rad=c.angle_increment_rad,
            ranges_m=out,
            range_min_m=c.range_min_m,
            range_max_m=c.range_max_m,
            time_increment_s=c.time_increment_s,
            scan_time_s=c.scan_period_s,
        )
