"""The local-minimum escape for ICP (dissertation Ch. III.H), for every matcher.

ICP only reaches a local minimum.  The dissertation's remedy combines a restart
from a new initial condition with a sideways move:

    run the ICP iterations until the threshold is reached
    if the mean distance between the pairs shows the match is trapped:
        rotate the scan being matched by a given amount, in the same direction as
        the rotation of the last ICP iteration
        restart the ICP iterations

:func:`escape_local_minimum` is that loop for any matcher: it takes the matcher as a
function ``T_init -> (MatchResult, score)`` (lower score: better fit) and a test
``better``.  The point ICP (:func:`icp_with_escape`) scores by the bounded mean residual
(``quality.fit_quality``); the line matcher (``line_icp.match_with_escape``) by the mean
point-to-line distance.  The trap test and the rotation size are left open by the
dissertation; ours, in :class:`EscapeConfig`: trapped when the score exceeds
``trapped_m``; the kick is ``kick_rad`` about the sensor's origin; at most
``max_restarts`` restarts, the best match found is returned.  Two schedules of kicks:

    "onward" (the point ICP): each kick starts from the latest result, in the
        direction of its last rotation step (both directions when it has none)
    "alternate" (the line matcher): kicks of +-1x, +-2x, ... the amount around the
        best result so far, the last step's direction first; the match need not have
        succeeded to be kicked (a failed one restarts from the initial guess)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.geometry.angles import wrap_angle
from freewalk.geometry.se2 import se2_compose
from freewalk.mapping.icp import IcpConfig, MatchResult, icp_point_to_point
from freewalk.mapping.outliers import viewing_range_rad
from freewalk.mapping.quality import FitQuality, FreeSpace, ReverseCheck, fit_quality

Trial = tuple[MatchResult, float]
SCHEDULES = ("onward", "alternate")


@dataclass(frozen=True)
class EscapeConfig:
    """Escape parameters (ours: the dissertation gives the mechanism, not the numbers).

    The defaults are the point ICP's; :data:`LINE_ESCAPE` holds the line matcher's.
    ``quality_cap_m`` bounds the point ICP's fit score (``quality.fit_quality``).
    """

    enabled: bool = True
    kick_rad: float = np.deg2rad(10.0)
    max_restarts: int = 3
    trapped_m: float = 0.05
    schedule: str = "onward"
    quality_cap_m: float = 0.3

    def __post_init__(self) -> None:
        if self.schedule not in SCHEDULES:
            raise ConfigError(f"escape schedule must be one of {SCHEDULES}, not {self.schedule!r}")


# The line matcher's escape: +-1x, +-2x the rotation, trapped above 0.08 m mean distance.
LINE_ESCAPE = EscapeConfig(max_restarts=4, trapped_m=0.08, schedule="alternate")


def _kicked(T: FloatArray, angle_rad: float) -> FloatArray:
    """T_map_sensor rotated about the sensor's origin (III.H's rotation of the scan)."""
    out = np.asarray(T, dtype=float).copy()
    out[2] = wrap_angle(out[2] + angle_rad)
    return out


def _about_target_origin(T: FloatArray, angle_rad: float) -> FloatArray:
    """T_target_source rotated about the target's origin (the point ICP's kick)."""
    return se2_compose(np.array([0.0, 0.0, angle_rad]), T)


def escape_local_minimum(
    match: Callable[[FloatArray], Trial],
    T_init: ArrayLike,
    config: EscapeConfig,
    better: Callable[[Trial, Trial], bool] = lambda a, b: a[1] < b[1],
    kick: Callable[[FloatArray, float], FloatArray] = _kicked,
) -> tuple[MatchResult, float, int]:
    """Match from T_init, kick and restart while trapped: (best match, its score, restarts)."""
    T0 = np.asarray(T_init, dtype=float).reshape(3)
    best = match(T0)
    trapped = lambda t: not t[0].ok or t[1] > config.trapped_m  # noqa: E731
    if not config.enabled or not trapped(best):
        return best[0], best[1], 0
    restarts = 0
    if config.schedule == "alternate":
        sign = 1.0 if best[0].last_rotation_step_rad >= 0 else -1.0
        for k in range(config.max_restarts):
            # rotate the scan (the last step's direction first), restart ICP from there
            amount = sign * config.kick_rad * (1 + k // 2) * (1 if k % 2 == 0 else -1)
            start = best[0].T_target_source if best[0].ok else T0
            trial = match(kick(start, amount))
            restarts += 1
            if trial[0].ok and (not best[0].ok or better(trial, best)):
                best = trial
            if not trapped(best):
                break
        return best[0], best[1], restarts
    if not best[0].ok:
        return best[0], best[1], 0
    current = best[0]
    while restarts < config.max_restarts and trapped(best):
        # kick in the direction of the last ICP rotation (both ways when there is none)
        sign = float(np.sign(current.last_rotation_step_rad))
        base = current.T_target_source
        for s in [sign] if sign != 0 else [1.0, -1.0]:
            restarts += 1
            trial = match(kick(base, s * config.kick_rad))
            if not trial[0].ok:
                continue
            current = trial[0]
            if better(trial, best):
                best = trial
    return best[0], best[1], restarts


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
    """Point ICP with restarts out of local minima: (best match, its fit, restarts used).

    ``free_space`` (the target scan's) makes the trap test visibility-aware.  The kick
    rotates T_target_source about the target sensor's origin.
    """
    icp = icp if icp is not None else IcpConfig()
    escape = escape if escape is not None else EscapeConfig()
    src = np.asarray(source_xy, dtype=float).reshape(-1, 2)
    src = src[np.all(np.isfinite(src), axis=1)]
    tgt = np.asarray(target_xy, dtype=float).reshape(-1, 2)
    tree = tree if tree is not None else cKDTree(tgt[np.all(np.isfinite(tgt), axis=1)])
    view = target_view_rad if target_view_rad is not None else viewing_range_rad(tree.data)
    fits: dict[int, tuple[MatchResult, FitQuality]] = {}  # the result kept: its id stays unique
    failed = FitQuality(escape.quality_cap_m, 0.0, 0, score_m=2 * escape.quality_cap_m)

    def match(T: FloatArray) -> Trial:
        res = icp_point_to_point(src, tgt, T, icp, tree, view)
        if not res.ok:
            fits[id(res)] = (res, failed)
            return res, failed.score_m
        q = fit_quality(
            src,
            tree,
            res.T_target_source,
            view,
            escape.quality_cap_m,
            free_space=free_space,
            reverse=reverse,
        )
        fits[id(res)] = (res, q)
        return res, q.score_m

    best, _, restarts = escape_local_minimum(match, T_init, escape, kick=_about_target_origin)
    return best, fits[id(best)][1], restarts
