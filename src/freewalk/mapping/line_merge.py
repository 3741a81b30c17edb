"""Merging a new line scan into a line map (Ch. III-D rules applied to lines, Ch. III-G.3, IV-B).

Three rules, all keeping the new scan's segments:

* ``"view"`` (real-time, Ch. III-D): old segments are cut to the parts that lie
  outside the new scan's angular viewing range (seen from where it was taken);
  the parts inside it are redundant and discarded.  Choice: parts farther than
  the scanner's maximum range are kept too, since the new scan could not see them.
* ``"replace"`` (separated map building, Ch. IV-B: "an additional correspondence
  search ... only the line segments of the old map with their correspondence
  found within a given range are regarded as duplicate information and are
  discarded"): old parts within ``duplicate_m`` of a new segment are discarded,
  everything else is kept (a denser map).
* ``"anchor"`` (a choice, not in the dissertation): the old map is kept and only
  the parts of the new segments that the map does not already hold are added, so
  the walls seen first anchor the map and the error does not accumulate where the
  map already covers the room.

Segments are cut by sampling them every ``sample_m``; a kept run becomes a segment
when it is at least ``min_length_m`` long.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from freewalk.core.types import BoolArray, FloatArray
from freewalk.errors import ConfigError
from freewalk.geometry.angles import wrap_angle

MERGE_RULES = ("view", "replace", "anchor")


def distance_to_segments(points: FloatArray, segments: FloatArray) -> FloatArray:
    """Distance from every point (P, 2) to the nearest of the segments (K, 4)."""
    if segments.shape[0] == 0:
        return np.full(points.shape[0], np.inf)
    a, b = segments[None, :, :2], segments[None, :, 2:]
    d = b - a
    L2 = np.maximum((d * d).sum(axis=2), 1e-12)
    t = np.clip(((points[:, None, :] - a) * d).sum(axis=2) / L2, 0.0, 1.0)
    off = points[:, None, :] - (a + t[..., None] * d)
    return np.asarray(np.sqrt((off * off).sum(axis=2)).min(axis=1), dtype=float)


def _samples(segments: FloatArray, sample_m: float) -> tuple[FloatArray, NDArray[np.intp]]:
    d = segments[:, 2:] - segments[:, :2]
    n = np.maximum(np.ceil(np.hypot(d[:, 0], d[:, 1]) / sample_m).astype(int), 1) + 1
    idx = np.repeat(np.arange(len(segments)), n)
    starts = np.repeat(np.cumsum(n) - n, n)
    frac = (np.arange(idx.size) - starts) / np.repeat(n - 1, n)
    return segments[idx, :2] + frac[:, None] * d[idx], idx.astype(np.intp)


def cut_segments(
    segments: FloatArray,
    keep: BoolArray,
    idx: NDArray[np.intp],
    samples: FloatArray,
    min_length_m: float,
) -> FloatArray:
    """The kept runs of samples of every segment, as segments."""
    out: list[FloatArray] = []
    for k in range(len(segments)):
        sel = np.flatnonzero(idx == k)
        mask = keep[sel]
        if mask.all():
            out.append(segments[k])
            continue
        edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            p, q = samples[sel[a]], samples[sel[b - 1]]
            if np.hypot(*(q - p)) >= min_length_m:
                out.append(np.concatenate([p, q]))
    return np.vstack(out) if out else np.empty((0, 4))


def merge_lines(
    old_map: ArrayLike,
    new_map: ArrayLike,
    T_map_laser: ArrayLike,
    rule: str,
    view_rad: tuple[float, float],
    range_max_m: float,
    duplicate_m: float = 0.15,
    sample_m: float = 0.1,
    min_length_m: float = 0.15,
) -> FloatArray:
    """The merged segments in the map frame: new (in the map frame already) plus old per rule."""
    if rule not in MERGE_RULES:
        raise ConfigError(f"unknown merge rule {rule!r}; choose one of {', '.join(MERGE_RULES)}")
    old = np.asarray(old_map, dtype=float).reshape(-1, 4)
    new = np.asarray(new_map, dtype=float).reshape(-1, 4)
    if old.shape[0] == 0 or new.shape[0] == 0:
        return np.vstack([old, new])
    if rule == "anchor":
        pts, idx = _samples(new, sample_m)
        added = cut_segments(
            new, distance_to_segments(pts, old) > duplicate_m, idx, pts, min_length_m
        )
        return np.vstack([old, added])
    pts, idx = _samples(old, sample_m)
    if rule == "view":
        T = np.asarray(T_map_laser, dtype=float)
        rel = pts - T[:2]
        bearing = wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - T[2])
        in_view = (bearing >= view_rad[0]) & (bearing <= view_rad[1])
        keep = ~in_view | (np.hypot(rel[:, 0], rel[:, 1]) > range_max_m)
    else:
        keep = distance_to_segments(pts, new) > duplicate_m
    return np.vstack([cut_segments(old, keep, idx, pts, min_length_m), new])
