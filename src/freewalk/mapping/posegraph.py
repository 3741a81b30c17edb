"""The pose graph: keyframe poses, odometry and loop-closure edges, optimised by gtsam.

Nodes are keyframe poses T_map_laser; an edge (i, j, T_ij, sigmas) says the front end
or a loop closure measured T_i^-1 T_j.  The graph is solved by gtsam's
Levenberg-Marquardt (Dellaert and Kaess, "Factor graphs for robot perception", 2017):
no solver is written here.  Loop-closure edges carry a robust Cauchy kernel, so a wrong
loop that passed verification pulls with a bounded force; node 0 is fixed by a tight
prior.  ``optimize(gnc=True)`` is the last line against a wrong loop: graduated
non-convexity with a truncated-least-squares loss (Yang et al., "Graduated non-convexity
for robust spatial perception", RA-L 2020; gtsam's ``GncLMOptimizer``) over the loop
edges, the prior and the front end's edges known inliers; a loop edge whose weight ends
at zero is dropped from the graph (``dropped``).  ``relative_covariance`` gives the
graph's uncertainty of T_i^-1 T_j (gtsam's marginals), the scale a new loop's
correction is judged by.  gtsam is an optional compute library (``pip install 'freewalk[slam]'``),
imported when a graph is first built.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray
from freewalk.errors import require
from freewalk.geometry.se2 import se2_adjoint, se2_relative


def _gtsam() -> Any:
    return require("gtsam", "slam")


@dataclass(frozen=True)
class Edge:
    """A relative-pose measurement T_i^-1 T_j with its standard deviations (m, m, rad)."""

    i: int
    j: int
    T_ij: FloatArray
    sigmas: FloatArray
    loop: bool = False


@dataclass
class PoseGraph:
    """Keyframe poses and edges; ``optimize()`` moves the poses to the graph's optimum."""

    cauchy_k: float = 1.0  # the loop kernel's scale, in standard deviations
    gnc_chi2: float = 11.34  # GNC: a loop's squared Mahalanobis bound (chi2, 3 dof, 99 %)
    poses: list[FloatArray] = field(default_factory=list)
    edges: list[Edge] = field(default_factory=list)
    dropped: list[Edge] = field(default_factory=list)  # loop edges GNC found to be outliers

    def add_node(self, T_map_laser: ArrayLike) -> int:
        self.poses.append(np.asarray(T_map_laser, dtype=float).reshape(3).copy())
        return len(self.poses) - 1

    def add_edge(
        self, i: int, j: int, T_ij: ArrayLike, sigmas: ArrayLike, loop: bool = False
    ) -> None:
        self.edges.append(
            Edge(
                i, j, np.asarray(T_ij, float).reshape(3), np.asarray(sigmas, float).reshape(3), loop
            )
        )

    @property
    def n_loops(self) -> int:
        return sum(e.loop for e in self.edges)

    def _factors(self, robust: bool) -> tuple[Any, Any]:
        """gtsam's graph (prior first, then the edges in order) and the current values."""
        gtsam = _gtsam()
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        for k, T in enumerate(self.poses):
            values.insert(k, gtsam.Pose2(float(T[0]), float(T[1]), float(T[2])))
        fixed = gtsam.noiseModel.Diagonal.Sigmas(np.array([1e-4, 1e-4, 1e-5]))
        T0 = self.poses[0]
        graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*(float(v) for v in T0)), fixed))
        for e in self.edges:
            noise = gtsam.noiseModel.Diagonal.Sigmas(e.sigmas)
            if e.loop and robust:
                kernel = gtsam.noiseModel.mEstimator.Cauchy.Create(self.cauchy_k)
                noise = gtsam.noiseModel.Robust.Create(kernel, noise)
            meas = gtsam.Pose2(float(e.T_ij[0]), float(e.T_ij[1]), float(e.T_ij[2]))
            graph.add(gtsam.BetweenFactorPose2(e.i, e.j, meas, noise))
        return graph, values

    def optimize(self, max_iterations: int = 50, gnc: bool = False) -> FloatArray:
        """Solve the graph from the current poses; store and return the optimum (N, 3).

        ``gnc``: graduated non-convexity (TLS) over the loop edges instead of the Cauchy
        kernel; loop edges it rejects move to ``dropped``.
        """
        gtsam = _gtsam()
        graph, values = self._factors(robust=not gnc)
        lm = gtsam.LevenbergMarquardtParams()
        lm.setMaxIterations(max_iterations)
        loops = [i for i, e in enumerate(self.edges) if e.loop]
        if gnc and loops:
            params = gtsam.GncLMParams(lm)
            params.setLossType(gtsam.GncLossType.TLS)
            known = [0] + [i + 1 for i, e in enumerate(self.edges) if not e.loop]
            params.setKnownInliers(known)
            opt = gtsam.GncLMOptimizer(graph, values, params)
            # the bound on the factor's error, 0.5 * squared Mahalanobis distance
            opt.setInlierCostThresholds(0.5 * self.gnc_chi2)
            result = opt.optimize()
            w = np.asarray(opt.getWeights(), dtype=float)
            out_idx = {i for i in loops if w[i + 1] < 0.5}
            self.dropped.extend(self.edges[i] for i in sorted(out_idx))
            self.edges = [e for i, e in enumerate(self.edges) if i not in out_idx]
        else:
            result = gtsam.LevenbergMarquardtOptimizer(graph, values, lm).optimize()
        out = np.array(
            [[(p := result.atPose2(k)).x(), p.y(), p.theta()] for k in range(len(self.poses))]
        ).reshape(-1, 3)
        self.poses = [row.copy() for row in out]
        return out

    def relative_covariance(self, pairs: list[tuple[int, int]]) -> list[FloatArray]:
        """The covariance (3x3, x y theta, in j's frame) of T_i^-1 T_j for each pair.

        From gtsam's marginals of the graph linearised at the current poses (the loop
        edges as Gaussians): with d_i, d_j the poses' perturbations (on the right), the
        relative pose's is d_ij = -Ad(T_ij^-1) d_i + d_j.
        """
        if not pairs:
            return []
        gtsam = _gtsam()
        graph, values = self._factors(robust=False)
        marg = gtsam.Marginals(graph, values)
        out = []
        for i, j in pairs:
            if i == j:
                out.append(np.zeros((3, 3)))
                continue
            keys = gtsam.KeyVector()
            keys.append(i)
            keys.append(j)
            C = np.asarray(marg.jointMarginalCovariance(keys).fullMatrix(), dtype=float)
            A = -se2_adjoint(se2_relative(self.poses[j], self.poses[i]))
            S = A @ C[:3, :3] @ A.T + C[3:, 3:] + A @ C[:3, 3:] + C[3:, :3] @ A.T
            out.append(0.5 * (S + S.T))
        return out
