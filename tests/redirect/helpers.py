"""Constructed scans and motions for the controller tests."""

from __future__ import annotations

import math

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.redirect.base import UserMotion


def scan_from(angles_deg: list[float], ranges_m: list[float]) -> LaserScan:
    """A scan with beams at the given angles (1-degree grid; others NaN)."""
    a = np.arange(-135.0, 135.25, 1.0)
    r = np.full(a.shape, np.nan)
    for ang, rng in zip(angles_deg, ranges_m, strict=True):
        r[round(ang + 135.0)] = rng
    return LaserScan(
        t_s=0.0,
        angle_min_rad=math.radians(-135.0),
        angle_increment_rad=math.radians(1.0),
        ranges_m=r,
    )


def motion(v: float = 1.0, w_deg_s: float = 0.0, heading: float | None = None) -> UserMotion:
    return UserMotion(
        t_s=0.0,
        dt_s=0.05,
        linear_speed_m_s=v,
        angular_speed_rad_s=math.radians(w_deg_s),
        heading_rad=heading,
    )


def deg(x: float) -> float:
    return math.degrees(x)
