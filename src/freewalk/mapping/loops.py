"""Loop closure: find, match and verify an edge from a new keyframe to an older submap.

For keyframe k (its points and those of the keyframes just before it, in k's frame, as
the front end placed them):

    candidates: older keyframes j, at least ``min_separation`` keyframes back, whose
        estimated position is within ``radius_m`` of k's (nearest first)
    place check, independent of the drifted pose within the search window: a
        correlative match (``search.coarse_search``, Olson 2009) of k's points against
        the submap of keyframes j-w..j+w over +-window_m and +-window_rad around the
        drifted estimate, then a robust ICP refinement (``register``)
    verification: the refined match puts at least ``min_inlier_fraction`` of k's points
        within ``register.inlier_m`` of the submap, its RMSE is below ``max_rmse_m``, and
        no distinct second pose (> ``ambiguity_m`` away) scores within ``ambiguity``
        of the best (a corridor's repeated doors)

The result is an edge T_j_k for the pose graph, or None.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_inverse, se2_relative
from freewalk.mapping.pointmap import PointMap
from freewalk.mapping.register import RegisterConfig, register
from freewalk.mapping.search import CoarseSearchConfig, coarse_search_about_sensor


@dataclass(frozen=True)
class LoopConfig:
    """Loop-closure search and verification (ours)."""

    min_separation: int = 30
    radius_m: float = 5.0
    max_candidates: int = 2
    submap_half: int = 6
    source_keyframes: int = 3
    window_m: float = 2.0
    window_rad: float = np.deg2rad(20.0)
    min_inlier_fraction: float = 0.75
    max_rmse_m: float = 0.05
    ambiguity: float = 0.95
    ambiguity_m: float = 0.5
    max_range_m: float = 20.0
    sigmas: tuple[float, float, float] = (0.05, 0.05, np.deg2rad(1.0))
    search: CoarseSearchConfig = field(
        default_factory=lambda: CoarseSearchConfig(
            x_window_m=2.0,
            y_window_m=2.0,
            yaw_window_rad=np.deg2rad(20.0),
            coarse_cell_m=0.2,
            coarse_sigma_m=0.25,
            coarse_yaw_step_rad=np.deg2rad(2.0),
            free_penalty=0.0,
            n_coarse=6,
            n_best=4,
            nms_m=0.5,
        )
    )
    register: RegisterConfig = field(default_factory=RegisterConfig)


@dataclass(frozen=True)
class LoopEdge:
    """A verified loop closure: T_j_k measured, with its verification figures."""

    j: int
    k: int
    T_j_k: FloatArray
    inlier_fraction: float
    rmse_m: float


def _cloud(
    poses: Sequence[FloatArray], points: Sequence[FloatArray], ids: range, ref: int
) -> FloatArray:
    """The points of keyframes ids, in keyframe ref's frame."""
    inv = se2_inverse(poses[ref])
    return np.vstack([se2_apply(se2_compose(inv, poses[i]), points[i]) for i in ids])


def candidates(poses: Sequence[FloatArray], k: int, config: LoopConfig) -> list[int]:
    """Older keyframes near keyframe k's estimate, nearest first, one per stretch."""
    last = k - config.min_separation
    if last < 0:
        return []
    P = np.asarray(poses[: last + 1])
    d = np.hypot(P[:, 0] - poses[k][0], P[:, 1] - poses[k][1])
    out: list[int] = []
    for j in np.argsort(d):
        if d[j] > config.radius_m or len(out) == config.max_candidates:
            break
        if all(abs(int(j) - o) > 2 * config.submap_half for o in out):
            out.append(int(j))
    return out


def close_loop(
    poses: Sequence[FloatArray], points: Sequence[FloatArray], k: int, config: LoopConfig
) -> LoopEdge | None:
    """The best verified loop edge from keyframe k to an older submap, or None."""
    best: LoopEdge | None = None
    src_ids = range(max(0, k - config.source_keyframes + 1), k + 1)
    src = _cloud(poses, points, src_ids, k)
    src = src[np.hypot(src[:, 0], src[:, 1]) <= config.max_range_m]
    for j in candidates(poses, k, config):
        ids = range(max(0, j - config.submap_half), min(len(points), j + config.submap_half + 1))
        ids = range(ids.start, min(ids.stop, k - config.min_separation + 1))
        tgt = _cloud(poses, points, ids, j)
        pmap = PointMap.build(tgt)
        guess = se2_relative(poses[j], poses[k])  # T_j_k, drifted
        found = coarse_search_about_sensor(src, pmap.points, guess, config.search)
        if len(found) > 1 and found[1][1] >= config.ambiguity * found[0][1]:
            if np.hypot(*(found[1][0][:2] - found[0][0][:2])) > config.ambiguity_m:
                continue  # two places fit as well: not a verified place
        reg = register(src, pmap, found[0][0], config.register)
        if not reg.ok or reg.inlier_fraction < config.min_inlier_fraction:
            continue
        if reg.rmse_m > config.max_rmse_m:
            continue
        if best is None or reg.inlier_fraction > best.inlier_fraction:
            best = LoopEdge(j, k, reg.T_map_laser, reg.inlier_fraction, reg.rmse_m)
    return best
