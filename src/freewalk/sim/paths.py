"""Virtual paths for the redirection bench: waypoints in the path's own frame.

A path starts at the origin facing +x; the simulator places it at the user's
start pose.  Kinds (shared/reference/redirected-walking.md 3.2):

- ``random``: OpenRDW ``RandomTurn`` -- segments U(2, 8) m, turns U(-180, 180)
  deg, 400 m (``generatedPathLength``);
- ``straight``: RDWT ``LongWalk`` -- one straight 1000 m walk (as 20 m segments,
  OpenRDW ``StraightLine``);
- ``walk-straight``: the dissertation's first experiment (Fig. 73): "walk in a
  straight line"; its figure shows about 70 m of virtual path, we use 100 m;
- ``walk-randomly``: the dissertation's second experiment (Fig. 75): "walk
  randomly"; its protocol is not given, so we model free wandering as segments
  U(3, 10) m with turns U(-90, 90) deg, 200 m -- our choice.

The first segment always runs along +x (the start heading).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError

PATHS = ("random", "straight", "walk-straight", "walk-randomly")


@dataclass(frozen=True, eq=False)
class VirtualPath:
    """Waypoints (N, 2) in metres, the first at the origin, in the path's own frame."""

    name: str
    waypoints_xy: FloatArray

    @property
    def length_m(self) -> float:
        d = np.diff(self.waypoints_xy, axis=0)
        return float(np.sum(np.hypot(d[:, 0], d[:, 1])))


def _from_segments(name: str, lengths_m: FloatArray, turns_rad: FloatArray) -> VirtualPath:
    headings = np.cumsum(turns_rad)
    steps = np.column_stack([lengths_m * np.cos(headings), lengths_m * np.sin(headings)])
    pts = np.vstack([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    return VirtualPath(name=name, waypoints_xy=pts)


def random_turns(
    length_m: float = 400.0,
    segment_m: tuple[float, float] = (2.0, 8.0),
    turn_deg: tuple[float, float] = (-180.0, 180.0),
    seed: int = 0,
    name: str = "random",
) -> VirtualPath:
    """Segments U(segment_m) with turns U(turn_deg) between them, cut to length_m exactly."""
    if length_m <= 0:
        raise ConfigError(f"path length must be positive, got {length_m} m")
    rng = np.random.default_rng(seed)
    lengths: list[float] = []
    while sum(lengths) < length_m:
        lengths.append(float(rng.uniform(*segment_m)))
    lengths[-1] -= sum(lengths) - length_m
    turns = np.radians(rng.uniform(*turn_deg, size=len(lengths)))
    turns[0] = 0.0
    return _from_segments(name, np.array(lengths), turns)


def straight(
    length_m: float = 1000.0, segment_m: float = 20.0, name: str = "straight"
) -> VirtualPath:
    """A straight walk along +x, as segments of segment_m."""
    if length_m <= 0:
        raise ConfigError(f"path length must be positive, got {length_m} m")
    n = max(1, math.ceil(length_m / segment_m))
    lengths = np.full(n, length_m / n)
    return _from_segments(name, lengths, np.zeros(n))


def make_path(kind: str, length_m: float | None = None, seed: int = 0) -> VirtualPath:
    """A path by kind (PATHS) with its default length unless length_m is given."""
    if kind == "random":
        return random_turns(400.0 if length_m is None else length_m, seed=seed)
    if kind == "straight":
        return straight(1000.0 if length_m is None else length_m)
    if kind == "walk-straight":
        return straight(100.0 if length_m is None else length_m, name="walk-straight")
    if kind == "walk-randomly":
        return random_turns(
            200.0 if length_m is None else length_m,
            segment_m=(3.0, 10.0),
            turn_deg=(-90.0, 90.0),
            seed=seed,
            name="walk-randomly",
        )
    raise ConfigError(f"unknown path '{kind}'; choose one of {', '.join(PATHS)}")
