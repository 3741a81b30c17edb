"""The relations metric of the Freiburg SLAM benchmark (Kümmerle et al. 2009).

Kümmerle, Steder, Dornhege, Ruhnke, Grisetti, Stachniss, Kleiner: "On measuring the
accuracy of SLAM algorithms", Autonomous Robots 27(4), 2009.  A relation is a true
relative motion delta*_ij of the robot between the poses at two stamps.  For each,
the estimated motion is delta_ij = T_i^-1 T_j (the trajectory's poses of
``base_link``) and the error transform is

    e_ij = delta*_ij^-1 * delta_ij                                   (eq. 1 of the paper)

The paper's tables give the mean and standard deviation of |trans(e_ij)| (m) and of
|rot(e_ij)| (deg) over all relations; the maximum and the count over 1 m are ours.

A SLAM trajectory gives the laser's pose T_map_laser; the relations are about
``base_link``: T_map_base = T_map_laser * T_base_laser^-1 (the bag's tf_static).
Each relation stamp is matched to the trajectory's nearest stamp; a relation whose
stamps are farther than ``max_dt_s`` from any pose is not scored (counted); when none
can be scored, InputError says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray, IntArray
from freewalk.errors import InputError
from freewalk.geometry.angles import wrap_angle
from freewalk.geometry.se2 import se2_compose, se2_inverse, se2_relative

MAX_DT_S = 1e-3  # the benchmark's stamps match scan stamps to within 1 ms


@dataclass(frozen=True, eq=False)
class RelationErrors:
    """Per-relation errors and their statistics (the paper's table entries)."""

    trans_m: FloatArray
    rot_deg: FloatArray
    scored: int
    total: int

    @property
    def unmatched(self) -> int:
        return self.total - self.scored

    @property
    def trans_mean_m(self) -> float:
        return float(np.mean(self.trans_m))

    @property
    def trans_std_m(self) -> float:
        return float(np.std(self.trans_m))

    @property
    def rot_mean_deg(self) -> float:
        return float(np.mean(self.rot_deg))

    @property
    def rot_std_deg(self) -> float:
        return float(np.std(self.rot_deg))

    @property
    def trans_max_m(self) -> float:
        return float(np.max(self.trans_m))

    def over(self, limit_m: float = 1.0) -> int:
        """How many relations are off by more than limit_m."""
        return int(np.sum(self.trans_m > limit_m))

    def summary(self) -> dict[str, float | int]:
        return {
            "relations_scored": self.scored,
            "relations_unmatched": self.unmatched,
            "trans_error_mean_m": self.trans_mean_m,
            "trans_error_std_m": self.trans_std_m,
            "rot_error_mean_deg": self.rot_mean_deg,
            "rot_error_std_deg": self.rot_std_deg,
            "trans_error_max_m": self.trans_max_m,
            "relations_over_1_m": self.over(1.0),
        }


def match_stamps(t_s: FloatArray, query_s: FloatArray, max_dt_s: float) -> IntArray:
    """Index of the nearest of the sorted stamps t_s for each query; -1 when none is near."""
    i = np.clip(np.searchsorted(t_s, query_s), 1, max(len(t_s) - 1, 1))
    lo = np.clip(i - 1, 0, len(t_s) - 1)
    hi = np.clip(i, 0, len(t_s) - 1)
    pick = np.where(np.abs(t_s[lo] - query_s) <= np.abs(t_s[hi] - query_s), lo, hi)
    return np.where(np.abs(t_s[pick] - query_s) <= max_dt_s, pick, -1).astype(np.int64)


def relation_errors(
    t_s: ArrayLike,
    T_map_sensor: ArrayLike,
    t1_s: ArrayLike,
    t2_s: ArrayLike,
    motion: ArrayLike,
    T_base_sensor: ArrayLike | None = None,
    max_dt_s: float = MAX_DT_S,
) -> RelationErrors:
    """Score a trajectory of T_map_sensor poses at t_s against relations of base_link."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    P = np.asarray(T_map_sensor, dtype=float).reshape(-1, 3)
    rel = np.asarray(motion, dtype=float).reshape(-1, 3)
    q1 = np.asarray(t1_s, dtype=float).reshape(-1)
    q2 = np.asarray(t2_s, dtype=float).reshape(-1)
    if len(t) == 0 or len(t) != len(P):
        raise InputError(f"a trajectory of {len(t)} stamps and {len(P)} poses cannot be scored")
    order = np.argsort(t, kind="stable")
    t, P = t[order], P[order]
    if T_base_sensor is not None:  # T_map_base = T_map_sensor * T_base_sensor^-1
        P = se2_compose(P, se2_inverse(np.asarray(T_base_sensor, dtype=float)))
    i1, i2 = match_stamps(t, q1, max_dt_s), match_stamps(t, q2, max_dt_s)
    ok = (i1 >= 0) & (i2 >= 0)
    if not np.any(ok):
        raise InputError(
            f"none of the {len(q1)} relations has both stamps within {1e3 * max_dt_s:g} ms of a "
            f"pose (relations span {q1.min():.3f}-{q2.max():.3f} s, the trajectory "
            f"{t[0]:.3f}-{t[-1]:.3f} s): is it the trajectory of this log?"
        )
    est = se2_relative(P[i1[ok]], P[i2[ok]])
    err = se2_compose(se2_inverse(rel[ok]), est)
    return RelationErrors(
        trans_m=np.hypot(err[:, 0], err[:, 1]),
        rot_deg=np.degrees(np.abs(wrap_angle(err[:, 2]))),
        scored=int(np.sum(ok)),
        total=len(q1),
    )
