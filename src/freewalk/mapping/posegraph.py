"""The pose graph: keyframe poses, odometry and loop-closure edges, optimised by gtsam.

Nodes are keyframe poses T_map_laser; an edge (i, j, T_ij, sigmas) says the front end
or a loop closure measured T_i^-1 T_j.  The graph is solved by gtsam's
Levenberg-Marquardt (Dellaert and Kaess, "Factor graphs for robot perception", 2017):
no solver is written here.  Loop-closure edges carry a robust Cauchy kernel, so a wrong
loop that passed verification pulls with a bounded force; node 0 is fixed by a tight
prior.  gtsam is an optional compute library (``pip install 'freewalk[slam]'``),
imported when a graph is first built.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray
from freewalk.errors import require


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
    poses: list[FloatArray] = field(default_factory=list)
    edges: list[Edge] = field(default_factory=list)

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

    def optimize(self, max_iterations: int = 50) -> FloatArray:
        """Solve the graph from the current poses; store and return the optimum (N, 3)."""
        gtsam = _gtsam()
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        for k, T in enumerate(self.poses):
            values.insert(k, gtsam.Pose2(float(T[0]), float(T[1]), float(T[2])))
        fixed = gtsam.noiseModel.Diagonal.Sigmas(np.array([1e-4, 1e-4, 1e-5]))
        T0 = self.poses[0]
        graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*(float(v) for v in T0)), fixed))
        for e in self.edges:
            noise = gtsam.noiseModel.Diagonal.Sigmas(e.sigmas)
            if e.loop:
                kernel = gtsam.noiseModel.mEstimator.Cauchy.Create(self.cauchy_k)
                noise = gtsam.noiseModel.Robust.Create(kernel, noise)
            meas = gtsam.Pose2(float(e.T_ij[0]), float(e.T_ij[1]), float(e.T_ij[2]))
            graph.add(gtsam.BetweenFactorPose2(e.i, e.j, meas, noise))
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(max_iterations)
        result = gtsam.LevenbergMarquardtOptimizer(graph, values, params).optimize()
        out = np.array(
            [[(p := result.atPose2(k)).x(), p.y(), p.theta()] for k in range(len(self.poses))]
        ).reshape(-1, 3)
        self.poses = [row.copy() for row in out]
        return out
