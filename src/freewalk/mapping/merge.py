"""Merging a matched new scan into the point map: the dissertation's three rules (III.D).

With the old map already moved into place by the match:

1. always keep the new scan's points (they are the most accurate near the user);
2. discard the old map's points that lie within the angular viewing range of the
   new scan, seen from the new sensor position (they are redundant);
3. keep the old map's points outside that range (the only old points kept).

The dissertation's rule 2 is purely angular.  Two optional limits are ours, off by
default: ``discard_within_m`` discards only old points closer than this to the new
sensor (points farther than the scanner sees are then kept), and ``keep_radius_m``
forgets old points farther than this from the sensor (bounds a long run's memory).
Points are in the map frame; T_map_laser is the new scan's pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from freewalk.core.types import FloatArray
from freewalk.geometry.se2 import se2_apply, se2_inverse
from freewalk.mapping.outliers import in_viewing_range


@dataclass(frozen=True)
class MergeConfig:
    """The merge rules' parameters (defaults: the dissertation's three rules as written)."""

    view_margin_rad: float = 0.0
    discard_within_m: float | None = None
    keep_radius_m: float | None = None


def old_points_kept(
    old_map_xy: ArrayLike,
    T_map_laser: ArrayLike,
    view_rad: tuple[float, float],
    config: MergeConfig = MergeConfig(),
) -> NDArray[np.bool_]:
    """Mask of the old map's points that rules 2 and 3 keep."""
    old = np.asarray(old_map_xy, dtype=float).reshape(-1, 2)
    # the old points seen from the new sensor position
    old_laser = se2_apply(se2_inverse(np.asarray(T_map_laser, dtype=float)), old)
    inside = in_viewing_range(old_laser, view_rad, config.view_margin_rad)
    dist = np.linalg.norm(old_laser, axis=1)
    if config.discard_within_m is not None:
        inside &= dist < config.discard_within_m
    # rule 2: discard the old points inside the view; rule 3: keep the others
    keep = ~inside
    if config.keep_radius_m is not None:
        keep &= dist <= config.keep_radius_m
    return np.asarray(keep, dtype=bool)


def merge_point_maps(
    old_map_xy: ArrayLike,
    new_scan_map_xy: ArrayLike,
    T_map_laser: ArrayLike,
    view_rad: tuple[float, float],
    config: MergeConfig = MergeConfig(),
) -> FloatArray:
    """The merged map: all new points plus the old points outside the new scan's view."""
    old = np.asarray(old_map_xy, dtype=float).reshape(-1, 2)
    new = np.asarray(new_scan_map_xy, dtype=float).reshape(-1, 2)
    keep = old_points_kept(old, T_map_laser, view_rad, config)
    # rule 1: always keep the new points
    return np.vstack([new, old[keep]])
