"""Point-to-line-map conversion (dissertation Ch. III-F.3, Fig. 36-37; eq. 3.12-3.13).

The dissertation's three steps, for one scan whose points are in beam order:

1. Connect consecutive points by a segment when they are close enough to belong
   to the same boundary (a gap threshold leaves openings vacant).
2. Cluster adjacent segments whose lines are close in the Hough r-theta space
   (eq. 3.13, ``r = x cos(theta) + y sin(theta)``): they are the same line.
3. Replace every cluster by the least-squares line through its original points.

Choices where the dissertation is vague (all parameters of :class:`LineConfig`):

* The gap threshold grows with range (beams 0.25 deg apart spread with distance):
  ``gap = max_gap_m + gap_per_range * range``.
* Two neighbouring returns 2 cm apart with 1 cm range noise give a bearing that is
  pure noise, so the r-theta clustering is not run on single point-to-point
  segments.  Step 1's chains are first cut at their corners by an iterative
  end-point split (tolerance ``split_tolerance_m``, about 5 sigma of the UTM-30LX
  range noise); the pieces are the "segments" that step 2 clusters in r-theta
  space.  The dissertation's threshold ("1.0" in mixed r-theta units, for one
  example) is replaced by separate gates ``merge_dr_m`` and ``merge_dtheta_rad``
  plus a check that the merged fit stays straight (``split_tolerance_m``).
* The fit is total least squares (orthogonal distances), computed from running
  sums so a merge costs O(1); the end points are the first and last points of the
  cluster projected onto the fitted line.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray


@dataclass(frozen=True)
class LineConfig:
    """Parameters of the point-to-line conversion (Ch. III-F.3; values chosen, see module doc)."""

    max_gap_m: float = 0.25  # step 1: consecutive points farther apart leave a gap
    gap_per_range: float = 0.03  # ... plus this fraction of the range
    split_tolerance_m: float = 0.05  # corner split: max orthogonal distance to the chord
    merge_dr_m: float = 0.10  # step 2: Hough r gate for adjacent pieces
    merge_dtheta_rad: float = 0.05  # step 2: Hough theta gate
    min_points: int = 5  # a segment needs at least this many returns
    min_length_m: float = 0.15  # and at least this length


def line_params(segments: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Hough parameters (r >= 0, theta) of the line through each segment (eq. 3.13)."""
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    d = seg[:, 2:] - seg[:, :2]
    theta = np.arctan2(d[:, 1], d[:, 0]) + np.pi / 2.0
    r = seg[:, 0] * np.cos(theta) + seg[:, 1] * np.sin(theta)
    theta = np.where(r < 0.0, theta + np.pi, theta)
    theta = np.mod(theta + np.pi, 2.0 * np.pi) - np.pi
    return np.abs(r), theta


def _chains(points: FloatArray, config: LineConfig) -> list[tuple[int, int]]:
    """Step 1: runs [i, j) of consecutive points no farther apart than the gap threshold."""
    n = points.shape[0]
    if n < 2:
        return []
    step = np.hypot(*(points[1:] - points[:-1]).T)
    rng = np.hypot(points[1:, 0], points[1:, 1])
    breaks = np.flatnonzero(step > config.max_gap_m + config.gap_per_range * rng) + 1
    bounds = np.concatenate([[0], breaks, [n]])
    return [(int(a), int(b)) for a, b in itertools.pairwise(bounds) if b - a >= config.min_points]


def _split(points: FloatArray, i: int, j: int, config: LineConfig) -> list[tuple[int, int]]:
    """Cut the chain [i, j) at its corners (iterative end-point fit)."""
    out: list[tuple[int, int]] = []
    stack = [(i, j)]
    while stack:
        a, b = stack.pop()
        p, q = points[a], points[b - 1]
        d = q - p
        norm = float(np.hypot(d[0], d[1]))
        seg = points[a:b]
        if norm < 1e-9:
            dist = np.hypot(*(seg - p).T)
        else:
            dist = np.abs(d[0] * (seg[:, 1] - p[1]) - d[1] * (seg[:, 0] - p[0])) / norm
        k = int(np.argmax(dist))
        if dist[k] > config.split_tolerance_m and b - a >= 2 * config.min_points:
            k = min(max(k, config.min_points), b - a - config.min_points)
            stack.append((a + k, b))
            stack.append((a, a + k))
        else:
            out.append((a, b))
    return sorted(out)


class _Fit:
    """Running sums of a cluster of points and its total-least-squares line."""

    def __init__(self, pts: FloatArray, first: FloatArray, last: FloatArray) -> None:
        self.n = float(pts.shape[0])
        self.s = pts.sum(axis=0)
        self.ss = np.array([pts[:, 0] @ pts[:, 0], pts[:, 0] @ pts[:, 1], pts[:, 1] @ pts[:, 1]])
        self.first, self.last = first, last

    def absorb(self, other: _Fit) -> _Fit:
        merged = _Fit.__new__(_Fit)
        merged.n, merged.s, merged.ss = self.n + other.n, self.s + other.s, self.ss + other.ss
        merged.first, merged.last = self.first, other.last
        return merged

    def line(self) -> tuple[float, float, float, FloatArray]:
        """(r, theta, mean squared orthogonal residual, centroid) of the TLS fit."""
        m = self.s / self.n
        cxx = self.ss[0] / self.n - m[0] * m[0]
        cxy = self.ss[1] / self.n - m[0] * m[1]
        cyy = self.ss[2] / self.n - m[1] * m[1]
        phi = 0.5 * np.arctan2(2.0 * cxy, cxx - cyy)  # direction of the major axis
        theta = phi + np.pi / 2.0
        r = m[0] * np.cos(theta) + m[1] * np.sin(theta)
        if r < 0.0:
            r, theta = -r, theta + np.pi
        theta = float(np.mod(theta + np.pi, 2.0 * np.pi) - np.pi)
        tr, det = cxx + cyy, cxx * cyy - cxy * cxy
        minor = 0.5 * tr - np.sqrt(max(0.25 * tr * tr - det, 0.0))
        return float(r), theta, float(max(minor, 0.0)), m

    def segment(self) -> FloatArray:
        """Step 3: the first and last points projected onto the fitted line."""
        _, theta, _, m = self.line()
        u = np.array([-np.sin(theta), np.cos(theta)])
        a, b = (self.first - m) @ u, (self.last - m) @ u
        return np.concatenate([m + a * u, m + b * u])


def _close(a: _Fit, b: _Fit, config: LineConfig) -> bool:
    """Step 2: are two adjacent pieces the same line in r-theta space, and straight merged?"""
    ra, ta, _, _ = a.line()
    rb, tb, _, _ = b.line()
    dth = abs((ta - tb + np.pi) % (2.0 * np.pi) - np.pi)
    if abs(ra - rb) > config.merge_dr_m or dth > config.merge_dtheta_rad:
        return False
    _, _, resid, _ = a.absorb(b).line()
    return resid <= (0.5 * config.split_tolerance_m) ** 2


def extract_segments(points_xy: ArrayLike, config: LineConfig | None = None) -> FloatArray:
    """Line segments (K, 4) of one scan's points (N, 2), given in beam order."""
    cfg = config or LineConfig()
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    out: list[FloatArray] = []
    for a, b in _chains(pts, cfg):
        cluster: _Fit | None = None
        for i, j in _split(pts, a, b, cfg):
            piece = _Fit(pts[i:j], pts[i], pts[j - 1])
            if cluster is not None and _close(cluster, piece, cfg):
                cluster = cluster.absorb(piece)  # same line: merge and refit
                continue
            if cluster is not None:
                out.append(_finish(cluster, cfg))
            cluster = piece
        if cluster is not None:
            out.append(_finish(cluster, cfg))
    segs = [s for s in out if s.size]
    return np.vstack(segs) if segs else np.empty((0, 4))


def _finish(cluster: _Fit, config: LineConfig) -> FloatArray:
    """The cluster's refit segment, or nothing when it is too short or too sparse."""
    if cluster.n < config.min_points:
        return np.empty(0)
    seg = cluster.segment()
    if np.hypot(seg[2] - seg[0], seg[3] - seg[1]) < config.min_length_m:
        return np.empty(0)
    return seg
