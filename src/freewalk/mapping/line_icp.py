"""ICP of a line map against a point scan (dissertation Ch. III-G.1, Fig. 38, Table 2).

The dissertation matches the end points of the line map's segments with the new
scan's points by point-to-point ICP.  Here every scan point is paired with the
closest point *on* its nearest map segment and the pose minimises the sum of
squared point-to-line distances (the error the segment really defines; with
point-to-point on the end points alone a long wall contributes only two points).
One Gauss-Newton step per iteration, linearised at the current pose:

    e_i = n_i . (R(theta) s_i + t - q_i)          q_i: closest point on the segment
    de_i/d(t, theta) = [n_x, n_y, n . J R s_i]    J = [[0, -1], [1, 0]]

Correspondences come from a K-D tree over points sampled every
``sample_spacing_m`` along the segments (the nearest sample names the segment;
the exact projection is then computed).  Where the projection falls beyond a
segment's end the pair goes to the extended line when within ``extend_m`` of
the end, else to the end point.  Choice: ``extend_m`` defaults to the largest gate
(1 m), since a map segment often ends only where a view ended (range, occlusion),
and pulling points towards such an end slides the pose along the wall (found in
the ballroom, where the side walls end at the 30 m range); a value below the
gate restores the end-point pull at real corners.  Outliers: a distance gate that shrinks with the
residual, and Cauchy weights.  A weak prior on the initial guess (0.1 m, 0.1 rad
against 2 cm residuals: 1/25 of one point's weight next to hundreds of points)
keeps the pose at the guess along a direction the map does not constrain (a
corridor, or the ballroom's long walls when no end wall is in range) instead of
letting it slide on noise; where the map constrains the pose its pull is
negligible (0.3 mm for a 0.7 m error of the guess).  And when fewer than
``min_direction_weight`` points face a translation direction at all, the step
along it is dropped (degeneracy-aware ICP, after Zhang, Kaess and Singh, ICRA
2016): a handful of points at the edge of the view otherwise give a biased
"measurement" there, which the constant-velocity prior then turns into a runaway.
Stops when the step is below ``tolerance`` (Gauss-Newton converges
quadratically, so this replaces the dissertation's threshold of 0.000025 m^2 on the
improvement of the mean squared distance, Table 2, which stops a millimetre early).

The local-minimum escape (Ch. III-H) is :func:`match_with_escape`: when the match
looks trapped (few inliers or a large mean distance) the scan is rotated by a
given amount in the direction of the last ICP rotation step and ICP restarts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.geometry.angles import wrap_angle
from freewalk.mapping.escape import LINE_ESCAPE, EscapeConfig, escape_local_minimum
from freewalk.mapping.icp import MatchResult
from freewalk.mapping.linemap import sample_segments


@dataclass(frozen=True)
class LineIcpConfig:
    """Line-to-point ICP parameters (chosen values; the dissertation gives only the threshold)."""

    max_iterations: int = 30
    max_distance_m: float = 1.0  # initial correspondence gate
    min_distance_m: float = 0.15  # the gate never shrinks below this
    gate_sigmas: float = 4.0  # gate = gate_sigmas * robust residual of the last iteration
    cauchy_m: float = 0.05  # Cauchy weight scale
    tolerance: float = 1e-4  # stop when |dt| (m) and |dtheta| (rad) are below this
    max_points: int = 400  # down-sample the scan to about this many points
    sample_spacing_m: float = 0.05  # samples along the segments for the K-D tree
    extend_m: float = 1.0  # points this far beyond a segment's end pair with its line
    damping: float = 1e-6  # Levenberg damping (relative to the trace)
    prior_sigma_m: float = 0.1  # a weak prior on the initial guess: it holds the pose
    prior_sigma_rad: float = 0.1  # only along directions the map does not constrain
    residual_sigma_m: float = 0.02  # the point-to-line residual the weights are relative to
    min_direction_weight: float = 10.0  # a translation direction fewer points face is kept
    min_pairs: int = 20  # fewer inlier pairs: a failed match
    max_rmse_m: float = 0.10  # larger final RMS point-to-line distance: not ok
    min_inlier_fraction: float = 0.5  # fewer of the scan's points paired: not ok

    def __post_init__(self) -> None:
        if self.max_iterations < 1 or self.min_pairs < 3 or self.max_points < 3:
            raise ConfigError(
                "LineIcpConfig: max_iterations >= 1, min_pairs >= 3, max_points >= 3 are required"
            )
        if not 0 < self.min_distance_m <= self.max_distance_m or self.sample_spacing_m <= 0:
            raise ConfigError(
                "LineIcpConfig: need 0 < min_distance_m <= max_distance_m and sample_spacing_m > 0"
            )


class SegmentIndex:
    """A line map prepared for correspondence search: a K-D tree over segment samples."""

    def __init__(self, segments: ArrayLike, sample_spacing_m: float = 0.05) -> None:
        seg = np.asarray(segments, dtype=float).reshape(-1, 4)
        self.segments = seg
        d = seg[:, 2:] - seg[:, :2]
        self.length = np.hypot(d[:, 0], d[:, 1])
        self.unit = d / np.maximum(self.length, 1e-12)[:, None]
        samples, self.sample_segment = sample_segments(seg, sample_spacing_m)
        self.tree = cKDTree(samples) if len(samples) else None

    def __len__(self) -> int:
        return int(self.segments.shape[0])

    def closest(
        self, points: FloatArray, extend_m: float = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Closest point on the nearest segment, the unit normal of the pair, the distance.

        A point beyond a segment's end by at most ``extend_m`` is paired with the
        line (point-to-line: the end of a segment is often only where the view
        ended, not a corner); farther beyond, with the end point (point-to-point).
        """
        assert self.tree is not None
        _, k = self.tree.query(points, k=2)  # two samples: near a corner they differ
        js = self.sample_segment[np.asarray(k).reshape(len(points), -1)]
        best = None
        for c in range(js.shape[1]):
            j = js[:, c]
            a, u, length = self.segments[j, :2], self.unit[j], self.length[j]
            along = np.einsum("ij,ij->i", points - a, u)
            clipped = np.clip(along, 0.0, length)
            q = a + clipped[:, None] * u
            off = points - q
            dist = np.hypot(off[:, 0], off[:, 1])
            if best is None:
                best = [a, u, along, clipped, q, off, dist]
            else:
                closer = dist < best[6]
                for b, v in zip(best, (a, u, along, clipped, q, off, dist), strict=True):
                    b[closer] = v[closer]
        assert best is not None
        a, u, along, clipped, q, off, dist = best
        normal = np.column_stack([-u[:, 1], u[:, 0]])
        beyond = np.abs(along - clipped)
        on_line = (beyond > 0) & (beyond <= extend_m)
        if on_line.any():  # just beyond an end: the line, extended
            q[on_line] = a[on_line] + along[on_line, None] * u[on_line]
            dist[on_line] = np.abs(
                np.einsum("ij,ij->i", points[on_line] - a[on_line], normal[on_line])
            )
        at_end = (beyond > extend_m) & (dist > 1e-9)  # far beyond an end: point-to-point
        normal[at_end] = off[at_end] / dist[at_end, None]
        return q, normal, dist


def _keep_unobserved(delta_t: FloatArray, facing: FloatArray, min_weight: float) -> FloatArray:
    """Drop the part of the translation step along a direction the map hardly constrains.

    The direction is the eigenvector of sum(n n^T) over the paired points (unweighted,
    so that a large first error does not hide the information) with the smaller
    eigenvalue; when that is below ``min_weight`` (fewer than that many points face
    it) the pose keeps its guess along it.
    """
    vals, vecs = np.linalg.eigh(facing)
    if vals[0] >= min_weight:
        return delta_t
    v = vecs[:, 0]
    return np.asarray(delta_t - (delta_t @ v) * v, dtype=float)


def _downsample(points: FloatArray, max_points: int) -> FloatArray:
    step = max(1, int(np.ceil(points.shape[0] / max_points)))
    return points[::step]


def _failed(T: FloatArray, reason: str, iterations: int = 0) -> MatchResult:
    return MatchResult(
        T_target_source=T.copy(),
        rmse_m=float("inf"),
        n_pairs=0,
        iterations=iterations,
        converged=False,
        ok=False,
        reason=reason,
    )


def match_line_map(
    points_xy: ArrayLike,
    index: SegmentIndex,
    T_init: ArrayLike,
    config: LineIcpConfig | None = None,
) -> MatchResult:
    """The pose T_map_scan that lays the scan's points (N, 2) onto the line map."""
    cfg = config or LineIcpConfig()
    T = np.asarray(T_init, dtype=float).copy()
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(index) == 0 or index.tree is None:
        return _failed(T, "the line map is empty")
    if pts.shape[0] < cfg.min_pairs:
        return _failed(T, f"too few valid points ({pts.shape[0]} < {cfg.min_pairs})")
    src = _downsample(pts, cfg.max_points)
    T0 = T.copy()
    prior_w = np.diag(
        [(cfg.residual_sigma_m / cfg.prior_sigma_m) ** 2] * 2
        + [(cfg.residual_sigma_m / cfg.prior_sigma_rad) ** 2]
    )
    gate, converged, it, dth = cfg.max_distance_m, False, 0, 0.0
    for it in range(1, cfg.max_iterations + 1):
        # Move the scan by the current pose and pair every point with its segment.
        c, s = np.cos(T[2]), np.sin(T[2])
        rot = src @ np.array([[c, s], [-s, c]])
        q, n, dist = index.closest(rot + T[:2], cfg.extend_m)
        inl = dist <= gate
        if int(inl.sum()) < cfg.min_pairs:
            return _failed(T, f"too few pairs within {gate:.2f} m ({int(inl.sum())})", it)
        # Signed point-to-line errors, their Jacobian and Cauchy weights.
        n_i, r_i = n[inl], rot[inl]
        e = np.einsum("ij,ij->i", n_i, rot[inl] + T[:2] - q[inl])
        A = np.column_stack([n_i[:, 0], n_i[:, 1], n_i[:, 1] * r_i[:, 0] - n_i[:, 0] * r_i[:, 1]])
        w = 1.0 / (1.0 + (e / cfg.cauchy_m) ** 2)
        H_data = (A * w[:, None]).T @ A
        H = H_data + prior_w + cfg.damping * np.trace(H_data) * np.eye(3)
        off = np.array([T[0] - T0[0], T[1] - T0[1], wrap_angle(T[2] - T0[2])])
        delta = -np.linalg.solve(H, (A * w[:, None]).T @ e + prior_w @ off)
        facing = n_i.T @ n_i  # sum of n n^T: how many pairs face each direction
        delta[:2] = _keep_unobserved(delta[:2], facing, cfg.min_direction_weight)
        # Update the pose; shrink the gate towards the residual.
        T[:2] += delta[:2]
        T[2] = wrap_angle(T[2] + delta[2])
        dth = float(delta[2])
        gate = float(
            np.clip(
                cfg.gate_sigmas * np.sqrt(np.median(e * e)) * 1.4826,
                cfg.min_distance_m,
                cfg.max_distance_m,
            )
        )
        small = np.hypot(delta[0], delta[1]) < cfg.tolerance and abs(delta[2]) < cfg.tolerance
        if small:
            converged = True
            break
    return _score(src, index, T, cfg, it, converged, dth)


def residual_at(
    points_xy: ArrayLike, index: SegmentIndex, T: ArrayLike, config: LineIcpConfig | None = None
) -> MatchResult:
    """The match quality of a given pose, without moving it (no ICP iteration)."""
    cfg = config or LineIcpConfig()
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    src = _downsample(pts[np.isfinite(pts).all(axis=1)], cfg.max_points)
    if len(index) == 0 or len(src) == 0:
        return _failed(np.asarray(T, dtype=float), "nothing to compare")
    return _score(src, index, np.asarray(T, dtype=float).copy(), cfg, 0, True, 0.0)


def bounded_mean_m(
    points_xy: ArrayLike,
    index: SegmentIndex,
    T: ArrayLike,
    cap_m: float = 0.3,
    config: LineIcpConfig | None = None,
) -> float:
    """Mean of min(distance, cap) of the scan's points to the map at pose T (lower is better).

    Unlike the inlier RMS it cannot be improved by pushing points off the map, so it
    ranks candidate poses of the same scan.
    """
    cfg = config or LineIcpConfig()
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    src = _downsample(pts[np.isfinite(pts).all(axis=1)], cfg.max_points)
    if len(index) == 0 or len(src) == 0:
        return float(cap_m)
    Tm = np.asarray(T, dtype=float)
    c, s = np.cos(Tm[2]), np.sin(Tm[2])
    _, _, dist = index.closest(src @ np.array([[c, s], [-s, c]]) + Tm[:2], cfg.extend_m)
    return float(np.mean(np.minimum(dist, cap_m)))


def _score(
    src: FloatArray,
    index: SegmentIndex,
    T: FloatArray,
    cfg: LineIcpConfig,
    iterations: int,
    converged: bool,
    last_dth: float,
) -> MatchResult:
    """Final residuals at the solution: RMS of the inliers, mean distance, inlier fraction."""
    c, s = np.cos(T[2]), np.sin(T[2])
    _, _, dist = index.closest(src @ np.array([[c, s], [-s, c]]) + T[:2], cfg.extend_m)
    inl = dist <= cfg.min_distance_m
    n_pairs = int(inl.sum())
    frac = n_pairs / max(len(src), 1)
    rmse = float(np.sqrt(np.mean(dist[inl] ** 2))) if n_pairs else float("inf")
    paired = dist <= cfg.max_distance_m
    mean_d = float(np.mean(dist[paired])) if paired.any() else float("inf")
    reason = ""
    if n_pairs < cfg.min_pairs:
        reason = f"too few pairs at the solution ({n_pairs})"
    elif frac < cfg.min_inlier_fraction:
        reason = f"only {frac:.0%} of the points lie on the map"
    elif rmse > cfg.max_rmse_m:
        reason = f"RMS distance {rmse:.3f} m above {cfg.max_rmse_m} m"
    return MatchResult(
        T_target_source=T,
        rmse_m=rmse,
        n_pairs=n_pairs,
        iterations=iterations,
        converged=converged,
        ok=not reason,
        reason=reason,
        mean_distance_m=mean_d,
        inlier_fraction=frac,
        last_rotation_step_rad=last_dth,
    )


def _better(a: MatchResult, b: MatchResult) -> bool:
    """Is match a better than match b (more of the scan on the map, then a lower mean)?"""
    if abs(a.inlier_fraction - b.inlier_fraction) > 0.02:
        return a.inlier_fraction > b.inlier_fraction
    return a.mean_distance_m < b.mean_distance_m


def match_with_escape(
    points_xy: ArrayLike,
    index: SegmentIndex,
    T_init: ArrayLike,
    config: LineIcpConfig | None = None,
    escape: EscapeConfig | None = None,
) -> tuple[MatchResult, int]:
    """ICP, then the local-minimum escape when trapped (Ch. III-H); returns (best, restarts).

    The escape is :func:`freewalk.mapping.escape.escape_local_minimum` with the line
    matcher's schedule (:data:`~freewalk.mapping.escape.LINE_ESCAPE` by default), scored
    by the mean point-to-line distance and compared by :func:`_better`.
    """
    cfg = config or LineIcpConfig()

    def match(T: FloatArray) -> tuple[MatchResult, float]:
        res = match_line_map(points_xy, index, T, cfg)
        return res, res.mean_distance_m

    best, _, restarts = escape_local_minimum(
        match, T_init, escape or LINE_ESCAPE, better=lambda a, b: _better(a[0], b[0])
    )
    return best, restarts
