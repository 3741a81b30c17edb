"""A point map prepared for matching: voxel-thinned points, their local lines, a K-D tree.

The graph SLAM's front end matches each scan against the points of its last keyframes,
and the loop closure a keyframe's points against an older submap.  Both need the same
thing: the points thinned to one per ``voxel_m`` cell (the mean of the cell, so a wall
sampled densely near the sensor does not outweigh a far one), and for every point the
normal of its neighbourhood by PCA and whether that neighbourhood is a line (planarity
above ``line_planarity``).  Points on lines are matched point-to-line (Censi 2008; the
dissertation's line matching, III-G.1, on the map's own local lines), the others
point-to-point (III-B): the match picks the metric per point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from freewalk.core.types import BoolArray, FloatArray
from freewalk.mapping.plicp import target_normals


def voxel_filter(points_xy: ArrayLike, voxel_m: float) -> FloatArray:
    """One point per voxel_m cell: the mean of the cell's points (order: by cell)."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) == 0 or voxel_m <= 0:
        return p
    cells = np.floor(p / voxel_m).astype(np.int64)
    keys = cells[:, 0] * 4_000_037 + cells[:, 1]
    _, inv = np.unique(keys, return_inverse=True)
    n = np.bincount(inv).astype(float)
    return np.column_stack([np.bincount(inv, p[:, 0]) / n, np.bincount(inv, p[:, 1]) / n])


@dataclass(frozen=True, eq=False)
class PointMap:
    """Points (N, 2) in one frame, unit normals (N, 2), a line-likeness mask, their tree."""

    points: FloatArray
    normals: FloatArray
    linear: BoolArray
    tree: cKDTree

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @classmethod
    def build(
        cls,
        points_xy: ArrayLike,
        voxel_m: float = 0.05,
        k: int = 7,
        line_planarity: float = 0.97,
    ) -> PointMap:
        """Thin the points and find their local lines (PCA of the k nearest neighbours)."""
        pts = voxel_filter(points_xy, voxel_m)
        tree = cKDTree(pts if len(pts) else np.zeros((0, 2)))
        if len(pts) < 3:
            return cls(pts, np.tile([1.0, 0.0], (len(pts), 1)), np.zeros(len(pts), bool), tree)
        normals, planarity = target_normals(tree, k)
        return cls(pts, normals, planarity >= line_planarity, tree)
