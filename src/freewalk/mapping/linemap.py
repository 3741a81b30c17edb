"""The line map: a room's boundary as line segments in the ``map`` frame (metres).

A LineMap is what line-based SLAM builds (dissertation Ch. III-G), what the
separated map building produces (Ch. IV-B) and what localisation matches every
new scan against (Ch. IV-C).  ``segments`` is (K, 4) rows ``[x0, y0, x1, y1]``;
``points`` is an optional (N, 2) point map kept alongside (for plots and for the
point mode); ``provenance`` says how the map was built (source, mode, counts).
Pure: the JSON file lives in :mod:`freewalk.logs.mapfile`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from freewalk.core.types import FloatArray
from freewalk.geometry.se2 import se2_apply


@dataclass(frozen=True, eq=False)
class LineMap:
    """Line segments (K, 4) [x0, y0, x1, y1] in ``frame`` (default ``map``), units m."""

    segments: FloatArray
    points: FloatArray | None = None
    frame: str = "map"
    units: str = "m"
    provenance: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        seg = np.asarray(self.segments, dtype=float).reshape(-1, 4)
        object.__setattr__(self, "segments", seg)
        if self.points is not None:
            object.__setattr__(self, "points", np.asarray(self.points, dtype=float).reshape(-1, 2))

    def __len__(self) -> int:
        return int(self.segments.shape[0])

    @property
    def lengths_m(self) -> FloatArray:
        """Length of every segment."""
        d = self.segments[:, 2:] - self.segments[:, :2]
        return np.asarray(np.hypot(d[:, 0], d[:, 1]), dtype=float)

    @property
    def total_length_m(self) -> float:
        return float(self.lengths_m.sum())

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the segment end points."""
        if len(self) == 0:
            return (0.0, 0.0, 0.0, 0.0)
        pts = self.segments.reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def transformed(self, T_new_old: ArrayLike) -> LineMap:
        """The same map expressed in another frame (points and segments moved by T)."""
        return LineMap(
            segments=transform_segments(T_new_old, self.segments),
            points=None if self.points is None else se2_apply(T_new_old, self.points),
            frame=self.frame,
            units=self.units,
            provenance=dict(self.provenance),
        )


def transform_segments(T_a_b: ArrayLike, segments_b: ArrayLike) -> FloatArray:
    """Map segments (K, 4) from frame b into frame a."""
    seg = np.asarray(segments_b, dtype=float).reshape(-1, 4)
    ends = se2_apply(T_a_b, seg.reshape(-1, 2))
    return ends.reshape(-1, 4)


def sample_segments(segments: ArrayLike, spacing_m: float) -> tuple[FloatArray, NDArray[np.intp]]:
    """Points every ``spacing_m`` along each segment (ends included) and their segment index."""
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    if seg.shape[0] == 0:
        return np.empty((0, 2)), np.empty(0, dtype=np.intp)
    d = seg[:, 2:] - seg[:, :2]
    n = np.maximum(np.ceil(np.hypot(d[:, 0], d[:, 1]) / spacing_m).astype(int), 1) + 1
    idx = np.repeat(np.arange(seg.shape[0]), n)
    starts = np.cumsum(n) - n
    frac = (np.arange(idx.size) - np.repeat(starts, n)) / np.repeat(n - 1, n)
    pts = seg[idx, :2] + frac[:, None] * d[idx]
    return pts, idx.astype(np.intp)
