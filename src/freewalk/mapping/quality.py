"""How well a pose fits a source scan onto a target: the bounded mean residual.

Every source point inside the target's viewing range is paired with its closest
target point; the score is the mean of min(distance, cap).  Unlike the ICP's own
RMSE over its gated pairs, it cannot be made small by discarding most pairs, so it
compares poses from different starts fairly (used by the escape mechanism and the
coarse search).  ``fraction`` is the share of points closer than ``inlier_m``.

With the target's ranges (``FreeSpace``) the score also respects visibility (ours):
a source point that lands where the target scan saw through to a farther wall lies
in observed free space, which no correct pose allows; it counts as the cap.  A point
behind the target's return at its bearing is occluded (the new scan cannot see it)
and is left out.  Points
lying merely near other target points cannot hide a pose that is wrong this way,
which matters when two scans overlap by half (1 m keyframes in a corridor).  The
``ReverseCheck`` does the same the other way: new-scan points in the free space of
the scan the map was last updated from (a corridor end wall seen 1 m too close
betrays a match that slid along the corridor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from freewalk.core.types import BoolArray, FloatArray
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_inverse
from freewalk.mapping.outliers import in_viewing_range


@dataclass(frozen=True)
class FreeSpace:
    """The free space a scan observed: along each beam, closer than its return minus tol."""

    angle_min_rad: float
    angle_increment_rad: float
    ranges_m: FloatArray
    tol_m: float = 0.2
    tol_per_m: float = 0.02

    def __post_init__(self) -> None:
        r = np.asarray(self.ranges_m, dtype=float)
        # the nearest return of each beam and its neighbours (conservative at edges);
        # beams without a finite return are unknown, not free
        r = np.where(np.isfinite(r), r, 0.0)
        pad = np.concatenate([[0.0], r, [0.0]])
        object.__setattr__(self, "_near", np.minimum(np.minimum(pad[:-2], pad[1:-1]), pad[2:]))

    def contains(self, points_xy: ArrayLike) -> BoolArray:
        """Mask of points (in the scan's frame) that lie in the observed free space."""
        return self.classify(points_xy)[0]

    def classify(self, points_xy: ArrayLike) -> tuple[BoolArray, BoolArray]:
        """(in free space, occluded): occluded points lie behind the beam's return."""
        p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        near: FloatArray = self._near  # type: ignore[attr-defined]
        rho = np.hypot(p[:, 0], p[:, 1])
        k = np.rint(
            (np.arctan2(p[:, 1], p[:, 0]) - self.angle_min_rad) / self.angle_increment_rad
        ).astype(np.int64)
        inside = (k >= 0) & (k < len(near))
        limit = np.zeros(len(p))
        limit[inside] = near[k[inside]]
        tol = self.tol_m + self.tol_per_m * limit
        free = inside & (rho < limit - tol)
        hidden = inside & (limit > 0) & (rho > limit + tol)
        return np.asarray(free, dtype=bool), np.asarray(hidden, dtype=bool)


@dataclass(frozen=True)
class FitQuality:
    """bounded_mean_m: source -> target; reverse_free_fraction: the share of target points
    that land in the free space of the scan the source was last seen from; score_m the
    two combined (a reverse violation counts as cap_m), lower is better."""

    bounded_mean_m: float
    fraction: float
    n_points: int
    free_fraction: float = 0.0
    reverse_free_fraction: float = 0.0
    score_m: float = 0.0


@dataclass(frozen=True)
class ReverseCheck:
    """The previous scan's free space and pose, to check the new scan against it."""

    free_space: FreeSpace
    T_source_prev: FloatArray  # the previous sensor's pose in the source (map) frame
    target_xy: FloatArray  # the new scan's points (thinned), in the target frame


def fit_quality(
    source_xy: ArrayLike,
    tree: cKDTree,
    T_target_source: ArrayLike,
    view_rad: tuple[float, float] | None,
    cap_m: float = 0.3,
    inlier_m: float = 0.1,
    free_space: FreeSpace | None = None,
    reverse: ReverseCheck | None = None,
) -> FitQuality:
    """The bounded mean residual of the source moved by T, against the target tree."""
    T = np.asarray(T_target_source, dtype=float)
    moved = se2_apply(T, source_xy)
    if view_rad is not None:
        moved = moved[in_viewing_range(moved, view_rad)]
    if len(moved) == 0:
        return FitQuality(bounded_mean_m=cap_m, fraction=0.0, n_points=0, score_m=2 * cap_m)
    d, _ = tree.query(moved, k=1, distance_upper_bound=cap_m)
    d = np.minimum(np.asarray(d, dtype=float), cap_m)
    free = 0.0
    if free_space is not None:
        # points in observed free space count as the cap; occluded points do not count
        in_free, hidden = free_space.classify(moved)
        d[in_free] = cap_m
        free = float(in_free.mean())
        if np.any(~hidden):
            d = d[~hidden]
    rev = 0.0
    if reverse is not None and len(reverse.target_xy):
        # the new scan's points seen from where the source was last scanned
        T_prev_target = se2_compose(se2_inverse(reverse.T_source_prev), se2_inverse(T))
        rev = float(reverse.free_space.contains(se2_apply(T_prev_target, reverse.target_xy)).mean())
    mean = float(d.mean())
    return FitQuality(
        bounded_mean_m=mean,
        fraction=float(np.mean(d < inlier_m)),
        n_points=len(moved),
        free_fraction=free,
        reverse_free_fraction=rev,
        score_m=mean + cap_m * rev,
    )
