"""The three merge rules and pose chaining (eq. 3.10-3.11)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from freewalk.geometry.quaternion import q_from_euler, q_yaw
from freewalk.geometry.se2 import se2_compose, se2_inverse
from freewalk.mapping.chain import D0, Q0, chain_pose, chain_quaternion
from freewalk.mapping.merge import MergeConfig, merge_point_maps

VIEW = (-np.pi / 2, np.pi / 2)  # a 180-degree scan looking along +x


def test_three_rules() -> None:
    old = np.array([[2.0, 0.0], [0.0, 2.0], [-2.0, 0.0], [-1.0, -1.0], [30.0, 1.0]])
    new = np.array([[1.0, 0.5], [1.5, -0.5]])
    merged = merge_point_maps(old, new, np.zeros(3), VIEW)
    # rule 1: every new point is kept, first
    assert np.array_equal(merged[:2], new)
    # rule 2: old points inside the view (+x half plane, incl. the far one) are gone
    # rule 3: old points behind the sensor are kept
    assert merged[2:].tolist() == [[-2.0, 0.0], [-1.0, -1.0]]


def test_rules_follow_the_new_pose_and_options() -> None:
    old = np.array([[2.0, 0.0], [-2.0, 0.0], [40.0, 0.0]])
    # the sensor turned around (yaw pi): now the -x points are in view
    merged = merge_point_maps(old, np.zeros((0, 2)), np.array([0.0, 0.0, np.pi]), VIEW)
    assert merged.tolist() == [[2.0, 0.0], [40.0, 0.0]]
    # ours: only discard what the scanner can see, forget what is far away
    cfg = MergeConfig(discard_within_m=30.0, keep_radius_m=35.0)
    merged = merge_point_maps(old, np.zeros((0, 2)), np.zeros(3), VIEW, cfg)
    assert merged.tolist() == [[-2.0, 0.0]]


@given(
    seq=st.lists(
        st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-0.6, 0.6)), min_size=1, max_size=15
    )
)
@settings(max_examples=40, deadline=None)
def test_eq_3_10_quaternion_chain_equals_se2_chain(seq: list[tuple[float, float, float]]) -> None:
    Q, D = Q0.copy(), D0.copy()
    T = np.zeros(3)
    T_true = np.zeros(3)
    for step in seq:
        T_prev_new = np.array(step)  # the true sensor motion
        T_true = se2_compose(T_true, T_prev_new)
        T_new_prev = se2_inverse(T_prev_new)  # what the match returns: old -> new frame
        q_k = q_from_euler(0.0, 0.0, float(T_new_prev[2]))
        d_k = np.array([T_new_prev[0], T_new_prev[1], 0.0])
        Q, D = chain_quaternion(Q, D, q_k, d_k)
        T = chain_pose(T, T_new_prev)
    assert np.allclose(T, T_true, atol=1e-9)
    assert np.allclose(D[:2], T_true[:2], atol=1e-9) and abs(D[2]) < 1e-12
    assert abs(np.angle(np.exp(1j * (q_yaw(Q) - T_true[2])))) < 1e-9
