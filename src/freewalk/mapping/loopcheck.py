"""Which verified loop closures enter the pose graph: a drift gate and pairwise consistency.

A loop closure that passed the place check (``loops.close_loop``: the scans fit) can still
be wrong: rooms and corridors repeat, and the scans of a wrong place fit as well as the
right one's.  Two checks judge a closure by the rest of the graph instead of by its scans:

    drift gate: the closure's correction e = log(T_j_k_graph^-1 T_j_k_loop) against what
        the graph allows: d^2 = e^T (S_graph + S_loop)^-1 e <= ``gate_chi2`` (chi2, 3
        degrees of freedom), S_graph the graph's covariance of T_j^-1 T_k (gtsam's
        marginals: the odometry chain's drift since the last closure that tied j and k)
    pairwise consistency (the PCM test of Mangelson et al., "Pairwise consistent
        measurement set maximization for robust multi-robot map merging", ICRA 2018):
        two closures a = (j_a, k_a), b = (j_b, k_b) are consistent when the cycle
        Z_a * T_ka_kb * Z_b^-1 * T_jb_ja (the loops and the graph's poses between their
        ends) composes to near identity within its covariance (chi2 <= ``pair_chi2``)

A gated closure waits (at most ``window`` keyframes) until it is part of a pairwise
consistent set of at least ``min_group`` closures (pending ones and the ones accepted in
the window: the largest such set, an exact maximum clique over the few candidates);
then every pending member of that set is accepted.  A lone closure, or one that
contradicts its neighbours, never enters.  The counts (proposed, rejected by the gate,
expired without support, accepted) are kept in ``LoopStats``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.geometry.se2 import se2_adjoint, se2_compose, se2_inverse, se2_relative
from freewalk.mapping.loops import LoopEdge

CovFn = Callable[[list[tuple[int, int]]], list[FloatArray]]


@dataclass(frozen=True)
class ConsistencyConfig:
    """Gate and consistency thresholds (ours; chi2 with 3 degrees of freedom at 99 %)."""

    gate_chi2: float = 11.34
    pair_chi2: float = 11.34
    min_group: int = 2
    window: int = 10  # keyframes a gated closure waits for support


@dataclass
class LoopStats:
    """Counts of the loop-closure decisions over a run."""

    proposed: int = 0  # verified by the place check
    gated_out: int = 0  # correction beyond the drift the graph allows
    unsupported: int = 0  # expired without a consistent partner
    accepted: int = 0
    dropped_by_gnc: int = 0  # accepted, then rejected by the final robust optimisation
    gate_chi2: list[float] = field(default_factory=list)  # of the proposed closures


def correction(T_j_k_graph: FloatArray, T_j_k_loop: FloatArray) -> FloatArray:
    """The loop's correction in k's frame: T_j_k_graph^-1 T_j_k_loop as [x, y, theta]."""
    return se2_relative(T_j_k_graph, T_j_k_loop)


def mahalanobis2(e: FloatArray, S: FloatArray) -> float:
    """e^T S^-1 e (inf for a singular S)."""
    try:
        return float(e @ np.linalg.solve(S, e))
    except np.linalg.LinAlgError:
        return float("inf")


def cycle(
    a: LoopEdge,
    b: LoopEdge,
    poses: Sequence[FloatArray],
    sigmas_a: FloatArray,
    sigmas_b: FloatArray,
    S_ka_kb: FloatArray,
    S_jb_ja: FloatArray,
) -> float:
    """The squared Mahalanobis distance of the cycle loop a, graph, loop b back, graph.

    C = Z_a T_ka_kb Z_b^-1 T_jb_ja; with each factor perturbed on the right and the four
    independent, C's covariance is sum_i Ad(S_i^-1) S_i Ad(S_i^-1)^T, S_i the product of
    the factors after i.
    """
    G_k = se2_relative(poses[a.k], poses[b.k])
    G_j = se2_relative(poses[b.j], poses[a.j])
    Zb_inv = se2_inverse(b.T_j_k)
    factors = [a.T_j_k, G_k, Zb_inv, G_j]
    Ab = se2_adjoint(b.T_j_k)
    covs = [
        np.diag(np.asarray(sigmas_a, float) ** 2),
        S_ka_kb,
        Ab @ np.diag(np.asarray(sigmas_b, float) ** 2) @ Ab.T,
        S_jb_ja,
    ]
    C = np.zeros(3)
    for f in factors:
        C = se2_compose(C, f)
    S = np.zeros((3, 3))
    suffix = np.zeros(3)  # product of the factors after i
    for f, cov in zip(reversed(factors), reversed(covs), strict=True):
        A = se2_adjoint(se2_inverse(suffix))
        S += A @ cov @ A.T
        suffix = se2_compose(f, suffix)
    return mahalanobis2(C, S)


def max_clique(n: int, adjacent: np.ndarray, must: int) -> list[int]:
    """The largest set of mutually adjacent vertices that contains ``must`` (exact)."""
    best: list[int] = [must]

    def grow(clique: list[int], cand: list[int]) -> None:
        nonlocal best
        if len(clique) + len(cand) <= len(best):
            return
        if not cand:
            best = list(clique)
            return
        v, rest = cand[0], cand[1:]
        grow([*clique, v], [u for u in rest if adjacent[v, u]])
        grow(clique, rest)

    grow([must], [u for u in range(n) if u != must and adjacent[must, u]])
    return sorted(best)


@dataclass
class LoopFilter:
    """Holds gated closures until a consistent set supports them (see the module doc)."""

    config: ConsistencyConfig = field(default_factory=ConsistencyConfig)
    sigmas: tuple[float, float, float] = (0.05, 0.05, np.deg2rad(1.0))
    stats: LoopStats = field(default_factory=LoopStats)
    pending: list[LoopEdge] = field(default_factory=list)
    recent: list[LoopEdge] = field(default_factory=list)  # accepted within the window
    _consistent: dict[tuple[int, int], bool] = field(default_factory=dict)  # by (k_a, k_b)

    def expire(self, k: int) -> None:
        """Forget closures more than ``window`` keyframes older than keyframe k."""
        w = self.config.window
        kept = [p for p in self.pending if k - p.k <= w]
        self.stats.unsupported += len(self.pending) - len(kept)
        self.pending = kept
        self.recent = [p for p in self.recent if k - p.k <= w]
        live = {p.k for p in self.pending + self.recent}
        self._consistent = {
            key: v for key, v in self._consistent.items() if key[0] in live and key[1] in live
        }

    def offer(self, loop: LoopEdge, poses: Sequence[FloatArray], cov: CovFn) -> list[LoopEdge]:
        """Judge a verified closure; returns the closures to add to the graph now."""
        cfg, sig = self.config, np.asarray(self.sigmas, float)
        self.expire(loop.k)
        self.stats.proposed += 1
        members = self.pending + self.recent
        pairs = [(loop.j, loop.k)]
        for m in members:
            pairs += [(loop.k, m.k), (m.j, loop.j)]
        S = cov(pairs)
        e = correction(se2_relative(poses[loop.j], poses[loop.k]), loop.T_j_k)
        d2 = mahalanobis2(e, S[0] + np.diag(sig**2))
        self.stats.gate_chi2.append(d2)
        if d2 > cfg.gate_chi2:
            self.stats.gated_out += 1
            return []
        # pairwise consistency among the new closure (0) and the members
        n = len(members) + 1
        adj = np.zeros((n, n), dtype=bool)
        for i, m in enumerate(members, start=1):
            c2 = cycle(loop, m, poses, sig, sig, S[2 * i - 1], S[2 * i])
            adj[0, i] = adj[i, 0] = c2 <= cfg.pair_chi2
            self._consistent[(m.k, loop.k)] = self._consistent[(loop.k, m.k)] = bool(adj[0, i])
        for i, a in enumerate(members, start=1):  # judged when the later of the two came
            for i2 in range(i + 1, n):
                b = members[i2 - 1]
                adj[i, i2] = adj[i2, i] = self._consistent.get((a.k, b.k), False)
        group = max_clique(n, adj, 0)
        if len(group) < cfg.min_group:
            self.pending.append(loop)
            return []
        chosen = [loop] + [members[i - 1] for i in group if i and members[i - 1] in self.pending]
        self.pending = [p for p in self.pending if all(p is not c for c in chosen)]
        self.recent.extend(chosen)
        self.stats.accepted += len(chosen)
        return chosen
