"""Scan-to-map registration: robust Gauss-Newton over point-to-line and point-to-point pairs.

The scan is matched against a :class:`~freewalk.mapping.pointmap.PointMap` from an initial
pose, with an optional prior on the pose (the odometry, or the constant-velocity
prediction) that keeps it where the geometry says nothing (a corridor):

    repeat until the update is negligible:
        move the scan by the estimate; pair each point with its nearest map point
        within a gate (shrinking: gate_factor x the median distance, in [min, max])
        on a line-like map point the residual is the distance to its line
            r = n . (T p - q)                          (point-to-line, Censi 2008)
        elsewhere the two coordinates of T p - q        (point-to-point, III-B)
        weight every residual by Cauchy's kernel 1 / (1 + (r / c)^2)
        solve (J^T W J / s^2 + L_prior) d = -(J^T W r / s^2 + L_prior e_prior)
        compose the update in the laser frame: T <- T * exp(d)

(s: the range noise, ``sigma_m``; L_prior: the prior's information.)  The result says
how many pairs were lines (``line_fraction``) and what share of the scan landed within
``inlier_m`` of the map (``inlier_fraction``), the figure the callers judge a match by.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_relative
from freewalk.mapping.pointmap import PointMap


@dataclass(frozen=True)
class RegisterConfig:
    """Gates, kernel and stopping rule (ours)."""

    max_iterations: int = 20
    max_gate_m: float = 0.5
    min_gate_m: float = 0.1
    gate_factor: float = 3.0
    cauchy_m: float = 0.05
    sigma_m: float = 0.03
    inlier_m: float = 0.1
    tolerance_m: float = 1e-4
    tolerance_rad: float = 1e-4
    min_pairs: int = 15


@dataclass(frozen=True)
class Registration:
    """The matched pose T_map_laser and how well the scan fits the map there."""

    T_map_laser: FloatArray
    ok: bool
    reason: str = ""
    inlier_fraction: float = 0.0
    rmse_m: float = float("inf")
    n_pairs: int = 0
    line_fraction: float = 0.0
    iterations: int = 0


def _median(v: FloatArray) -> float:
    """np.median of a 1-d array by one partition (the matcher's inner loop)."""
    m, h = len(v), len(v) // 2
    if m % 2:
        return float(np.partition(v, h)[h])
    part = np.partition(v, [h - 1, h])
    return 0.5 * float(part[h - 1] + part[h])


def _rows(
    p: FloatArray, q: FloatArray, n: FloatArray, linear: np.ndarray, T: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(J (m, 3), r (m,)): point-to-line rows for linear pairs, two point rows for the rest.

    Filled into one preallocated array (the scan matcher's inner loop: few numpy calls).
    """
    c, s = float(np.cos(T[2])), float(np.sin(T[2]))
    px, py = p[:, 0], p[:, 1]
    # the moved point and d(moved)/d(theta) for the laser-frame update
    rx, ry = c * px - s * py, s * px + c * py
    ex, ey = rx + T[0] - q[:, 0], ry + T[1] - q[:, 1]
    dthx, dthy = -ry, rx
    li = np.flatnonzero(linear)
    pi = np.flatnonzero(~linear)
    nl, npt = len(li), len(pi)
    J = np.empty((nl + 2 * npt, 3))
    r = np.empty(nl + 2 * npt)
    nx, ny = n[li, 0], n[li, 1]
    J[:nl, 0] = nx * c + ny * s
    J[:nl, 1] = -nx * s + ny * c
    J[:nl, 2] = nx * dthx[li] + ny * dthy[li]
    r[:nl] = nx * ex[li] + ny * ey[li]
    a, b = nl, nl + npt
    J[a:b, 0], J[a:b, 1], J[a:b, 2] = c, -s, dthx[pi]
    J[b:, 0], J[b:, 1], J[b:, 2] = s, c, dthy[pi]
    r[a:b], r[b:] = ex[pi], ey[pi]
    return J, r


def register(
    points_xy: ArrayLike,
    pmap: PointMap,
    T_init: ArrayLike,
    config: RegisterConfig | None = None,
    T_prior: ArrayLike | None = None,
    prior_sigma: ArrayLike = (0.1, 0.1, 0.05),
) -> Registration:
    """Match the scan (laser frame) with the map from T_init; T_prior adds a pose prior."""
    cfg = config if config is not None else RegisterConfig()
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    T = np.asarray(T_init, dtype=float).reshape(3).copy()
    if len(p) < cfg.min_pairs or len(pmap) < cfg.min_pairs:
        return Registration(T, False, f"too few points (scan {len(p)}, map {len(pmap)})")
    L = None
    if T_prior is not None:
        L = np.diag(1.0 / np.asarray(prior_sigma, dtype=float) ** 2)
        Tp = np.asarray(T_prior, dtype=float).reshape(3)
    gate = cfg.max_gate_m
    it = 0
    for it in range(1, cfg.max_iterations + 1):
        # move the scan, pair each point with its nearest map point within the gate
        d, idx = pmap.tree.query(se2_apply(T, p), k=1, distance_upper_bound=gate)
        keep = np.isfinite(d)
        if int(keep.sum()) < cfg.min_pairs:
            return Registration(
                T, False, f"only {int(keep.sum())} pairs within {gate:.2f} m", iterations=it
            )
        j = idx[keep]
        J, r = _rows(p[keep], pmap.points[j], pmap.normals[j], pmap.linear[j], T)
        # Cauchy weights; the prior in the same (laser-frame) coordinates
        w = 1.0 / (1.0 + (r / cfg.cauchy_m) ** 2) / cfg.sigma_m**2
        H = (J * w[:, None]).T @ J
        g = (J * w[:, None]).T @ r
        if L is not None:
            e = se2_relative(Tp, T)
            H, g = H + L, g + L @ e
        try:
            step = -np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            return Registration(T, False, "singular normal equations", iterations=it)
        T = se2_compose(T, step)
        gate = min(cfg.max_gate_m, max(cfg.min_gate_m, cfg.gate_factor * _median(d[keep])))
        if np.hypot(step[0], step[1]) < cfg.tolerance_m and abs(step[2]) < cfg.tolerance_rad:
            break
    # how well the scan fits the map at the result
    d, idx = pmap.tree.query(se2_apply(T, p), k=1, distance_upper_bound=cfg.inlier_m)
    inl = np.isfinite(d)
    lin = pmap.linear[idx[inl]] if inl.any() else np.zeros(0, bool)
    return Registration(
        T_map_laser=T,
        ok=True,
        inlier_fraction=float(inl.mean()),
        rmse_m=float(np.sqrt(np.mean(d[inl] ** 2))) if inl.any() else float("inf"),
        n_pairs=int(inl.sum()),
        line_fraction=float(lin.mean()) if len(lin) else 0.0,
        iterations=it,
    )
