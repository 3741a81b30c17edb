"""Angles in radians; wrapping and differences."""

from __future__ import annotations

import math
from typing import overload

import numpy as np

from freewalk.core.types import FloatArray


@overload
def wrap_angle(a_rad: float) -> float: ...
@overload
def wrap_angle(a_rad: FloatArray) -> FloatArray: ...
def wrap_angle(a_rad: float | FloatArray) -> float | FloatArray:
    """Wrap to [-pi, pi)."""
    if isinstance(a_rad, np.ndarray):
        return (a_rad + np.pi) % (2.0 * np.pi) - np.pi
    return (float(a_rad) + math.pi) % (2.0 * math.pi) - math.pi


@overload
def angle_diff(a_rad: float, b_rad: float) -> float: ...
@overload
def angle_diff(a_rad: FloatArray, b_rad: FloatArray | float) -> FloatArray: ...
def angle_diff(a_rad: float | FloatArray, b_rad: float | FloatArray) -> float | FloatArray:
    """The signed smallest angle a - b, in [-pi, pi)."""
    return wrap_angle(a_rad - b_rad)
