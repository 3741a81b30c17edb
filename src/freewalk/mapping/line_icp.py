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
segment's end the pair degenerates to point-to-point.  Outliers: a distance gate
that shrinks with the residual, and Cauchy weights.  A small Levenberg damping
keeps the pose at its prior along a direction the map does not constrain (the
corridor).  Stops when the step is below ``tolerance`` (Gauss-Newton converges
quadratically, so this replaces the dissertation's threshold of 0.000025 m^2 on the
improvement of the mean squared distance, Table 2, which stops a millimetre early).

The local-minimum escape (Ch. III-H) is :func:`match_with_escape`: when the match
looks trapped (few inliers or a large mean distance) the scan is rotated by a
given amount in the direction of the last ICP rotation step and ICP restarts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from freewalk.errors import ConfigError
from freewalk.geometry.angles import wrap_angle
from freewalk.mapping.icp import MatchResult
from freewalk.mapping.linemap import sample_segments

FloatArray = NDArray[np.float64]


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
    damping: float = 1e-6  # Levenberg damping (relative to the trace)
    min_pairs: int = 20  # fewer inlier pairs: a failed match
    max_rmse_m: float = 0.10  # larger final RMS point-to-line distance: not ok
    min_inlier_fraction: float = 0.5  # fewer of the scan's points paired: not ok

    def __post_init__(self) -> None:
        if self.max_iterations < 1 or self.min_pairs < 3 or self.max_points < 3:
            raise ConfigError("LineIcpConfig: max_iterations >= 1, min_pairs >= 3, "
                              "max_points >= 3 are required")
        if not 0 < self.min_distance_m <= self.max_distance_m or self.sample_spacing_m <= 0:
            raise ConfigError("LineIcpConfig: need 0 < min_distance_m <= max_distance_m "
                              "and sample_spacing_m > 0")


@dataclass(frozen=True)
class EscapeConfig:
    """The local-minimum escape (Ch. III-H): user-specified rotations, tried in turn."""

    enabled: bool = True
    rotation_rad: float = np.deg2rad(10.0)  # the "user-specified amount of rotation"
    max_restarts: int = 4  # +-1x, +-2x the rotation, last step's direction first
    trapped_mean_distance_m: float = 0.08  # trapped when the mean distance exceeds this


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

    def closest(self, points: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Closest point on the nearest segment, the unit normal of the pair, the distance."""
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
                best = [u, along, clipped, q, off, dist]
            else:
                closer = dist < best[5]
                for b, v in zip(best, (u, along, clipped, q, off, dist), strict=True):
                    b[closer] = v[closer]
        assert best is not None
        u, along, clipped, q, off, dist = best
        normal = np.column_stack([-u[:, 1], u[:, 0]])
        at_end = (along != clipped) & (dist > 1e-9)  # beyond an end: point-to-point
        normal[at_end] = off[at_end] / dist[at_end, None]
        return q, normal, dist


def _downsample(points: FloatArray, max_points: int) -> FloatArray:
    step = max(1, int(np.ceil(points.shape[0] / max_points)))
    return points[::step]


def _failed(T: FloatArray, reason: str, iterations: int = 0) -> MatchResult:
    return MatchResult(T_target_source=T.copy(), rmse_m=float("inf"), n_pairs=0,
                       iterations=iterations, converged=False, ok=False, reason=reason)


def match_line_map(points_xy: ArrayLike, index: SegmentIndex, T_init: ArrayLike,
                   config: LineIcpConfig | None = None) -> MatchResult:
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
    gate, converged, it, dth = cfg.max_distance_m, False, 0, 0.0
    for it in range(1, cfg.max_iterations + 1):
        # Move the scan by the current pose and pair every point with its segment.
        c, s = np.cos(T[2]), np.sin(T[2])
        rot = src @ np.array([[c, s], [-s, c]])
        q, n, dist = index.closest(rot + T[:2])
        inl = dist <= gate
        if int(inl.sum()) < cfg.min_pairs:
            return _failed(T, f"too few pairs within {gate:.2f} m ({int(inl.sum())})", it)
        # Signed point-to-line errors, their Jacobian and Cauchy weights.
        n_i, r_i = n[inl], rot[inl]
        e = np.einsum("ij,ij->i", n_i, rot[inl] + T[:2] - q[inl])
        A = np.column_stack([n_i[:, 0], n_i[:, 1], n_i[:, 1] * r_i[:, 0] - n_i[:, 0] * r_i[:, 1]])
        w = 1.0 / (1.0 + (e / cfg.cauchy_m) ** 2)
        H = (A * w[:, None]).T @ A
        H += cfg.damping * np.trace(H) * np.eye(3)
        delta = -np.linalg.solve(H, (A * w[:, None]).T @ e)
        # Update the pose; shrink the gate towards the residual.
        T[:2] += delta[:2]
        T[2] = wrap_angle(T[2] + delta[2])
        dth = float(delta[2])
        gate = float(np.clip(cfg.gate_sigmas * np.sqrt(np.median(e * e)) * 1.4826,
                             cfg.min_distance_m, cfg.max_distance_m))
        small = np.hypot(delta[0], delta[1]) < cfg.tolerance and abs(delta[2]) < cfg.tolerance
        if small:
            converged = True
            break
    return _score(src, index, T, cfg, it, converged, dth)


def residual_at(points_xy: ArrayLike, index: SegmentIndex, T: ArrayLike,
                config: LineIcpConfig | None = None) -> MatchResult:
    """The match quality of a given pose, without moving it (no ICP iteration)."""
    cfg = config or LineIcpConfig()
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    src = _downsample(pts[np.isfinite(pts).all(axis=1)], cfg.max_points)
    if len(index) == 0 or len(src) == 0:
        return _failed(np.asarray(T, dtype=float), "nothing to compare")
    return _score(src, index, np.asarray(T, dtype=float).copy(), cfg, 0, True, 0.0)


def _score(src: FloatArray, index: SegmentIndex, T: FloatArray, cfg: LineIcpConfig,
           iterations: int, converged: bool, last_dth: float) -> MatchResult:
    """Final residuals at the solution: RMS of the inliers, mean distance, inlier fraction."""
    c, s = np.cos(T[2]), np.sin(T[2])
    _, _, dist = index.closest(src @ np.array([[c, s], [-s, c]]) + T[:2])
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
    return MatchResult(T_target_source=T, rmse_m=rmse, n_pairs=n_pairs, iterations=iterations,
                       converged=converged, ok=not reason, reason=reason,
                       mean_distance_m=mean_d, inlier_fraction=frac,
                       last_rotation_step_rad=last_dth)


def _better(a: MatchResult, b: MatchResult) -> bool:
    """Is match a better than match b (more of the scan on the map, then a lower mean)?"""
    if abs(a.inlier_fraction - b.inlier_fraction) > 0.02:
        return a.inlier_fraction > b.inlier_fraction
    return a.mean_distance_m < b.mean_distance_m


def match_with_escape(points_xy: ArrayLike, index: SegmentIndex, T_init: ArrayLike,
                      config: LineIcpConfig | None = None,
                      escape: EscapeConfig | None = None) -> tuple[MatchResult, int]:
    """ICP, then the local-minimum escape when trapped (Ch. III-H); returns (best, restarts)."""
    cfg, esc = config or LineIcpConfig(), escape or EscapeConfig()
    best = match_line_map(points_xy, index, T_init, cfg)
    if not esc.enabled or (best.ok and best.mean_distance_m <= esc.trapped_mean_distance_m):
        return best, 0
    sign = 1.0 if best.last_rotation_step_rad >= 0 else -1.0
    restarts = 0
    for k in range(esc.max_restarts):
        # Rotate the scan (last step's direction first), restart ICP from there.
        amount = sign * esc.rotation_rad * (1 + k // 2) * (1 if k % 2 == 0 else -1)
        start = best.T_target_source.copy() if best.ok else np.asarray(T_init, float).copy()
        start[2] = wrap_angle(start[2] + amount)
        trial = match_line_map(points_xy, index, start, cfg)
        restarts += 1
        if trial.ok and (not best.ok or _better(trial, best)):
            best = trial
        if best.ok and best.mean_distance_m <= esc.trapped_mean_distance_m:
            break
    return best, restarts
