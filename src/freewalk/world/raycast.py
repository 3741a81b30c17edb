"""Vectorised 2D ray casting against line segments (the simulated laser's core)."""

from __future__ import annotations

import numpy as np

from freewalk.core.types import FloatArray


def cast_rays(
    origins_xy: FloatArray, directions_xy: FloatArray, segments: FloatArray
) -> FloatArray:
    """Distance along each unit ray to the first segment it hits (+inf when none).

    origins_xy (N, 2) or (2,), directions_xy (N, 2) unit vectors, segments (M, 4)
    as (x1, y1, x2, y2).  Solves o + t d = a + u (b - a) for every ray/segment pair
    and keeps the smallest t > 0 with 0 <= u <= 1.
    """
    o = np.broadcast_to(np.asarray(origins_xy, dtype=float), directions_xy.shape)
    d = directions_xy
    if segments.shape[0] == 0:
        return np.full(d.shape[0], np.inf)
    a = segments[:, 0:2]
    e = segments[:, 2:4] - a  # (M, 2)
    # Cross products: denom = d x e, t = (a - o) x e / denom, u = (a - o) x d / denom.
    denom = d[:, 0:1] * e[None, :, 1] - d[:, 1:2] * e[None, :, 0]  # (N, M)
    ao_x = a[None, :, 0] - o[:, 0:1]
    ao_y = a[None, :, 1] - o[:, 1:2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (ao_x * e[None, :, 1] - ao_y * e[None, :, 0]) / denom
        u = (ao_x * d[:, 1:2] - ao_y * d[:, 0:1]) / denom
    hit = (np.abs(denom) > 1e-12) & (t > 1e-9) & (u >= 0.0) & (u <= 1.0)
    t = np.where(hit, t, np.inf)
    return np.asarray(t.min(axis=1), dtype=float)


def point_segment_distances(points_xy: FloatArray, segments: FloatArray) -> FloatArray:
    """Distance from each point (N, 2) to the nearest of the segments (M, 4)."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    if segments.shape[0] == 0:
        return np.full(p.shape[0], np.inf)
    a = segments[None, :, 0:2]
    e = segments[None, :, 2:4] - a
    ap = p[:, None, :] - a
    ee = np.sum(e * e, axis=-1)
    s = np.clip(np.sum(ap * e, axis=-1) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
    diff = ap - s[..., None] * e
    return np.asarray(np.sqrt(np.min(np.sum(diff * diff, axis=-1), axis=1)), dtype=float)


def cast_rays_circles(
    origins_xy: FloatArray, directions_xy: FloatArray, circles: FloatArray
) -> FloatArray:
    """Distance along each unit ray to the first circle it hits (+inf when none).

    circles (K, 3) as (x, y, radius): upright cylinders such as the other people
    in the room.  Solves |o + t d - c|^2 = r^2 for the smallest t > 0; a ray whose
    origin lies inside a circle hits its far side.
    """
    d = np.asarray(directions_xy, dtype=float)
    o = np.broadcast_to(np.asarray(origins_xy, dtype=float), d.shape)
    c = np.asarray(circles, dtype=float).reshape(-1, 3)
    if c.shape[0] == 0:
        return np.full(d.shape[0], np.inf)
    oc_x = o[:, 0:1] - c[None, :, 0]  # (N, K)
    oc_y = o[:, 1:2] - c[None, :, 1]
    b = oc_x * d[:, 0:1] + oc_y * d[:, 1:2]
    cc = oc_x * oc_x + oc_y * oc_y - c[None, :, 2] ** 2
    disc = b * b - cc
    with np.errstate(invalid="ignore"):
        sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
    t1, t2 = -b - sq, -b + sq
    t = np.where(t1 > 1e-9, t1, np.where(t2 > 1e-9, t2, np.inf))
    t = np.where(np.isnan(t), np.inf, t)
    return np.asarray(t.min(axis=1), dtype=float)
