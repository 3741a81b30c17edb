"""Outlier rejection by the angular viewing range of the scan matched against (Ch. III.C).

The dissertation rejects, before each ICP correspondence search, the portion of
scan A (the scan being moved) that falls outside the angular range of scan B seen
from the sensor position where B was taken (Figure 28, after frustum culling).
The rejected points take no part in the correspondence and the transformation of
that iteration; they stay in the scan and are moved with the rest.  Because the
test is repeated every iteration, the rejected portion grows as the scans align.

In B's own sensor frame the viewing range is an interval of bearings
[angle_min, angle_max] (counter-clockwise about +z, REP 103).  A 360-degree scan
has no outside, so nothing is rejected.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import BoolArray, FloatArray


def viewing_range_rad(points_xy: ArrayLike) -> tuple[float, float]:
    """The bearing interval [min, max] spanned by a scan's points in its own sensor frame."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        return (0.0, 0.0)
    bearings = np.arctan2(p[:, 1], p[:, 0])
    return (float(bearings.min()), float(bearings.max()))


def in_viewing_range(
    points_xy: ArrayLike, view_rad: tuple[float, float], margin_rad: float = 0.0
) -> BoolArray:
    """Mask of the points (in the viewing sensor's frame) whose bearing lies inside the view."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    lo, hi = view_rad[0] - margin_rad, view_rad[1] + margin_rad
    if hi - lo >= 2.0 * np.pi:
        return np.ones(len(p), dtype=bool)
    bearings = np.arctan2(p[:, 1], p[:, 0])
    # test the bearing relative to the view's centre so that views across +-pi work too
    centre = 0.5 * (lo + hi)
    rel = np.arctan2(np.sin(bearings - centre), np.cos(bearings - centre))
    return np.asarray(np.abs(rel) <= 0.5 * (hi - lo), dtype=bool)


def reject_outside_view(
    points_xy: ArrayLike, view_rad: tuple[float, float], margin_rad: float = 0.0
) -> FloatArray:
    """The points that lie inside the viewing range (the inliers for this iteration)."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    return p[in_viewing_range(p, view_rad, margin_rad)]
