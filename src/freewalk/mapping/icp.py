"""Point-to-point ICP as in the dissertation, Ch. III.B-E (Besl and McKay, its ref. [51]).

To match scan A (source, e.g. the old scan or map) with scan B (target, the new scan):

    repeat until the mean squared pair distance improves by <= the threshold:
        down-sample A                                        (III.E, Table 1)
        move A by the current estimate
        reject A's points outside B's angular viewing range  (III.C)
        pair each remaining point with its closest B point   (III.B; K-D tree, III.E)
        drop pairs farther than the distance gate            (ours, see IcpConfig)
        solve the best rotation + translation (Horn)         (eq. 3.1-3.9)
        compose it onto the estimate

The result T_target_source maps source points into the target frame.  A match with
too few valid points or pairs is reported as ``ok=False`` with the reason, never as
a silently wrong pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.geometry.se2 import se2_apply, se2_compose
from freewalk.mapping.correspondence import nearest_brute_force, nearest_kdtree
from freewalk.mapping.downsample import downsample_every, effective_step
from freewalk.mapping.horn import horn_align
from freewalk.mapping.outliers import in_viewing_range, viewing_range_rad


@dataclass(frozen=True)
class IcpConfig:
    """ICP settings; defaults are the dissertation's where it gives one.

    max_iterations: a cap on iterations (the dissertation's runs took 10-20).
    mse_improvement_m2: stop when the mean squared pair distance improves by at most
        this (Table 1: 0.000025; the Fig. 25/29 runs used 0.001).
    downsample_step: keep every n-th source point per iteration (Table 1: 20).
    min_downsampled_points: ours: lower the step so at least this many points remain
        (a 180-beam CARMEN scan is not thinned, a 1081-beam scan uses every 5th point).
    correspondence: "kdtree" (III.E) or "brute" (the O(MN) Table 1 baseline).
    reject_outside_view: the angular-viewing-range outlier rejection (III.C).
    view_margin_rad: widen the viewing range by this on each side (ours; 0 = the rule).
    max_pair_distance_m: ours: pairs farther apart never count (the dissertation's
        limit for consecutive scans is 10 m, but real rooms need a tighter gate).
    trim_factor, trim_floor_m: ours: pairs farther than max(floor, factor * median pair
        distance) are dropped (Rusinkiewicz-Levoy style distance rejection, ref. [55]).
    min_points, min_pairs: below these the match is reported as failed.
    step_tolerance_m, step_tolerance_rad: ours: convergence also needs the last update to
        be this small.  With range noise of a few cm the MSE of a near-aligned pair
        improves by less than the Table 1 threshold per iteration, so that test alone
        stops at the initial guess; a motion prior makes that the usual case.
    """

    max_iterations: int = 50
    mse_improvement_m2: float = 0.000025
    downsample_step: int = 20
    min_downsampled_points: int = 200
    correspondence: str = "kdtree"
    reject_outside_view: bool = True
    view_margin_rad: float = 0.0
    max_pair_distance_m: float = 1.0
    trim_factor: float = 3.0
    trim_floor_m: float = 0.05
    min_points: int = 20
    min_pairs: int = 10
    step_tolerance_m: float = 1e-4
    step_tolerance_rad: float = 1e-4

    def __post_init__(self) -> None:
        if self.correspondence not in ("kdtree", "brute"):
            raise ConfigError(
                f"IcpConfig.correspondence must be 'kdtree' or 'brute', not {self.correspondence!r}"
            )
        if self.max_iterations < 1 or self.downsample_step < 1:
            raise ConfigError("IcpConfig.max_iterations and downsample_step must be >= 1")
        if self.max_pair_distance_m <= 0 or self.min_pairs < 3:
            raise ConfigError("IcpConfig.max_pair_distance_m must be > 0 and min_pairs >= 3")


@dataclass(frozen=True)
class MatchResult:
    """The outcome of one scan match.

    T_target_source maps source points into the target frame.  ``ok`` is False (with
    ``reason``) when the match could not be made; the pose is then the initial guess.
    """

    T_target_source: FloatArray
    rmse_m: float
    n_pairs: int
    iterations: int
    converged: bool
    ok: bool
    reason: str = ""
    mean_distance_m: float = float("inf")
    inlier_fraction: float = 0.0
    last_rotation_step_rad: float = 0.0


def _finite(points: ArrayLike) -> FloatArray:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return p[np.all(np.isfinite(p), axis=1)]


def _failed(T: FloatArray, reason: str, iterations: int = 0) -> MatchResult:
    return MatchResult(
        T_target_source=np.asarray(T, dtype=float).copy(),
        rmse_m=float("inf"),
        n_pairs=0,
        iterations=iterations,
        converged=False,
        ok=False,
        reason=reason,
    )


def icp_point_to_point(
    source_xy: ArrayLike,
    target_xy: ArrayLike,
    T_init: ArrayLike,
    config: IcpConfig = IcpConfig(),
    tree: cKDTree | None = None,
    target_view_rad: tuple[float, float] | None = None,
) -> MatchResult:
    """Match source with target starting from T_init (T_target_source, [x, y, yaw]).

    ``tree`` is a prebuilt cKDTree over the (finite) target points, reused across calls;
    ``target_view_rad`` the target scan's angular viewing range (default: the bearing
    span of the target points).  Non-finite points are ignored.
    """
    T = np.asarray(T_init, dtype=float).reshape(3).copy()
    src = _finite(source_xy)
    tgt = np.asarray(tree.data, dtype=float) if tree is not None else _finite(target_xy)
    if len(src) < config.min_points or len(tgt) < config.min_points:
        return _failed(
            T,
            f"too few valid points (source {len(src)}, target {len(tgt)}, "
            f"need {config.min_points})",
        )
    if config.correspondence == "kdtree" and tree is None:
        tree = cKDTree(tgt)
    view = target_view_rad if target_view_rad is not None else viewing_range_rad(tgt)
    # down-sample the source once per match (III.E)
    sub = downsample_every(
        src, effective_step(len(src), config.downsample_step, config.min_downsampled_points)
    )
    prev_mse = np.inf
    converged = False
    mse, n_pairs, mean_d, inlier_frac, dtheta = np.inf, 0, np.inf, 0.0, 0.0
    iterations = 0
    for iterations in range(1, config.max_iterations + 1):
        # move the source by the current estimate
        moved = se2_apply(T, sub)
        # reject the points outside the target's viewing range (III.C)
        if config.reject_outside_view:
            moved = moved[in_viewing_range(moved, view, config.view_margin_rad)]
        if len(moved) < config.min_pairs:
            return _failed(
                T, f"only {len(moved)} source points inside the target's view", iterations
            )
        # closest-point correspondences (III.B, III.E)
        if tree is not None:
            d, idx = nearest_kdtree(tree, moved)
        else:
            d, idx = nearest_brute_force(tgt, moved)
        # distance gate: a fixed cap and a multiple of the median (ours)
        gate = min(
            config.max_pair_distance_m,
            max(config.trim_floor_m, config.trim_factor * float(np.median(d))),
        )
        keep = d <= gate
        n_pairs = int(keep.sum())
        if n_pairs < config.min_pairs:
            return _failed(T, f"only {n_pairs} pairs within {gate:.2f} m", iterations)
        # the best rigid motion for these pairs (eq. 3.1-3.9), composed onto the estimate
        dT = horn_align(moved[keep], tgt[idx[keep]])
        T = se2_compose(dT, T)
        dtheta = float(dT[2]) if abs(dT[2]) > 1e-12 else dtheta
        # residuals after the update, for the convergence test and the report
        resid = se2_apply(dT, moved[keep]) - tgt[idx[keep]]
        d_after = np.sqrt((resid**2).sum(axis=1))
        mse = float(np.mean(d_after**2))
        mean_d = float(np.mean(d_after))
        inlier_frac = n_pairs / len(moved)
        # stop when the mean squared distance no longer improves (Table 1 threshold)
        # and the estimate has stopped moving (ours: the MSE alone stops too early)
        small_step = (
            float(np.hypot(dT[0], dT[1])) <= config.step_tolerance_m
            and abs(float(dT[2])) <= config.step_tolerance_rad
        )
        if abs(prev_mse - mse) <= config.mse_improvement_m2 and small_step:
            converged = True
            break
        prev_mse = mse
    return MatchResult(
        T_target_source=T,
        rmse_m=float(np.sqrt(mse)),
        n_pairs=n_pairs,
        iterations=iterations,
        converged=converged,
        ok=True,
        mean_distance_m=mean_d,
        inlier_fraction=float(inlier_frac),
        last_rotation_step_rad=dtheta,
    )
