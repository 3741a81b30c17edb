"""Trajectory metrics: ATE after SE(2) alignment, relative errors, end-point error."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from freewalk.geometry.se2 import se2_compose
from freewalk.mapping.metrics import (
    ErrorStats,
    align_se2,
    ate,
    distance_pairs,
    end_point_error,
    evaluate,
    relative_errors,
    step_pairs,
)


def _walk(n: int = 60, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    steps = np.column_stack([np.full(n - 1, 0.5), np.zeros(n - 1), rng.normal(0, 0.2, n - 1)])
    poses = [np.zeros(3)]
    for s in steps:
        poses.append(se2_compose(poses[-1], s))
    return np.array(poses)


@given(x=st.floats(-50, 50), y=st.floats(-50, 50), yaw=st.floats(-3.1, 3.1))
@settings(max_examples=30, deadline=None)
def test_rigidly_moved_copy_has_zero_error(x: float, y: float, yaw: float) -> None:
    ref = _walk()
    est = se2_compose(np.array([x, y, yaw])[None, :], ref)
    e = evaluate(est, ref)
    assert e.ate_m.rmse < 1e-8
    assert e.rel_step_m.max < 1e-8 and e.rel_step_rad.max < 1e-8
    assert e.rel_metre_m.max < 1e-8 and e.end_point_m < 1e-8


def test_known_errors() -> None:
    ref = np.column_stack([np.arange(11.0), np.zeros(11), np.zeros(11)])
    est = ref.copy()
    est[:, 0] *= 1.1  # 10 % too long: every 1 m step is 0.1 m off
    t, r = relative_errors(est, ref, step_pairs(11))
    assert np.allclose(t, 0.1) and np.allclose(r, 0.0)
    assert end_point_error(est, ref) == pytest.approx(1.0)
    # a constant offset in y vanishes after alignment
    est2 = ref.copy()
    est2[:, 1] += 3.0
    assert ate(est2, ref).rmse < 1e-9
    assert np.allclose(align_se2(est2, ref), [0.0, -3.0, 0.0], atol=1e-9)


def test_distance_pairs() -> None:
    ref = np.column_stack([np.arange(0, 3.01, 0.25), np.zeros(13), np.zeros(13)])
    pairs = distance_pairs(ref, 1.0)
    assert pairs[0].tolist() == [0, 4]
    assert len(pairs) == 9


def test_stats() -> None:
    s = ErrorStats.of([1.0, 2.0, 3.0, 4.0])
    assert s.mean == 2.5 and s.max == 4.0 and s.rmse == pytest.approx(np.sqrt(7.5))
    assert ErrorStats.of([]).n == 0
    with pytest.raises(ValueError):
        ate(np.zeros((3, 3)), np.zeros((4, 3)))
