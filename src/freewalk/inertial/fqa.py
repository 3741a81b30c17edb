"""The Factored Quaternion Algorithm (FQA) in our frames: FLU body, ENU world.

Yun, Bachmann, McGhee, "A simplified quaternion-based algorithm for orientation
estimation from earth gravity and magnetic field measurements", IEEE TIM 57(3),
638-650, 2008 (equation numbers 20-41 as restated by ``ahrs.filters.fqa``).  The
dissertation uses it as the static branch of the complementary filter (eq. 2.3:
q = q_yaw q_pitch q_roll).

Derivation in our frames.  The body-to-world rotation is R = R_z(psi) R_y(theta)
R_x(phi).  At rest the accelerometer reads the specific force, +g along world +z
(ENU up), so in the body it reads a = R^T e_z = (-sin th, sin ph cos th, cos ph cos th)
after normalising.  Hence (the paper's NED form has a -> -a, because there the
sensor reads -g on its down axis):

    sin th = -a_x,  cos th = sqrt(1 - sin^2 th)                 (eq. 21-22)
    sin ph =  a_y / cos th,  cos ph = a_z / cos th              (eq. 27-28)

Half angles without trigonometry (eq. 25-26, 31-32):
sin(x/2) = sgn(sin x) sqrt((1 - cos x)/2), cos(x/2) = sqrt((1 + cos x)/2), with
sgn(0) := +1 so that x = 180 deg gives (0, 1) and not the zero quaternion that
``ahrs`` returns (it raises at exactly 180 deg yaw).

Yaw (eq. 33-38): the magnetometer m is levelled, m_e = q_e q_r m q_r* q_e*; its
horizontal part M (unit) and that of the reference field N (unit, ENU; default
magnetic north = +y) satisfy N = R_z(psi) M, so cos psi = M.N and
sin psi = M_x N_y - M_y N_x (the paper's [[M_x, M_y], [-M_y, M_x]] N).
Result q = q_a q_e q_r (eq. 40).  Only the magnetometer reaches yaw.

Without a magnetometer the yaw is taken from ``q_prev`` (the twist about world z
of q_prev q_tilt*, i.e. the yaw that keeps the estimate closest to q_prev) or 0.

Singularity (pitch +-90 deg, cos th -> 0, roll undefined): when cos th is below
``SINGULAR_COS`` both vectors are expressed in an offset body frame b' rotated
90 deg about body y (v_b' = R_off v_b), FQA runs there (b' is far from its own
singularity), and the offset is removed: q_w_b = q_w_b' q_b'_b.  This tracks
continuously through +-90 deg pitch.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray
from freewalk.geometry.scalar import Quat, quat_mul, quat_rotate

SINGULAR_COS = 0.1  # cos(84.3 deg): below this the offset frame is used
MAG_NORTH_ENU = (0.0, 1.0, 0.0)  # default reference: magnetic north along ENU +y
_H = math.sqrt(0.5)
Q_OFFSET = (_H, 0.0, _H, 0.0)  # q_b'_b: 90 deg about body y


def _half(s: float, c: float) -> tuple[float, float]:
    """(cos x/2, sin x/2) from (sin x, cos x) without trigonometry (eq. 25-26)."""
    c = min(1.0, max(-1.0, c))
    sh = math.sqrt(0.5 * (1.0 - c))
    return math.sqrt(0.5 * (1.0 + c)), (sh if s >= 0.0 else -sh)


def _unit3(v: tuple[float, float, float]) -> tuple[float, float, float] | None:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if not n > 0.0 or not math.isfinite(n):
        return None
    return v[0] / n, v[1] / n, v[2] / n


def _tilt(a: tuple[float, float, float]) -> Quat:
    """q_e q_r from a unit specific-force vector (eq. 21-32, ENU/FLU signs)."""
    sin_t = min(1.0, max(-1.0, -a[0]))
    cos_t = math.sqrt(max(0.0, 1.0 - sin_t * sin_t))
    ce, se = _half(sin_t, cos_t)
    if cos_t > 1e-12:
        sin_r, cos_r = a[1] / cos_t, a[2] / cos_t
    else:
        sin_r, cos_r = 0.0, 1.0
    cr, sr = _half(sin_r, cos_r)
    # q_e = (ce, 0, se, 0), q_r = (cr, sr, 0, 0): their product, expanded
    return (ce * cr, ce * sr, se * cr, -se * sr)


def _yaw_from_mag(
    q_t: Quat, m: tuple[float, float, float], n_ref: tuple[float, float, float]
) -> Quat | None:
    """q_a from the levelled magnetometer (eq. 33-38), or None if it has no horizontal part."""
    mx, my, _ = quat_rotate(q_t, m)
    nm = math.hypot(mx, my)
    nn = math.hypot(n_ref[0], n_ref[1])
    if nm < 1e-9 or nn < 1e-12:
        return None
    mx, my = mx / nm, my / nm
    nx, ny = n_ref[0] / nn, n_ref[1] / nn
    ca, sa = _half(mx * ny - my * nx, mx * nx + my * ny)
    return (ca, 0.0, 0.0, sa)


def _yaw_from_prev(q_t: Quat, q_prev: Quat | None) -> Quat:
    """The rotation about world z closest to q_prev q_t* (its twist), or identity."""
    if q_prev is None:
        return (1.0, 0.0, 0.0, 0.0)
    d = quat_mul(q_prev, (q_t[0], -q_t[1], -q_t[2], -q_t[3]))
    n = math.hypot(d[0], d[3])
    if n < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    s = 1.0 if d[0] >= 0.0 else -1.0
    return (s * d[0] / n, 0.0, 0.0, s * d[3] / n)


def fqa_tuple(
    a: tuple[float, float, float],
    m: tuple[float, float, float] | None = None,
    q_prev: Quat | None = None,
    mag_ref: tuple[float, float, float] = MAG_NORTH_ENU,
) -> Quat | None:
    """FQA on plain floats (the streaming path); None when the accelerometer is unusable."""
    au = _unit3(a)
    if au is None:
        return None
    mu = _unit3(m) if m is not None else None
    offset = math.sqrt(max(0.0, 1.0 - au[0] * au[0])) < SINGULAR_COS
    if offset:
        # Singularity avoidance: run FQA in b' (v_b' = R_off v_b), then q_w_b = q_w_b' q_off.
        au = quat_rotate(Q_OFFSET, au)
        mu = quat_rotate(Q_OFFSET, mu) if mu is not None else None
        if q_prev is not None:
            q_prev = quat_mul(q_prev, (Q_OFFSET[0], -Q_OFFSET[1], -Q_OFFSET[2], -Q_OFFSET[3]))
    q_t = _tilt(au)
    q_a = _yaw_from_mag(q_t, mu, mag_ref) if mu is not None else None
    if q_a is None:
        q_a = _yaw_from_prev(q_t, q_prev)
    q = quat_mul(q_a, q_t)  # eq. 40: q = q_a q_e q_r
    if offset:
        q = quat_mul(q, Q_OFFSET)
    return q


def fqa(
    accel_m_s2: ArrayLike,
    mag_t: ArrayLike | None = None,
    q_prev: ArrayLike | None = None,
    mag_ref: ArrayLike = MAG_NORTH_ENU,
) -> FloatArray:
    """Orientation [w, x, y, z] of the FLU sensor in ENU from one accel (+ mag) sample.

    ``mag_ref`` is the reference field (any scale, ENU; only its horizontal part is
    used).  Without ``mag_t`` (or with a vertical field) the yaw comes from
    ``q_prev``, or 0.  Raises ValueError when the accelerometer vector is zero or
    not finite.
    """
    a = np.asarray(accel_m_s2, dtype=float).reshape(3)
    m = None if mag_t is None else np.asarray(mag_t, dtype=float).reshape(3)
    qp = None if q_prev is None else np.asarray(q_prev, dtype=float).reshape(4)
    ref = np.asarray(mag_ref, dtype=float).reshape(3)
    q = fqa_tuple(
        (float(a[0]), float(a[1]), float(a[2])),
        None if m is None else (float(m[0]), float(m[1]), float(m[2])),
        None if qp is None else (float(qp[0]), float(qp[1]), float(qp[2]), float(qp[3])),
        (float(ref[0]), float(ref[1]), float(ref[2])),
    )
    if q is None:
        raise ValueError("FQA needs a finite, non-zero accelerometer vector")
    return np.array(q)


def fqa_batch(
    accel_m_s2: ArrayLike, mag_t: ArrayLike | None = None, mag_ref: ArrayLike = MAG_NORTH_ENU
) -> FloatArray:
    """FQA for every row of (N, 3) arrays (yaw 0 without magnetometer); (N, 4)."""
    a = np.asarray(accel_m_s2, dtype=float).reshape(-1, 3)
    m = None if mag_t is None else np.asarray(mag_t, dtype=float).reshape(-1, 3)
    ref = tuple(float(x) for x in np.asarray(mag_ref, dtype=float).reshape(3))
    out = np.empty((a.shape[0], 4))
    for i in range(a.shape[0]):
        ai = (float(a[i, 0]), float(a[i, 1]), float(a[i, 2]))
        mi = None if m is None else (float(m[i, 0]), float(m[i, 1]), float(m[i, 2]))
        q = fqa_tuple(ai, mi, None, ref)  # type: ignore[arg-type]
        out[i] = np.nan if q is None else q
    return out
