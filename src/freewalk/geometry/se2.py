"""SE(2) poses as float arrays ``[x, y, theta]`` (m, m, rad).

``T_a_b`` is the pose of frame b in frame a: it maps points from b into a,
``p_a = R(theta) p_b + t``.  Composition follows the dissertation's pose chaining
(eq. 3.10-3.11): ``T_a_c = se2_compose(T_a_b, T_b_c)``.
Functions accept a single pose of shape (3,) or a batch of shape (N, 3).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray
from freewalk.geometry.angles import wrap_angle


def se2_compose(T_a_b: ArrayLike, T_b_c: ArrayLike) -> FloatArray:
    """T_a_c = T_a_b * T_b_c (eq. 3.10-3.11)."""
    a = np.asarray(T_a_b, dtype=float)
    b = np.asarray(T_b_c, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    th = wrap_angle(np.asarray(a[..., 2] + b[..., 2], dtype=float))
    return np.stack([x, y, th], axis=-1)


def se2_inverse(T_a_b: ArrayLike) -> FloatArray:
    """T_b_a, the inverse pose."""
    a = np.asarray(T_a_b, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = -c * a[..., 0] - s * a[..., 1]
    y = s * a[..., 0] - c * a[..., 1]
    return np.stack([x, y, wrap_angle(np.asarray(-a[..., 2], dtype=float))], axis=-1)


def se2_relative(T_w_a: ArrayLike, T_w_b: ArrayLike) -> FloatArray:
    """T_a_b = inverse(T_w_a) * T_w_b: the motion from pose a to pose b."""
    return se2_compose(se2_inverse(T_w_a), T_w_b)


def se2_apply(T_a_b: ArrayLike, points_b: ArrayLike) -> FloatArray:
    """Map points (N, 2) from frame b into frame a."""
    T = np.asarray(T_a_b, dtype=float)
    p = np.asarray(points_b, dtype=float).reshape(-1, 2)
    c, s = np.cos(T[2]), np.sin(T[2])
    out = np.empty_like(p)
    out[:, 0] = c * p[:, 0] - s * p[:, 1] + T[0]
    out[:, 1] = s * p[:, 0] + c * p[:, 1] + T[1]
    return out


def se2_matrix(T_a_b: ArrayLike) -> FloatArray:
    """The 3x3 homogeneous matrix of a pose."""
    x, y, th = (float(v) for v in np.asarray(T_a_b, dtype=float))
    c, s = np.cos(th), np.sin(th)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def se2_from_matrix(M: ArrayLike) -> FloatArray:
    """A pose from a 3x3 homogeneous (or 2x3) matrix."""
    m = np.asarray(M, dtype=float)
    return np.array([m[0, 2], m[1, 2], np.arctan2(m[1, 0], m[0, 0])])


def se2_adjoint(T: ArrayLike) -> FloatArray:
    """Ad(T) for [x, y, theta] perturbations on the right: T exp(d) = exp(Ad d) T."""
    x, y, th = (float(v) for v in np.asarray(T, dtype=float).reshape(3))
    c, s = np.cos(th), np.sin(th)
    return np.array([[c, -s, y], [s, c, -x], [0.0, 0.0, 1.0]])
