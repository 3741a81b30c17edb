"""Pose chaining of the real-time cycle (dissertation eq. 3.10-3.11).

In cycle k the old scan (held in the previous sensor frame k-1) is matched with
the new scan: the match is the rotation q_k and translation d_k that move the old
scan into the new sensor frame, i.e. T_k_(k-1) = (q_k, d_k).  The sensor's pose in
the initial frame then follows as

    Q_k = Q_(k-1) q_k*,            D_k = Q_k (-d_k) Q_k* + D_(k-1)          (eq. 3.10)
    Q_0 = [1, 0, 0, 0],            D_0 = (0, 0, 0)                          (eq. 3.11)

(the conjugate is where the OCR of eq. 3.10 is ambiguous; for planar motion the
quaternions commute, so q_k* Q_(k-1) = Q_(k-1) q_k*).  This is exactly the SE(2)
chain T_0_k = T_0_(k-1) * inverse(T_k_(k-1)), which ``chain_pose`` computes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray
from freewalk.geometry.quaternion import q_conj, q_mul, q_rotate
from freewalk.geometry.se2 import se2_compose, se2_inverse

Q0 = np.array([1.0, 0.0, 0.0, 0.0])  # (eq. 3.11)
D0 = np.zeros(3)  # (eq. 3.11)


def chain_quaternion(
    Q_prev: ArrayLike, D_prev: ArrayLike, q_k: ArrayLike, d_k: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """(Q_k, D_k) from (Q_(k-1), D_(k-1)) and the cycle's match (q_k, d_k) (eq. 3.10)."""
    Q = q_mul(np.asarray(Q_prev, dtype=float), q_conj(np.asarray(q_k, dtype=float)))
    D = q_rotate(Q, -np.asarray(d_k, dtype=float)) + np.asarray(D_prev, dtype=float)
    return Q / np.linalg.norm(Q), D


def chain_pose(T_0_prev: ArrayLike, T_new_prev: ArrayLike) -> FloatArray:
    """T_0_new = T_0_prev * inverse(T_new_prev): eq. 3.10 for planar poses [x, y, yaw]."""
    return se2_compose(T_0_prev, se2_inverse(T_new_prev))
