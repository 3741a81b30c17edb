"""The gtsam pose graph: a drifted square closes with one loop edge; a wrong loop is bounded."""

from __future__ import annotations

import numpy as np
import pytest

from freewalk.geometry.se2 import se2_compose, se2_relative
from freewalk.mapping.posegraph import PoseGraph

pytest.importorskip("gtsam")
SIG = np.array([0.02, 0.02, 0.01])


def _square(drift_rad: float) -> tuple[PoseGraph, np.ndarray]:
    truth = [np.zeros(3)]
    step = np.array([1.0, 0.0, 0.0])
    for k in range(1, 16):
        truth.append(
            se2_compose(truth[-1], step + (np.array([0, 0, np.pi / 2]) if k % 4 == 0 else 0))
        )
    T = np.array(truth)
    g = PoseGraph()
    est = [np.zeros(3)]
    for k in range(1, len(T)):
        meas = se2_relative(T[k - 1], T[k]) + np.array([0.0, 0.0, drift_rad])
        est.append(se2_compose(est[-1], meas))
    for p in est:
        g.add_node(p)
    for k in range(1, len(T)):
        g.add_edge(k - 1, k, se2_relative(T[k - 1], T[k]) + np.array([0.0, 0.0, drift_rad]), SIG)
    return g, T


def test_loop_edge_pulls_the_drifted_square_closed() -> None:
    """A loop a few sigmas from the drifted estimate (loops are closed as soon as seen)."""
    g, T = _square(0.003)
    before = np.hypot(*(np.array(g.poses)[-1, :2] - T[-1, :2]))
    g.add_edge(0, len(T) - 1, se2_relative(T[0], T[-1]), np.array([0.05, 0.05, 0.02]), loop=True)
    P = g.optimize()
    after = np.hypot(*(P[-1, :2] - T[-1, :2]))
    assert g.n_loops == 1
    assert after < 0.3 * before
    np.testing.assert_allclose(P[0], 0.0, atol=1e-6)  # node 0 is held


def test_a_wrong_loop_is_bounded_by_the_kernel() -> None:
    g, T = _square(0.0)
    g.add_edge(0, 8, np.array([5.0, 5.0, 1.0]), np.array([0.02, 0.02, 0.005]), loop=True)
    P = g.optimize()
    # the kernel leaves the consistent chain nearly where it was
    assert float(np.max(np.hypot(*(P[:, :2] - T[:, :2]).T))) < 0.5
