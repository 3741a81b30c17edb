"""The simulated ultrasonic ring the dissertation built first (Ch. II-A, Fig. 7, 13-14).

Eight single-transducer sonars in two semi-rings around the user (front and
back, Fig. 7/13): "eight measurements over a 360-degree coverage area", an
effective range "under 7 meters".  Each transducer returns only the distance to
the NEAREST echo inside its beam cone (Fig. 11: a transducer cannot tell objects
apart).  They fire in sequence, never together, with a blanking period between
two so the previous ping dies out (Fig. 14); one transducer's slot is the echo's
round trip ``2 r / c`` (the whole listening window ``2 r_max / c`` when nothing
answers) plus the blanking, so the ring's update rate falls as the ranges and the
number of transducers grow -- a full cycle takes "seconds" (Ch. II-A).

Between its firings a transducer's reading is held: the scan handed to the
controller mixes readings up to one cycle old, taken from where the user was
then (the body-fixed ring has turned and moved with them since).

Numbers the dissertation does not give (our choices, in UltrasonicConfig):
transducers every 45 deg (semi-rings centred ahead and behind, first at -157.5
deg), a 15 deg half-angle cone (sampled by 7 rays), 7.0 m range, 0.15 m minimum,
c = 343 m/s, a 60 ms blanking period (a cycle of 0.5-0.8 s), 1 % range noise.
The output is a LaserScan with 8 beams (45 deg apart), so every scan consumer --
the potential field, the scan reset -- runs on it unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.world.floorplan import FloorPlan
from freewalk.world.raycast import cast_rays, cast_rays_circles


@dataclass(frozen=True)
class UltrasonicConfig:
    """The ring (module docstring for which values are the dissertation's)."""

    n_transducers: int = 8
    first_angle_deg: float = -157.5
    cone_half_angle_deg: float = 15.0
    rays_per_cone: int = 7
    range_max_m: float = 7.0
    range_min_m: float = 0.15
    speed_of_sound_m_s: float = 343.0
    blanking_s: float = 0.060
    noise_frac: float = 0.01

    def __post_init__(self) -> None:
        if self.n_transducers < 1 or self.rays_per_cone < 1:
            raise ConfigError("the ultrasonic ring needs at least one transducer and one ray")

    @property
    def increment_rad(self) -> float:
        return 2.0 * math.pi / self.n_transducers

    def slot_s(self, range_m: float) -> float:
        """One transducer's slot: the echo's round trip (or the full window) plus blanking."""
        r = range_m if math.isfinite(range_m) else self.range_max_m
        return 2.0 * min(r, self.range_max_m) / self.speed_of_sound_m_s + self.blanking_s

    def cycle_s(self, ranges_m: ArrayLike) -> float:
        """Time for every transducer to fire once at these ranges (Fig. 14)."""
        return float(sum(self.slot_s(float(r)) for r in np.asarray(ranges_m, dtype=float)))


class UltrasonicRing:
    """The ring's scans of a floor plan from the user's poses over time."""

    def __init__(
        self, plan: FloorPlan, config: UltrasonicConfig | None = None, seed: int = 0
    ) -> None:
        self.plan = plan
        self.config = config or UltrasonicConfig()
        c = self.config
        self._rng = np.random.default_rng(seed)
        self._angles = math.radians(c.first_angle_deg) + c.increment_rad * np.arange(
            c.n_transducers
        )
        h = math.radians(c.cone_half_angle_deg)
        self._spread = np.linspace(-h, h, c.rays_per_cone) if c.rays_per_cone > 1 else np.zeros(1)
        self.reset()

    def reset(self) -> None:
        n = self.config.n_transducers
        self._ranges = np.full(n, np.inf)  # held readings (body frame at their firing)
        self._next = 0  # the transducer to fire next
        self._next_t = 0.0
        self.firings = 0
        self.last_cycle_s = math.nan
        self._cycle_start = 0.0

    def nearest_echo(self, T_map: FloatArray, k: int, circles: FloatArray | None = None) -> float:
        """Transducer k's reading from pose T: the nearest return in its cone, noisy, clipped."""
        c = self.config
        a = float(T_map[2]) + self._angles[k] + self._spread
        dirs = np.column_stack([np.cos(a), np.sin(a)])
        o = np.asarray(T_map[:2], dtype=float)
        r = cast_rays(o, dirs, self.plan.segments)
        if circles is not None and len(circles):
            r = np.minimum(r, cast_rays_circles(o, dirs, circles))
        d = float(r.min())
        if d > c.range_max_m:
            return math.inf
        d *= 1.0 + c.noise_frac * float(self._rng.standard_normal())
        return -math.inf if d < c.range_min_m else min(d, c.range_max_m)

    def scan(self, t_s: float, T_map: ArrayLike, circles: FloatArray | None = None) -> LaserScan:
        """Fire every transducer whose turn came by t_s (from the current pose); the held ring."""
        c = self.config
        T = np.asarray(T_map, dtype=float)
        while self._next_t <= t_s + 1e-12:
            k = self._next
            self._ranges[k] = self.nearest_echo(T, k, circles)
            self._next_t += c.slot_s(float(self._ranges[k]))
            self.firings += 1
            self._next = (k + 1) % c.n_transducers
            if self._next == 0:
                self.last_cycle_s = self._next_t - self._cycle_start
                self._cycle_start = self._next_t
        return LaserScan(
            t_s=float(t_s),
            angle_min_rad=float(self._angles[0]),
            angle_increment_rad=c.increment_rad,
            ranges_m=self._ranges.copy(),
            range_min_m=c.range_min_m,
            range_max_m=c.range_max_m,
        )
