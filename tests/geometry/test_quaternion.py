from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from freewalk.geometry.frames import (
    R_enu_flu_from_ned_frd,
    frd_to_flu,
    ned_to_enu,
    q_enu_flu_from_ned_frd,
    yaw_enu_from_ned,
)
from freewalk.geometry.quaternion import (
    q_angle_between,
    q_conj,
    q_from_axis_angle,
    q_from_euler,
    q_from_matrix,
    q_from_rotvec,
    q_from_xyzw,
    q_mul,
    q_rotate,
    q_to_euler,
    q_to_matrix,
    q_xyzw,
)

unit = (
    st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4)
    .filter(lambda v: np.linalg.norm(v) > 0.1)
    .map(lambda v: np.array(v) / np.linalg.norm(v))
)


@given(unit, unit)
def test_product_is_composition(p: np.ndarray, q: np.ndarray) -> None:
    assert np.allclose(q_to_matrix(q_mul(p, q)), q_to_matrix(p) @ q_to_matrix(q), atol=1e-9)


@given(unit)
def test_matrix_round_trip(q: np.ndarray) -> None:
    assert q_angle_between(q_from_matrix(q_to_matrix(q)), q) < 1e-6


@given(unit)
def test_conjugate_inverts(q: np.ndarray) -> None:
    assert np.allclose(q_mul(q, q_conj(q)), [1, 0, 0, 0], atol=1e-9)


def test_yaw_is_counter_clockwise_about_up() -> None:
    q = q_from_axis_angle([0, 0, 1], np.pi / 2)
    assert np.allclose(q_rotate(q, [1, 0, 0]), [0, 1, 0], atol=1e-12)
    assert np.allclose(q_to_euler(q), [0, 0, np.pi / 2])


@given(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_euler_round_trip(r: float, p: float, y: float) -> None:
    assert np.allclose(q_to_euler(q_from_euler(r, p, y)), [r, p, y], atol=1e-7)


def test_positive_pitch_turns_nose_down() -> None:
    q = q_from_euler(0.0, np.radians(30), 0.0)
    assert q_rotate(q, [1, 0, 0])[2] < 0


def test_rotvec_small_and_large() -> None:
    assert np.allclose(q_from_rotvec([0, 0, 0]), [1, 0, 0, 0])
    assert np.allclose(q_from_rotvec([0, 0, np.pi]), [0, 0, 0, 1], atol=1e-12)


def test_ros_order_round_trip() -> None:
    q = np.array([0.1, 0.2, 0.3, 0.9])
    assert np.allclose(q_from_xyzw(q_xyzw(q)), q)
    assert np.allclose(q_xyzw(q), [0.2, 0.3, 0.9, 0.1])


def test_ned_frd_conversions() -> None:
    # North in NED is +y (north) in ENU; down is -z.
    assert np.allclose(ned_to_enu([1, 0, 0]), [0, 1, 0])
    assert np.allclose(ned_to_enu([0, 0, 1]), [0, 0, -1])
    assert np.allclose(frd_to_flu([0, 1, 1]), [0, -1, -1])
    # A body heading 90 deg in NED (east) heads 0 rad in ENU (east).
    R_ned = q_to_matrix(q_from_axis_angle([0, 0, 1], np.pi / 2))
    R_enu = R_enu_flu_from_ned_frd(R_ned)
    assert np.allclose(R_enu @ [1, 0, 0], [1, 0, 0], atol=1e-12)
    assert np.isclose(yaw_enu_from_ned(np.pi / 2), 0.0)
    q = q_enu_flu_from_ned_frd(q_from_matrix(R_ned))
    assert np.allclose(q_to_matrix(q), R_enu, atol=1e-9)


@given(unit, st.lists(st.floats(-5, 5), min_size=3, max_size=3))
def test_vector_conversion_consistent_with_rotation(q: np.ndarray, v: list[float]) -> None:
    # R_enu_flu v_flu == ned_to_enu(R_ned_frd v_frd) for v_flu = frd_to_flu(v_frd).
    R = q_to_matrix(q)
    v_frd = np.array(v)
    assert np.allclose(R_enu_flu_from_ned_frd(R) @ frd_to_flu(v_frd), ned_to_enu(R @ v_frd))
