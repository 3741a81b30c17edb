"""Floor plans: a room's walls, its furniture and the area a walker may use.

A FloorPlan is polygons in metres in the room frame (``map``): ``walls`` is the
outer boundary, ``obstacles`` are furniture or pillars the laser sees, and ``area``
is where a person may walk (the walls' interior by default; smaller when, say, a
court lies inside a larger hall).  Plans are JSON files; see :mod:`freewalk.logs.rooms`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from freewalk.core.types import FloatArray
from freewalk.errors import RoomError
from freewalk.world.raycast import point_segment_distances


def polygon_edges(poly: FloatArray) -> FloatArray:
    """The closed polygon's edges as segments (K, 4)."""
    return np.hstack([poly, np.roll(poly, -1, axis=0)])


def polygon_area(poly: FloatArray) -> float:
    """Signed area (positive when counter-clockwise)."""
    x, y = poly[:, 0], poly[:, 1]
    return float(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def polygon_centroid(poly: FloatArray) -> FloatArray:
    """The area-weighted centroid of a simple polygon."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = 0.5 * np.sum(cross)
    return np.array([np.sum((x + xn) * cross), np.sum((y + yn) * cross)]) / (6.0 * a)


def points_in_polygon(points_xy: ArrayLike, poly: FloatArray) -> NDArray[np.bool_]:
    """Even-odd rule point-in-polygon test for points (N, 2)."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    x, y = p[:, 0:1], p[:, 1:2]
    x1, y1 = poly[None, :, 0], poly[None, :, 1]
    x2, y2 = np.roll(poly[:, 0], -1)[None, :], np.roll(poly[:, 1], -1)[None, :]
    crosses = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    inside = crosses & (x < x_at)
    return np.asarray(np.count_nonzero(inside, axis=1) % 2 == 1)


def _crossing_edges(poly: FloatArray) -> tuple[int, int] | None:
    """Two non-adjacent edges that cross properly, or None; linear for spread-out polygons.

    Uniform grid binning: the edges' bounding boxes go into a sqrt(n) x sqrt(n) grid
    over the polygon's box, and only edges sharing a cell are tested (with the
    orientation test, vectorised per cell).  n edges of bounded length cost O(n).
    """
    n = poly.shape[0]
    a, b = poly, np.roll(poly, -1, axis=0)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    origin = lo.min(axis=0)
    cells = max(1, math.isqrt(n))
    size = np.maximum((hi.max(axis=0) - origin) / cells, 1e-12)
    c_lo = np.clip(((lo - origin) / size).astype(np.int64), 0, cells - 1)
    c_hi = np.clip(((hi - origin) / size).astype(np.int64), 0, cells - 1)
    bins: dict[tuple[int, int], list[int]] = {}
    for e in range(n):
        for i in range(c_lo[e, 0], c_hi[e, 0] + 1):
            for j in range(c_lo[e, 1], c_hi[e, 1] + 1):
                bins.setdefault((i, j), []).append(e)
    for edges in bins.values():
        if len(edges) < 2:
            continue
        idx = np.asarray(edges)
        ii, jj = np.triu_indices(len(idx), k=1)
        ei, ej = idx[ii], idx[jj]
        gap = np.abs(ei - ej)
        keep = (gap != 1) & (gap != n - 1)  # neighbours share a vertex
        ei, ej = ei[keep], ej[keep]
        p1, p2, q1, q2 = a[ei], b[ei], a[ej], b[ej]
        d1, d2 = _orient(q1, q2, p1), _orient(q1, q2, p2)
        d3, d4 = _orient(p1, p2, q1), _orient(p1, p2, q2)
        hit = np.flatnonzero((d1 * d2 < 0) & (d3 * d4 < 0))
        if hit.size:
            k = int(hit[0])
            return int(min(ei[k], ej[k])), int(max(ei[k], ej[k]))
    return None


def _orient(a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    """The sign of the turn a -> b -> c for rows of points (cross product z)."""
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def check_polygon(poly: FloatArray, what: str, source: str) -> FloatArray:
    """Validate a polygon: >= 3 finite vertices, non-zero area, no self-intersection.

    Returns it counter-clockwise.  Raises RoomError naming ``source`` and ``what``.
    """
    if poly.ndim != 2 or poly.shape[1] != 2 or poly.shape[0] < 3:
        raise RoomError(f"{what} needs at least 3 [x, y] vertices", path=source)
    if not np.all(np.isfinite(poly)):
        raise RoomError(f"{what} has a non-finite coordinate", path=source)
    crossing = _crossing_edges(poly)
    if crossing is not None:
        i, j = crossing
        raise RoomError(f"{what} intersects itself (edges {i} and {j})", path=source)
    area = polygon_area(poly)
    if abs(area) < 1e-9:
        raise RoomError(f"{what} has zero area", path=source)
    return poly if area > 0 else poly[::-1].copy()


@dataclass(frozen=True, eq=False)
class FloorPlan:
    """A room: walls, obstacles and walkable area as polygons in metres (frame ``map``)."""

    name: str
    walls: FloatArray
    obstacles: tuple[FloatArray, ...] = ()
    area: FloatArray | None = None
    description: str = ""
    _segments: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        segs = [polygon_edges(self.walls)] + [polygon_edges(o) for o in self.obstacles]
        object.__setattr__(self, "_segments", np.vstack(segs))

    @property
    def segments(self) -> FloatArray:
        """Every wall and obstacle edge (M, 4): what the laser sees."""
        return self._segments

    @property
    def walk_area(self) -> FloatArray:
        """The polygon a walker must stay inside."""
        return self.walls if self.area is None else self.area

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the walls."""
        lo, hi = self.walls.min(axis=0), self.walls.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    @property
    def center(self) -> FloatArray:
        """The area-weighted centroid of the walkable area."""
        return polygon_centroid(self.walk_area)

    def contains(self, points_xy: ArrayLike) -> NDArray[np.bool_]:
        """True for points inside the walkable area and outside every obstacle."""
        p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        inside = points_in_polygon(p, self.walk_area)
        for obs in self.obstacles:
            inside &= ~points_in_polygon(p, obs)
        return inside

    def boundary_segments(self) -> FloatArray:
        """Edges of the walkable area and of the obstacles: what a walker must keep off."""
        segs = [polygon_edges(self.walk_area)] + [polygon_edges(o) for o in self.obstacles]
        return np.vstack(segs)

    def distance_to_boundary(self, points_xy: ArrayLike) -> FloatArray:
        """Distance (m) from each point to the nearest edge of the walkable area or obstacle."""
        return point_segment_distances(np.asarray(points_xy, dtype=float), self.boundary_segments())
