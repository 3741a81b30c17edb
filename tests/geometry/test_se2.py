from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from freewalk.geometry import (
    se2_apply,
    se2_compose,
    se2_from_matrix,
    se2_inverse,
    se2_matrix,
    se2_relative,
    wrap_angle,
)

coord = st.floats(-100, 100, allow_nan=False)
ang = st.floats(-10, 10, allow_nan=False)
pose = st.tuples(coord, coord, ang).map(lambda t: np.array(t))


@given(pose, pose)
def test_compose_matches_matrix_product(a: np.ndarray, b: np.ndarray) -> None:
    got = se2_compose(a, b)
    want = se2_from_matrix(se2_matrix(a) @ se2_matrix(b))
    assert np.allclose(got[:2], want[:2], atol=1e-9)
    assert abs(wrap_angle(got[2] - want[2])) < 1e-9


@given(pose)
def test_inverse_composes_to_identity(a: np.ndarray) -> None:
    e = se2_compose(a, se2_inverse(a))
    assert np.allclose(e, 0.0, atol=1e-9)


@given(pose, pose)
def test_relative_then_compose_recovers(a: np.ndarray, b: np.ndarray) -> None:
    rel = se2_relative(a, b)
    back = se2_compose(a, rel)
    assert np.allclose(back[:2], b[:2], atol=1e-7)
    assert abs(wrap_angle(back[2] - b[2])) < 1e-9


def test_apply_known_transform() -> None:
    T = np.array([1.0, 2.0, np.pi / 2])
    assert np.allclose(se2_apply(T, [[1.0, 0.0]]), [[1.0, 3.0]])


def test_batch_compose() -> None:
    a = np.array([[0, 0, 0], [1, 0, np.pi]], dtype=float)
    b = np.array([[1, 0, 0], [1, 0, 0]], dtype=float)
    assert np.allclose(se2_compose(a, b)[:, :2], [[1, 0], [0, 0]])


@given(st.floats(-1e3, 1e3, allow_nan=False))
def test_wrap_range(a: float) -> None:
    w = wrap_angle(a)
    assert -np.pi <= w < np.pi
    assert np.isclose(np.cos(w), np.cos(a), atol=1e-6)
