"""The local-minimum escape mechanism for ICP (dissertation Ch. III.H).

ICP only reaches a local minimum.  The dissertation's remedy combines a restart
from a new initial condition with a sideways move:

    run the ICP iterations until the threshold is reached
    if the mean distance between the pairs shows the match is trapped:
        rotate the scan being matched by a given amount, in the same direction as
        the rotation of the last ICP iteration
        restart the ICP iterations

The trap test and the rotation size are left open by the dissertation; ours: the
match is trapped when the bounded mean residual (``quality.fit_quality``) exceeds
``trapped_mean_m``; the kick is ``kick_rad`` about the target sensor's origin; up to
``max_restarts`` restarts, and the best fit found is returned.  When the last
rotation step gives no direction, both directions are tried.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from freewalk.geometry.se2 import se2_compose
from freewalk.mapping.icp import IcpConfig, MatchResult, icp_point_to_point
from freewalk.mapping.outliers import viewing_range_rad
from freewalk.mapping.quality import FitQuality, FreeSpace, ReverseCheck, fit_quality


@dataclass(frozen=True)
class EscapeConfig:
    """Escape parameters (ours: the dissertation gives the mechanism, not the numbers)."""

    trapped_mean_m: float = 0.05
    kick_rad: float = np.deg2rad(10.0)
    max_restarts: int = 3
    quality_cap_m: float = 0.3


def icp_with_escape(
    source_xy: ArrayLike,
    target_xy: ArrayLike,
    T_init: ArrayLike,
    icp: IcpConfig | None = None,
    escape: EscapeConfig | None = None,
    tree: cKDTree | None = None,
    target_view_rad: tuple[float, float] | None = None,
    free_space: FreeSpace | None = None,
    reverse: ReverseCheck | None = None,
) -> tuple[MatchResult, FitQuality, int]:
    """ICP with restarts out of local minima: (best match, its fit, restarts used).

    ``free_space`` (the target scan's) makes the trap test visibility-aware.
    """
    icp = icp if icp is not None else IcpConfig()
    escape = escape if escape is not None else EscapeConfig()
    src = np.asarray(source_xy, dtype=float).reshape(-1, 2)
    src = src[np.all(np.isfinite(src), axis=1)]
    tgt = np.asarray(target_xy, dtype=float).reshape(-1, 2)
    tree = tree if tree is not None else cKDTree(tgt[np.all(np.isfinite(tgt), axis=1)])
    view = target_view_rad if target_view_rad is not None else viewing_range_rad(tree.data)
    # run the ICP iterations until the threshold is reached
    best = icp_point_to_point(src, tgt, T_init, icp, tree, view)
    if not best.ok:
        return best, FitQuality(escape.quality_cap_m, 0.0, 0, score_m=2 * escape.quality_cap_m), 0
    best_q = fit_quality(
        src,
        tree,
        best.T_target_source,
        view,
        escape.quality_cap_m,
        free_space=free_space,
        reverse=reverse,
    )
    current = best
    restarts = 0
    while restarts < escape.max_restarts and best_q.score_m > escape.trapped_mean_m:
        # kick in the direction of the last ICP rotation (both ways when there is none)
        sign = np.sign(current.last_rotation_step_rad)
        signs = [sign] if sign != 0 else [1.0, -1.0]
        base = current.T_target_source
        for s in signs:
            restarts += 1
            kick = np.array([0.0, 0.0, s * escape.kick_rad])
            res = icp_point_to_point(src, tgt, se2_compose(kick, base), icp, tree, view)
            if not res.ok:
                continue
            q = fit_quality(
                src,
                tree,
                res.T_target_source,
                view,
                escape.quality_cap_m,
                free_space=free_space,
                reverse=reverse,
            )
            current = res
            if q.score_m < best_q.score_m:
                best, best_q = res, q
    return best, best_q, restarts
