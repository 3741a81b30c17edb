"""Conversions between the dissertation's / the IMUs' NED-FRD frames and our ENU-FLU ones.

Only sensors/ and logs/ call these, where the data enters (docs/conventions.md):
world vectors NED -> ENU are (y, x, -z); body vectors FRD -> FLU are (x, -y, -z);
R_enu_flu = P @ R_ned_frd @ D with P = [[0,1,0],[1,0,0],[0,0,-1]], D = diag(1,-1,-1).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray
from freewalk.geometry.quaternion import q_from_matrix, q_to_matrix

P_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
D_FRD_FLU = np.diag([1.0, -1.0, -1.0])


def ned_to_enu(v_ned: ArrayLike) -> FloatArray:
    """World vector(s) (..., 3) from NED to ENU: (y, x, -z). Its own inverse."""
    v = np.asarray(v_ned, dtype=float)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def frd_to_flu(v_frd: ArrayLike) -> FloatArray:
    """Body vector(s) (..., 3) from FRD to FLU: (x, -y, -z). Its own inverse."""
    v = np.asarray(v_frd, dtype=float)
    return np.stack([v[..., 0], -v[..., 1], -v[..., 2]], axis=-1)


enu_to_ned = ned_to_enu
flu_to_frd = frd_to_flu


def R_enu_flu_from_ned_frd(R_ned_frd: ArrayLike) -> FloatArray:
    """The body-to-world rotation re-expressed: P @ R_ned_frd @ D."""
    return P_ENU_NED @ np.asarray(R_ned_frd, dtype=float) @ D_FRD_FLU


def q_enu_flu_from_ned_frd(q_ned_frd: ArrayLike) -> FloatArray:
    """The same conversion for a quaternion [w, x, y, z]."""
    return q_from_matrix(R_enu_flu_from_ned_frd(q_to_matrix(q_ned_frd)))


def yaw_enu_from_ned(yaw_ned_rad: float) -> float:
    """A heading measured clockwise from north -> counter-clockwise from east: pi/2 - psi."""
    return float(np.pi / 2 - yaw_ned_rad)
