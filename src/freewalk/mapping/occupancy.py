"""An occupancy grid from scans at known poses (the map a navigation stack opens).

Every beam of every scan given (the graph SLAM's keyframes, at their optimised poses)
votes along its ray: the cells it crossed were free, the cell of its return occupied.
Rays are sampled every half cell up to ``max_range_m`` (a beam with no return clears
its ray up to ``free_range_m``).  A cell's occupancy is hits / (hits + misses), written
as 0..100 like nav_msgs/OccupancyGrid, -1 where no ray passed.  The grid's cell (0, 0)
is its lower-left corner at ``origin_xy`` (ROS map_server's convention: row 0 of the
image is the top).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.errors import InputError
from freewalk.geometry.se2 import se2_apply

INT8 = np.int8


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """Occupancy 0..100 (-1 unknown) per cell, rows along y, columns along x."""

    occupancy: np.ndarray  # (ny, nx) int8
    resolution_m: float
    origin_xy: FloatArray  # the lower-left corner of cell (0, 0) in the map frame

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.occupancy.shape[0]), int(self.occupancy.shape[1]))


def occupancy_grid(
    scans: Sequence[LaserScan],
    poses: FloatArray,
    resolution_m: float = 0.05,
    max_range_m: float = 25.0,
    free_range_m: float = 5.0,
    beam_step: int = 1,
    margin_m: float = 1.0,
) -> OccupancyGrid:
    """Vote every beam of the scans at poses T_map_laser into a grid."""
    P = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(scans) == 0 or len(scans) != len(P):
        raise InputError(f"an occupancy grid needs scans and poses alike ({len(scans)}, {len(P)})")
    hits_xy, rays = [], []
    for scan, T in zip(scans, P, strict=True):
        a = scan.angles_rad()[::beam_step]
        r = scan.ranges_m[::beam_step]
        with np.errstate(invalid="ignore"):
            hit = (
                np.isfinite(r) & (r >= scan.range_min_m) & (r <= min(scan.range_max_m, max_range_m))
            )
            open_ = (~np.isfinite(r) & (r > 0)) | (np.isfinite(r) & (r > max_range_m))
        reach = np.where(hit, r, np.where(open_, free_range_m, 0.0))
        ends = np.column_stack([reach * np.cos(a), reach * np.sin(a)])
        hits_xy.append(se2_apply(T, ends[hit]))
        rays.append((T, ends[reach > 0]))
    allp = np.vstack([*hits_xy, P[:, :2], *[se2_apply(T, e) for T, e in rays]])
    lo = allp.min(axis=0) - margin_m
    hi = allp.max(axis=0) + margin_m
    nx, ny = (np.ceil((hi - lo) / resolution_m).astype(int) + 1).tolist()
    hits = np.zeros(nx * ny)
    miss = np.zeros(nx * ny)

    def flat(xy: FloatArray) -> np.ndarray:
        ij = np.floor((xy - lo) / resolution_m).astype(np.int64)
        ij[:, 0] = np.clip(ij[:, 0], 0, nx - 1)
        ij[:, 1] = np.clip(ij[:, 1], 0, ny - 1)
        return np.asarray(ij[:, 1] * nx + ij[:, 0])

    for (T, ends), hxy in zip(rays, hits_xy, strict=True):
        # the free cells along each ray: samples every half cell, short of the end
        length = np.hypot(ends[:, 0], ends[:, 1])
        n = np.maximum((length / (0.5 * resolution_m)).astype(int), 1)
        k = np.repeat(np.arange(len(ends)), n)
        frac = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
        pts = ends[k] * frac[:, None]
        keep = frac * length[k] < length[k] - resolution_m
        free = np.unique(flat(se2_apply(T, pts[keep])))
        np.add.at(miss, free, 1.0)
        np.add.at(hits, flat(hxy), 1.0)
    seen = hits + miss
    occ = np.full(nx * ny, -1, dtype=INT8)
    m = seen > 0
    occ[m] = np.round(100.0 * hits[m] / seen[m]).astype(INT8)
    return OccupancyGrid(occ.reshape(ny, nx), resolution_m, lo.astype(float))
