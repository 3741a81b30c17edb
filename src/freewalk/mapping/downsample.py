"""Down-sampling the old scan before the correspondence search (Ch. III.E, Table 1).

The dissertation keeps every 20th point of the old scan in each ICP iteration
(Table 1: 10.7 s -> 1.13 s per cycle).  ``effective_step`` adds one choice of
ours: the step is lowered so that at least ``min_points`` remain, so the same
setting serves 1081-beam and 180-beam scans.  ``voxel_downsample`` thins a map.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray


def effective_step(n_points: int, step: int, min_points: int) -> int:
    """The largest step <= ``step`` that keeps at least ``min_points`` of ``n_points``."""
    if step <= 1 or n_points <= min_points:
        return 1
    return max(1, min(step, n_points // max(min_points, 1)))


def downsample_every(points_xy: ArrayLike, step: int, offset: int = 0) -> FloatArray:
    """Every ``step``-th point, starting at ``offset``."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    return p[offset % max(step, 1) :: max(step, 1)]


def voxel_downsample(points_xy: ArrayLike, voxel_m: float) -> FloatArray:
    """One point (the first seen) per square voxel of side ``voxel_m``."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    if voxel_m <= 0 or len(p) == 0:
        return p
    keys = np.floor(p / voxel_m).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return p[np.sort(first)]
