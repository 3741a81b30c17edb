"""Closest-point correspondences for ICP (Ch. III.E): K-D tree and brute force.

The dissertation builds a K-D tree (Maneewongvatana and Mount, its ref. [58]) over
the newly acquired scan once per cycle, O(N log N), and queries it with every
(down-sampled) point of the old scan, O(M log N) per ICP iteration, instead of
the brute-force O(MN) search.  Both are kept: the brute force reproduces Table 1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from freewalk.core.types import FloatArray

IntArray = NDArray[np.intp]


def build_tree(target_xy: ArrayLike) -> cKDTree:
    """The K-D tree over the target (new) scan, built once per cycle."""
    return cKDTree(np.asarray(target_xy, dtype=float).reshape(-1, 2))


def nearest_kdtree(tree: cKDTree, query_xy: ArrayLike) -> tuple[FloatArray, IntArray]:
    """Distance to and index of each query point's nearest target point, O(M log N)."""
    d, idx = tree.query(np.asarray(query_xy, dtype=float).reshape(-1, 2), k=1)
    return np.asarray(d, dtype=float), np.asarray(idx, dtype=np.intp)


def nearest_brute_force(
    target_xy: ArrayLike, query_xy: ArrayLike, chunk: int = 256
) -> tuple[FloatArray, IntArray]:
    """The same by comparing every squared distance, O(MN) (the Table 1 baseline)."""
    t = np.asarray(target_xy, dtype=float).reshape(-1, 2)
    q = np.asarray(query_xy, dtype=float).reshape(-1, 2)
    dist = np.empty(len(q))
    idx = np.empty(len(q), dtype=np.intp)
    for start in range(0, len(q), chunk):
        block = q[start : start + chunk]
        d2 = ((block[:, None, :] - t[None, :, :]) ** 2).sum(axis=2)
        j = np.argmin(d2, axis=1)
        idx[start : start + chunk] = j
        dist[start : start + chunk] = np.sqrt(d2[np.arange(len(block)), j])
    return dist, idx
