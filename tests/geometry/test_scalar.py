"""The plain-float twins in geometry.scalar equal the numpy operations they stand for."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from freewalk.geometry import scalar
from freewalk.geometry.quaternion import q_conj, q_mul, q_rotate
from freewalk.geometry.se2 import se2_compose, se2_inverse

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
angle = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


@st.composite
def unit_quats(draw: st.DrawFn) -> tuple[float, float, float, float]:
    v = np.array([draw(st.floats(-1, 1)) for _ in range(4)])
    n = float(np.linalg.norm(v))
    if n < 1e-3:
        return (1.0, 0.0, 0.0, 0.0)
    w, x, y, z = (v / n).tolist()
    return (w, x, y, z)


@settings(max_examples=200, deadline=None)
@given(unit_quats(), unit_quats())
def test_quat_mul_matches_numpy(p: scalar.Quat, q: scalar.Quat) -> None:
    np.testing.assert_allclose(scalar.quat_mul(p, q), q_mul(p, q), atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(unit_quats(), finite, finite, finite)
def test_quat_rotate_matches_numpy(q: scalar.Quat, x: float, y: float, z: float) -> None:
    v = (x, y, z)
    np.testing.assert_allclose(scalar.quat_rotate(q, v), q_rotate(q, v), atol=1e-9)
    np.testing.assert_allclose(scalar.quat_rotate_inv(q, v), q_rotate(q_conj(q), v), atol=1e-9)


def _same_pose(a: tuple[float, float, float], b: np.ndarray) -> None:
    np.testing.assert_allclose(a[:2], b[:2], atol=1e-9)
    assert abs(math.remainder(a[2] - float(b[2]), 2 * math.pi)) < 1e-9


@settings(max_examples=200, deadline=None)
@given(finite, finite, angle, finite, finite, angle)
def test_se2_matches_numpy(
    ax: float, ay: float, at: float, bx: float, by: float, bt: float
) -> None:
    a, b = (ax, ay, at), (bx, by, bt)
    _same_pose(scalar.se2_compose(a, b), se2_compose(a, b))
    _same_pose(scalar.se2_inverse(a), se2_inverse(a))
    assert -math.pi <= scalar.se2_compose(a, b)[2] <= math.pi
