"""Unit quaternions as float arrays ``[w, x, y, z]`` with the Hamilton product.

``q_a_b`` rotates vectors from frame b into frame a: ``v_a = q_a_b * v_b * q_a_b^-1``.
Euler angles are the aerospace Z-Y-X sequence (yaw, then pitch, then roll), so
``q = q_z(yaw) * q_y(pitch) * q_x(roll)``.  In our FLU/ENU frames a positive pitch
turns the nose (+x) *down* toward -z, as in REP 103.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def q_mul(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """Hamilton product p * q (batch-aware over leading axes)."""
    a = np.asarray(p, dtype=float)
    b = np.asarray(q, dtype=float)
    w1, x1, y1, z1 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    w2, x2, y2, z2 = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def q_conj(q: ArrayLike) -> FloatArray:
    """The conjugate (the inverse of a unit quaternion)."""
    a = np.array(q, dtype=float)
    a[..., 1:] *= -1.0
    return a


def q_normalize(q: ArrayLike) -> FloatArray:
    """Scale to unit norm."""
    a = np.asarray(q, dtype=float)
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def q_canonical(q: ArrayLike) -> FloatArray:
    """The hemisphere representative with w >= 0 (q and -q are the same rotation)."""
    a = np.asarray(q, dtype=float)
    sign = np.where(a[..., :1] < 0.0, -1.0, 1.0)
    return a * sign


def q_rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Rotate vector(s) v (..., 3) by q: q * v * q^-1."""
    return np.einsum("...ij,...j->...i", q_to_matrix(q), np.asarray(v, dtype=float))


def q_to_matrix(q: ArrayLike) -> FloatArray:
    """The rotation matrix R with v_a = R v_b for q = q_a_b."""
    a = q_normalize(q)
    w, x, y, z = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    R = np.empty((*a.shape[:-1], 3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def q_from_matrix(R: ArrayLike) -> FloatArray:
    """The unit quaternion (w >= 0) of a rotation matrix (Shepperd's method)."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    return q_canonical(q_normalize(np.array(q)))


def q_from_axis_angle(axis: ArrayLike, angle_rad: float) -> FloatArray:
    """Rotation by angle_rad about a (not necessarily unit) axis."""
    ax = np.asarray(axis, dtype=float)
    ax = ax / np.linalg.norm(ax)
    h = 0.5 * angle_rad
    return np.concatenate([[np.cos(h)], np.sin(h) * ax])


def q_from_rotvec(rotvec: ArrayLike) -> FloatArray:
    """The exponential map: rotation vector (axis * angle, rad) -> unit quaternion."""
    r = np.asarray(rotvec, dtype=float)
    angle = float(np.linalg.norm(r))
    if angle < 1e-12:
        return q_normalize(np.concatenate([[1.0], 0.5 * r]))
    return q_from_axis_angle(r, angle)


def q_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> FloatArray:
    """q = q_z(yaw) q_y(pitch) q_x(roll) (Z-Y-X, intrinsic)."""
    cr, sr = np.cos(roll_rad / 2), np.sin(roll_rad / 2)
    cp, sp = np.cos(pitch_rad / 2), np.sin(pitch_rad / 2)
    cy, sy = np.cos(yaw_rad / 2), np.sin(yaw_rad / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def q_to_euler(q: ArrayLike) -> FloatArray:
    """(roll, pitch, yaw) in rad of the Z-Y-X sequence; batch-aware."""
    a = q_normalize(q)
    w, x, y, z = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def q_yaw(q: ArrayLike) -> float:
    """The heading (rad, CCW about +z) of a body whose x axis is forward."""
    return float(q_to_euler(q)[..., 2])


def q_angle_between(p: ArrayLike, q: ArrayLike) -> FloatArray:
    """The rotation angle (rad) from p to q, in [0, pi]."""
    d = np.abs(np.sum(q_normalize(p) * q_normalize(q), axis=-1))
    return np.asarray(2.0 * np.arccos(np.clip(d, 0.0, 1.0)), dtype=float)


def q_xyzw(q: ArrayLike) -> FloatArray:
    """Reorder [w, x, y, z] to ROS's [x, y, z, w] (for the edges only)."""
    a = np.asarray(q, dtype=float)
    return np.concatenate([a[..., 1:], a[..., :1]], axis=-1)


def q_from_xyzw(q_xyzw_: ArrayLike) -> FloatArray:
    """Reorder ROS's [x, y, z, w] to [w, x, y, z]."""
    a = np.asarray(q_xyzw_, dtype=float)
    return np.concatenate([a[..., 3:], a[..., :3]], axis=-1)
