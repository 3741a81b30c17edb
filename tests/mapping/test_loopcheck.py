"""Loop-closure robustness: the drift gate, pairwise consistency, GNC, the sensor-centred search."""

from __future__ import annotations

import numpy as np
import pytest

from freewalk.geometry.se2 import se2_apply, se2_compose, se2_relative
from freewalk.mapping.loopcheck import ConsistencyConfig, LoopFilter, cycle, max_clique
from freewalk.mapping.loops import LoopEdge
from freewalk.mapping.posegraph import PoseGraph
from freewalk.mapping.search import CoarseSearchConfig, coarse_search_about_sensor

pytest.importorskip("gtsam")
SIG = np.array([0.02, 0.02, np.deg2rad(0.5)])
LOOP_SIG = (0.05, 0.05, np.deg2rad(1.0))


def _laps(n_laps: int = 2, drift_rad: float = 0.002) -> tuple[PoseGraph, np.ndarray]:
    """A 4 m square walked in 0.5 m steps, the odometry turning drift_rad too much a step."""
    truth = [np.zeros(3)]
    for k in range(1, 32 * n_laps):
        turn = np.pi / 2 if k % 8 == 0 else 0.0
        truth.append(se2_compose(truth[-1], [0.5, 0.0, turn]))
    T = np.array(truth)
    g = PoseGraph()
    g.add_node(T[0])
    for k in range(1, len(T)):
        meas = se2_relative(T[k - 1], T[k]) + np.array([0.0, 0.0, drift_rad])
        g.add_node(se2_compose(g.poses[-1], meas))
        g.add_edge(k - 1, k, meas, SIG)
    return g, T


def _loop(T: np.ndarray, j: int, k: int, error: tuple[float, float, float] = (0, 0, 0)) -> LoopEdge:
    return LoopEdge(j, k, se2_compose(se2_relative(T[j], T[k]), error), 0.9, 0.02)


def test_a_consistent_pair_of_true_closures_is_accepted_together() -> None:
    g, T = _laps()
    f = LoopFilter(ConsistencyConfig(), LOOP_SIG)
    assert f.offer(_loop(T, 3, 35), g.poses, g.relative_covariance) == []  # waits for support
    added = f.offer(_loop(T, 4, 36), g.poses, g.relative_covariance)
    assert [(lp.j, lp.k) for lp in added] == [(4, 36), (3, 35)]
    assert f.stats.accepted == 2 and f.stats.gated_out == 0


def test_a_planted_wrong_closure_far_beyond_the_drift_is_gated_out() -> None:
    g, T = _laps()
    f = LoopFilter(ConsistencyConfig(), LOOP_SIG)
    # a repeated room 1.5 m away: the scans would fit, the graph's drift cannot explain it
    assert f.offer(_loop(T, 3, 35, (1.5, 0.0, 0.0)), g.poses, g.relative_covariance) == []
    assert f.stats.gated_out == 1
    assert f.stats.gate_chi2[-1] > ConsistencyConfig().gate_chi2


def test_a_wrong_closure_inside_the_gate_finds_no_consistent_partner() -> None:
    """0.4 m off: within the gate of a lap's drift, but it contradicts the true ones."""
    g, T = _laps()
    f = LoopFilter(ConsistencyConfig(), LOOP_SIG)
    wrong = _loop(T, 3, 35, (0.0, 0.4, 0.0))
    assert f.offer(wrong, g.poses, g.relative_covariance) == []
    assert f.stats.gated_out == 0  # the gate alone would have let it in
    added = f.offer(_loop(T, 4, 36), g.poses, g.relative_covariance)
    assert added == []  # the true one is not consistent with the wrong one: both wait
    added = f.offer(_loop(T, 5, 37), g.poses, g.relative_covariance)
    assert {(lp.j, lp.k) for lp in added} == {(4, 36), (5, 37)}  # the true pair, not the wrong
    f.expire(37 + ConsistencyConfig().window + 1)
    assert f.stats.unsupported == 1  # the wrong one expired unsupported


def test_the_cycle_of_two_true_closures_is_near_identity_and_a_wrong_one_is_not() -> None:
    g, T = _laps(drift_rad=0.0)
    a, b = _loop(T, 3, 35), _loop(T, 6, 38)
    S_k, S_j = g.relative_covariance([(35, 38), (6, 3)])
    sig = np.asarray(LOOP_SIG)
    assert cycle(a, b, g.poses, sig, sig, S_k, S_j) < 1e-6
    bad = _loop(T, 6, 38, (0.4, 0.0, 0.05))
    assert cycle(a, bad, g.poses, sig, sig, S_k, S_j) > 11.34


def test_max_clique_is_exact() -> None:
    adj = np.zeros((5, 5), bool)
    for i, j in [(0, 1), (0, 2), (1, 2), (0, 3), (3, 4)]:
        adj[i, j] = adj[j, i] = True
    assert max_clique(5, adj, 0) == [0, 1, 2]
    assert max_clique(5, adj, 4) == [3, 4]


def test_relative_covariance_of_a_chain_composes_the_edges() -> None:
    g = PoseGraph()
    for k in range(4):
        g.add_node([float(k), 0.0, 0.0])
    for k in range(1, 4):
        g.add_edge(k - 1, k, [1.0, 0.0, 0.0], [0.02, 0.02, 0.01])
    S1, S2 = g.relative_covariance([(1, 2), (1, 3)])
    np.testing.assert_allclose(S1, np.diag([4e-4, 4e-4, 1e-4]), atol=1e-9)
    # two steps: the first step's heading error moves the end 1 m along y
    np.testing.assert_allclose(S2[1, 1], 2 * 4e-4 + 1e-4, rtol=1e-6)


def test_gnc_drops_a_planted_wrong_loop_and_keeps_the_true_ones() -> None:
    graphs = []
    for planted in (False, True):
        g, T = _laps(drift_rad=0.004)
        for j, k in [(2, 34), (3, 35), (10, 42)]:
            lp = _loop(T, j, k)
            g.add_edge(lp.j, lp.k, lp.T_j_k, LOOP_SIG, loop=True)
        if planted:
            wrong = _loop(T, 20, 52, (1.0, -0.5, 0.2))
            g.add_edge(wrong.j, wrong.k, wrong.T_j_k, LOOP_SIG, loop=True)
        graphs.append(g)
    clean = graphs[0].optimize(gnc=True)  # the same loss, no outlier
    P = graphs[1].optimize(gnc=True)
    assert [(e.i, e.j) for e in graphs[1].dropped] == [(20, 52)]
    assert graphs[1].n_loops == 3
    np.testing.assert_allclose(P, clean, atol=1e-3)  # as if the wrong loop never came


def test_the_search_turns_about_the_sensor_far_from_the_map_origin() -> None:
    rng = np.random.default_rng(3)
    # an L-shaped room corner 30 m from the map's origin, the sensor in it
    wall = np.concatenate(
        [
            np.column_stack([np.linspace(-3, 3, 120), np.full(120, 2.0)]),
            np.column_stack([np.full(80, 3.0), np.linspace(-2, 2, 80)]),
            np.column_stack([np.linspace(-3, 0, 60), np.full(60, -2.0)]),
        ]
    )
    T_true = np.array([30.0, 10.0, 0.6])
    target = se2_apply(T_true, wall)  # the map: map frame
    source = wall + rng.normal(0.0, 0.01, wall.shape)  # the scan: laser frame
    guess = se2_compose(T_true, [0.3, -0.2, np.deg2rad(-25.0)])
    cfg = CoarseSearchConfig(free_penalty=0.0)
    best = coarse_search_about_sensor(source, target, guess, cfg)[0][0]
    assert np.hypot(*(best[:2] - T_true[:2])) < 0.1
    assert abs(best[2] - T_true[2]) < np.deg2rad(2.0)
