"""Point-to-line ICP: a polish after the dissertation's point-to-point match (ours).

Point-to-point ICP pairs each point with the nearest *sampled* point of the other
scan.  Along a wall sampled every few centimetres that pairing pulls the estimate
towards zero motion along the wall, which shows as a per-step error of the order of
the sampling step (1-2 cm with the UTM-30LX on far walls, more on 1-degree CARMEN
scans).  Measuring the distance to the target's local line instead removes that
bias (Censi, "An ICP variant using a point-to-line metric", ICRA 2008):

    once: the target's normals n_j by PCA of each point's k nearest neighbours
    repeat until the update is negligible:
        move the source by the estimate; reject points outside the target's view
        pair each with its nearest target point q_j; gate the pairs by distance
        solve min sum (n_j . (R(dtheta) p + dt - q_j))^2, linearised in dtheta
        compose the update onto the estimate

Same inputs, gates and MatchResult as ``icp.icp_point_to_point``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from freewalk.core.types import FloatArray
from freewalk.geometry.se2 import se2_apply, se2_compose
from freewalk.mapping.downsample import downsample_every, effective_step
from freewalk.mapping.icp import IcpConfig, MatchResult, _failed, _finite
from freewalk.mapping.outliers import in_viewing_range, viewing_range_rad


def target_normals(tree: cKDTree, k: int = 5) -> tuple[FloatArray, FloatArray]:
    """(unit normals (N, 2), planarity in [0, 1]) of the tree's points by local PCA."""
    pts = np.asarray(tree.data, dtype=float)
    k = min(k, len(pts))
    _, idx = tree.query(pts, k=k)
    nb = pts[np.asarray(idx).reshape(len(pts), k)]
    c = nb - nb.mean(axis=1, keepdims=True)
    cxx = (c[:, :, 0] ** 2).sum(axis=1)
    cyy = (c[:, :, 1] ** 2).sum(axis=1)
    cxy = (c[:, :, 0] * c[:, :, 1]).sum(axis=1)
    # the 2x2 covariance's major axis in closed form; the normal is perpendicular to it
    phi = 0.5 * np.arctan2(2.0 * cxy, cxx - cyy)
    normals = np.column_stack([-np.sin(phi), np.cos(phi)])
    spread = np.sqrt((cxx - cyy) ** 2 + 4.0 * cxy**2)
    lam_max, lam_min = 0.5 * (cxx + cyy + spread), 0.5 * (cxx + cyy - spread)
    planarity = 1.0 - lam_min / np.maximum(lam_max, 1e-12)
    return normals, planarity


def scan_normals(points_xy: ArrayLike, half_window: int = 2, max_gap_m: float = 0.3) -> FloatArray:
    """Normals of an ordered scan from the PCA of its +-half_window neighbours in beam order.

    Cheaper than ``target_normals`` (no neighbour search); neighbours across a gap wider
    than ``max_gap_m`` (a depth jump) are left out of the window.
    """
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    n = len(p)
    if n < 3:
        return np.tile([1.0, 0.0], (n, 1))
    offsets = [o for o in range(-half_window, half_window + 1)]
    idx = np.clip(np.arange(n)[:, None] + np.asarray(offsets)[None, :], 0, n - 1)
    nb = p[idx]  # (n, w, 2)
    ok = np.linalg.norm(nb - p[:, None, :], axis=2) <= max_gap_m * np.abs(np.asarray(offsets))[
        None, :
    ].clip(1)
    w = ok.astype(float)
    cnt = np.maximum(w.sum(axis=1, keepdims=True), 1.0)
    mean = (nb * w[:, :, None]).sum(axis=1) / cnt
    c = (nb - mean[:, None, :]) * w[:, :, None]
    cxx = (c[:, :, 0] ** 2).sum(axis=1)
    cyy = (c[:, :, 1] ** 2).sum(axis=1)
    cxy = (c[:, :, 0] * c[:, :, 1]).sum(axis=1)
    phi = 0.5 * np.arctan2(2.0 * cxy, cxx - cyy)
    return np.column_stack([-np.sin(phi), np.cos(phi)])


def _solve_observable(A: FloatArray, b: FloatArray, ratio: float) -> FloatArray | None:
    """Least squares restricted to the well-observed eigen-directions of A^T A."""
    H = A.T @ A
    g = A.T @ b
    vals, vecs = np.linalg.eigh(H)
    if not np.all(np.isfinite(vals)) or vals[-1] <= 0:
        return None
    keep = vals > max(ratio, 1e-12) * vals[-1]
    return np.asarray(vecs[:, keep] @ ((vecs[:, keep].T @ g) / vals[keep]), dtype=float)


def icp_point_to_line(
    source_xy: ArrayLike,
    target_xy: ArrayLike,
    T_init: ArrayLike,
    config: IcpConfig | None = None,
    tree: cKDTree | None = None,
    target_view_rad: tuple[float, float] | None = None,
    normals: FloatArray | None = None,
    degeneracy_ratio: float = 0.0,
) -> MatchResult:
    """Match source with target by the point-to-line metric, from T_init (T_target_source).

    ``degeneracy_ratio`` > 0 keeps the estimate unchanged along directions the geometry
    does not observe (eigenvalues of A^T A below this share of the largest; e.g. along a
    corridor whose ends are out of range); 0 solves plain least squares.
    """
    cfg = config if config is not None else IcpConfig()
    T = np.asarray(T_init, dtype=float).reshape(3).copy()
    src = _finite(source_xy)
    tgt = np.asarray(tree.data, dtype=float) if tree is not None else _finite(target_xy)
    if len(src) < cfg.min_points or len(tgt) < max(cfg.min_points, 3):
        return _failed(
            T, f"too few valid points (source {len(src)}, target {len(tgt)}, need {cfg.min_points})"
        )
    tree = tree if tree is not None else cKDTree(tgt)
    # down-sample the source as the point-to-point match does (III.E)
    src = downsample_every(
        src, effective_step(len(src), cfg.downsample_step, cfg.min_downsampled_points)
    )
    n_t = normals if normals is not None else target_normals(tree)[0]
    view = target_view_rad if target_view_rad is not None else viewing_range_rad(tgt)
    res_sq, n_pairs, mean_d, frac, dtheta = np.inf, 0, np.inf, 0.0, 0.0
    converged = False
    it = 0
    for it in range(1, cfg.max_iterations + 1):
        # move the source, reject points outside the target's view, pair them
        moved = se2_apply(T, src)
        if cfg.reject_outside_view:
            moved = moved[in_viewing_range(moved, view, cfg.view_margin_rad)]
        if len(moved) < cfg.min_pairs:
            return _failed(T, f"only {len(moved)} source points inside the target's view", it)
        d, idx = tree.query(moved, k=1)
        gate = min(
            cfg.max_pair_distance_m, max(cfg.trim_floor_m, cfg.trim_factor * float(np.median(d)))
        )
        keep = d <= gate
        n_pairs = int(keep.sum())
        if n_pairs < cfg.min_pairs:
            return _failed(T, f"only {n_pairs} pairs within {gate:.2f} m", it)
        p, q, n = moved[keep], tgt[idx[keep]], n_t[idx[keep]]
        # linearised point-to-line least squares in (dx, dy, dtheta)
        perp = np.column_stack([-p[:, 1], p[:, 0]])
        A = np.column_stack([n[:, 0], n[:, 1], (n * perp).sum(axis=1)])
        b = -(n * (p - q)).sum(axis=1)
        x = _solve_observable(A, b, degeneracy_ratio)
        if x is None:
            return _failed(T, "degenerate point-to-line system", it)
        dT = np.array([x[0], x[1], x[2]])
        T = se2_compose(dT, T)
        dtheta = float(dT[2]) if abs(dT[2]) > 1e-12 else dtheta
        r = (n * (se2_apply(dT, p) - q)).sum(axis=1)
        res_sq = float(np.mean(r**2))
        mean_d = float(np.mean(np.abs(r)))
        frac = n_pairs / len(moved)
        # stop when the update is negligible
        if (
            float(np.hypot(dT[0], dT[1])) <= cfg.step_tolerance_m
            and abs(float(dT[2])) <= cfg.step_tolerance_rad
        ):
            converged = True
            break
    return MatchResult(
        T_target_source=T,
        rmse_m=float(np.sqrt(res_sq)),
        n_pairs=n_pairs,
        iterations=it,
        converged=converged,
        ok=True,
        mean_distance_m=mean_d,
        inlier_fraction=float(frac),
        last_rotation_step_rad=dtheta,
    )
