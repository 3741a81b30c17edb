"""Plain-float versions of the quaternion and SE(2) operations, for per-sample loops.

numpy pays a microsecond or more per call on 3- and 4-vectors; the IMU synthesis, the
FQA filter and the per-frame session loop call these thousands of times a second.  Each
function is the scalar twin of a numpy one (``geometry.quaternion.q_mul``,
``q_rotate``, ``geometry.se2.se2_compose``, ``se2_inverse``), and the property tests in
``tests/geometry/test_scalar.py`` hold them equal.
"""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
"""``(w, x, y, z)``, Hamilton convention as in ``geometry.quaternion``."""
Pose2 = tuple[float, float, float]
"""``(x, y, theta)`` as in ``geometry.se2``."""

_TWO_PI = 2.0 * math.pi


def quat_mul(p: Quat, q: Quat) -> Quat:
    """Hamilton product p * q."""
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    )


def quat_conj(q: Quat) -> Quat:
    """The conjugate (the inverse of a unit quaternion)."""
    return (q[0], -q[1], -q[2], -q[3])


def quat_rotate(q: Quat, v: Vec3) -> Vec3:
    """q v q* for a unit q: t = 2 (q_vec x v); v' = v + w t + q_vec x t."""
    w, x, y, z = q
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + y * tz - z * ty,
        vy + w * ty + z * tx - x * tz,
        vz + w * tz + x * ty - y * tx,
    )


def quat_rotate_inv(q: Quat, v: Vec3) -> Vec3:
    """q* v q: the rotation by the conjugate."""
    return quat_rotate(quat_conj(q), v)


def se2_compose(a: Pose2, b: Pose2) -> Pose2:
    """T_a_c = T_a_b * T_b_c (eq. 3.10-3.11), the angle wrapped to [-pi, pi]."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (
        a[0] + c * b[0] - s * b[1],
        a[1] + s * b[0] + c * b[1],
        math.remainder(a[2] + b[2], _TWO_PI),
    )


def se2_inverse(a: Pose2) -> Pose2:
    """T_b_a from T_a_b."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], math.remainder(-a[2], _TWO_PI))
