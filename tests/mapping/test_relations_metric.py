"""The relations metric against seeded synthetic truth, the mounting, unmatched stamps."""

from __future__ import annotations

import numpy as np
import pytest

from freewalk.errors import InputError
from freewalk.geometry.se2 import se2_compose, se2_inverse, se2_relative
from freewalk.mapping.relations import match_stamps, relation_errors


def _walk(n: int = 200, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    steps = np.column_stack(
        [rng.uniform(0.0, 0.2, n), rng.normal(0, 0.02, n), rng.normal(0, 0.05, n)]
    )
    P = np.zeros((n, 3))
    for i in range(1, n):
        P[i] = se2_compose(P[i - 1], steps[i])
    return 100.0 + 0.2 * np.arange(n), P


def _relations(t: np.ndarray, P: np.ndarray, k: int = 60, seed: int = 1) -> tuple:
    rng = np.random.default_rng(seed)
    i = rng.integers(0, len(t) - 10, k)
    j = i + rng.integers(1, 10, k)
    return t[i], t[j], se2_relative(P[i], P[j])


def test_exact_trajectory_scores_zero() -> None:
    t, P = _walk()
    t1, t2, rel = _relations(t, P)
    e = relation_errors(t, P, t1, t2, rel)
    assert e.scored == e.total == 60
    assert e.trans_mean_m < 1e-9 and e.rot_mean_deg < 1e-7


def test_known_error_and_global_frame_invariance() -> None:
    t, P = _walk()
    t1, t2, rel = _relations(t, P)
    # a rigidly moved trajectory scores the same (relations are relative)
    moved = se2_compose(np.array([5.0, -3.0, 1.0]), P)
    assert relation_errors(t, moved, t1, t2, rel).trans_mean_m < 1e-9
    # relations off by a known error: e = rel_true^-1 * est = bump
    bump = np.array([0.1, 0.0, np.radians(2.0)])
    e = relation_errors(t, P, t1, t2, se2_compose(rel, se2_inverse(bump)))
    assert e.trans_mean_m == pytest.approx(0.1, abs=1e-9)
    assert e.rot_mean_deg == pytest.approx(2.0, abs=1e-7)
    assert e.trans_std_m == pytest.approx(0.0, abs=1e-9)
    assert e.over(0.05) == 60 and e.over(1.0) == 0


def test_laser_mounting_is_removed() -> None:
    t, P_base = _walk()
    T_base_laser = np.array([0.3, 0.05, 0.1])
    P_laser = se2_compose(P_base, T_base_laser)
    t1, t2, rel = _relations(t, P_base)
    assert relation_errors(t, P_laser, t1, t2, rel, T_base_laser).trans_mean_m < 1e-9
    # without the mounting the laser's turn moves it: a visible error
    assert relation_errors(t, P_laser, t1, t2, rel).trans_mean_m > 1e-3


def test_unmatched_stamps_counted_then_error() -> None:
    t, P = _walk()
    t1, t2, rel = _relations(t, P)
    t1 = t1.copy()
    t1[:5] += 0.05  # 50 ms off: not the same scan
    e = relation_errors(t, P, t1, t2, rel)
    assert e.scored == 55 and e.unmatched == 5
    with pytest.raises(InputError, match="none of the 60 relations"):
        relation_errors(t + 1000.0, P, t1, t2, rel)


def test_match_stamps_nearest() -> None:
    t = np.array([0.0, 1.0, 2.0])
    got = match_stamps(t, np.array([-0.0005, 0.9996, 1.6, 2.0008, 5.0]), 1e-3)
    assert got.tolist() == [0, 1, -1, 2, -1]
