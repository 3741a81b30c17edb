"""Horn's closed-form absolute orientation with unit quaternions (dissertation eq. 3.1-3.9).

Given corresponding point sets A (source) and B (target), the rotation q and the
translation d that minimise sum_k |q a_k q* + d - b_k|^2 are

1. the centroids a_bar, b_bar of A and B                                  (eq. 3.3)
2. the centred sets A', B'                                                (eq. 3.4)
3. M = sum_k a'_k b'_k^T, the 3x3 cross-covariance with entries S_xy ...  (eq. 3.5-3.6)
4. the symmetric 4x4 matrix N built from the sums/differences of M        (eq. 3.7)
5. q = the eigenvector of N for its most positive eigenvalue              (eq. 3.8)
6. d = b_bar - q a_bar q*                                                 (eq. 3.9)

Horn, "Closed-form solution of absolute orientation using unit quaternions",
JOSA A 4(4), 1987 (the dissertation's ref. [53]).  The planar points are embedded
with z = 0, so q is a rotation about z and the result is the SE(2) pose
T_target_source = [x, y, yaw].  Optional per-pair weights generalise the sums.
The solution is exact (to round-off) for noise-free corresponding pairs.  For planar
points ``horn_align`` evaluates the eigenvector of N's (w, z) block in closed form,
yaw = atan2(S_xy - S_yx, S_xx + S_yy); the tests check it against the 4x4 eigenproblem.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray
from freewalk.errors import MatchError
from freewalk.geometry.quaternion import q_rotate


def horn_quaternion(
    source_xyz: ArrayLike,
    target_xyz: ArrayLike,
    weights: ArrayLike | None = None,
    about_z_only: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """The rotation q ([w,x,y,z]) and translation d that map source onto target (eq. 3.1-3.9).

    ``about_z_only`` restricts q to rotations about z (planar scans): the eigenvector is
    taken in N's (w, z) block, so a degenerate (collinear) planar set can never come out
    as a 180-degree flip about an in-plane axis.
    """
    a = np.asarray(source_xyz, dtype=float)
    b = np.asarray(target_xyz, dtype=float)
    if a.ndim != 2 or a.shape != b.shape or a.shape[1] != 3:
        raise MatchError(
            f"Horn alignment needs two (N, 3) arrays of equal shape, got {a.shape} and {b.shape}"
        )
    w = np.ones(len(a)) if weights is None else np.asarray(weights, dtype=float)
    if len(a) < 2 or w.shape != (len(a),) or not np.all(w >= 0) or w.sum() <= 0:
        raise MatchError(
            f"Horn alignment needs >= 2 pairs with non-negative weights, got {len(a)} pairs"
        )
    w = w / w.sum()
    # centroids (eq. 3.3) and centred sets (eq. 3.4)
    a_bar = w @ a
    b_bar = w @ b
    a_c = a - a_bar
    b_c = b - b_bar
    # M = sum a'_k b'_k^T (eq. 3.5-3.6)
    M = (a_c * w[:, None]).T @ b_c
    (sxx, sxy, sxz), (syx, syy, syz), (szx, szy, szz) = M
    # the symmetric 4x4 N (eq. 3.7)
    N = np.array(
        [
            [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
            [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
            [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
            [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
        ]
    )
    # q = eigenvector of the most positive eigenvalue (eq. 3.8)
    if about_z_only:
        _, v2 = np.linalg.eigh(N[np.ix_([0, 3], [0, 3])])
        q = np.array([v2[0, -1], 0.0, 0.0, v2[1, -1]])
    else:
        _, vecs = np.linalg.eigh(N)
        q = vecs[:, -1]
    q = q / np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    # d = b_bar - rotated_by_q(a_bar) (eq. 3.9)
    d = b_bar - q_rotate(q, a_bar)
    return q, d


def horn_align(
    source_xy: ArrayLike, target_xy: ArrayLike, weights: ArrayLike | None = None
) -> FloatArray:
    """T_target_source [x, y, yaw] that best maps the source pairs onto the target pairs.

    ``source_xy[k]`` corresponds with ``target_xy[k]``; both (N, 2), N >= 2.
    Raises MatchError for mismatched shapes or fewer than two pairs.
    """
    a = np.asarray(source_xy, dtype=float)
    b = np.asarray(target_xy, dtype=float)
    if a.ndim != 2 or a.shape != b.shape or a.shape[1] != 2:
        raise MatchError(
            f"Horn alignment needs two (N, 2) arrays of equal shape, got {a.shape} and {b.shape}"
        )
    if len(a) < 2:
        raise MatchError(f"Horn alignment needs >= 2 pairs, got {len(a)}")
    if weights is not None:
        zeros = np.zeros((len(a), 1))
        q, d = horn_quaternion(
            np.hstack([a, zeros]), np.hstack([b, zeros]), weights, about_z_only=True
        )
        yaw = float(
            np.arctan2(np.sin(2.0 * np.arctan2(q[3], q[0])), np.cos(2.0 * np.arctan2(q[3], q[0])))
        )
        return np.array([d[0], d[1], yaw])
    # centroids (eq. 3.3) and the planar sums of M (eq. 3.5-3.6)
    a_bar = a.mean(axis=0)
    b_bar = b.mean(axis=0)
    a_c = a - a_bar
    b_c = b - b_bar
    sxx = float(a_c[:, 0] @ b_c[:, 0])
    syy = float(a_c[:, 1] @ b_c[:, 1])
    sxy = float(a_c[:, 0] @ b_c[:, 1])
    syx = float(a_c[:, 1] @ b_c[:, 0])
    # with z = 0, N (eq. 3.7) restricted to (w, z) is [[Sxx+Syy, Sxy-Syx], [Sxy-Syx, -(Sxx+Syy)]];
    # its top eigenvector (eq. 3.8) is q = [cos(yaw/2), 0, 0, sin(yaw/2)] with
    yaw = float(np.arctan2(sxy - syx, sxx + syy))
    # d = b_bar - R(yaw) a_bar (eq. 3.9)
    c, s = np.cos(yaw), np.sin(yaw)
    d = b_bar - np.array([c * a_bar[0] - s * a_bar[1], s * a_bar[0] + c * a_bar[1]])
    return np.array([d[0], d[1], yaw])
