"""One SLAM cycle's outcome, for every SLAM of the package, and the trajectory of many.

``SlamStep`` is what the point SLAM (:mod:`~freewalk.mapping.slam_point`), the line SLAM
(:mod:`~freewalk.mapping.slam_line`) and the separated map building return per scan:
the pose T_map_laser, whether the match held (``ok``, else ``reason``) and what each
cycle did.  Fields a SLAM does not fill keep their defaults.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.mapping.icp import MatchResult
from freewalk.mapping.quality import FitQuality


@dataclass(frozen=True)
class SlamStep:
    """One cycle: the pose T_map_laser, whether it was matched, and what the cycle did."""

    t_s: float
    T_map_laser: FloatArray
    ok: bool
    reason: str = ""
    rmse_m: float = float("nan")
    restarts: int = 0  # local-minimum escape restarts (III.H)
    searched: bool = False  # the coarse search ran
    match: MatchResult | None = None  # point SLAM: the ICP's result
    fit: FitQuality | None = None  # point SLAM: its fit score
    n_map_points: int = 0  # point SLAM: points in the map
    n_pairs_corrected: int = 0  # line SLAM: line pairs of the correction (III-G.2)
    merged: bool = False  # line SLAM: merged into the map
    n_segments: int = 0  # line SLAM: segments in the map


def trajectory_of(
    steps: Sequence[SlamStep], frame: str = "map", meta: dict[str, object] | None = None
) -> Trajectory2D:
    """One pose T_frame_laser per step; ``meta["ok"]`` holds the match flags."""
    return Trajectory2D(
        t_s=np.array([s.t_s for s in steps], dtype=float),
        poses=np.array([s.T_map_laser for s in steps], dtype=float).reshape(-1, 3),
        frame=frame,
        child_frame="laser",
        meta={**(meta or {}), "ok": [s.ok for s in steps]},
    )
