"""The separated, offline map building (dissertation Ch. IV-B, Fig. 49-51).

The same cycle as real-time line-based SLAM (:mod:`freewalk.mapping.slam_line`)
with the dissertation's three modifications:

1. Offline: every recorded scan is matched, with no time limit per cycle.
2. A denser merge: "an additional correspondence search between the old and new
   scans ... only the line segments of the old map with their correspondence
   found within a given range are regarded as duplicate information and are
   discarded" -- the ``"replace"`` rule of :mod:`freewalk.mapping.line_merge`.
3. Only some scans are merged: ``n_merged`` scans chosen evenly through the
   recording (the dissertation's example: 119 scans matched, 10 merged).

Choice (a parameter): a scan is merged too when more than ``unmapped_fraction`` of
its points lie off the map, so that a room larger than one view (the ballroom's
48 m exceeds the 30 m range) is still covered; 1.0 turns this off.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.errors import ConfigError
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.mapping.line_icp import LineIcpConfig
from freewalk.mapping.linemap import LineMap
from freewalk.mapping.slam_line import LineSlam, LineSlamConfig
from freewalk.mapping.steps import SlamStep, trajectory_of

ProgressFn = Callable[[int, int], None]


def _slam_defaults() -> LineSlamConfig:
    return LineSlamConfig(merge_rule="replace", icp=LineIcpConfig(min_inlier_fraction=0.3))


@dataclass(frozen=True)
class MapBuildConfig:
    """Separated map building (Ch. IV-B); the matcher is the line SLAM's."""

    slam: LineSlamConfig = field(default_factory=_slam_defaults)
    n_merged: int = 10  # scans merged, chosen evenly (Fig. 49: 10 of 119)
    unmapped_fraction: float = 0.3  # also merge a scan with more of its points off the map

    def __post_init__(self) -> None:
        if self.n_merged < 1:
            raise ConfigError("MapBuildConfig.n_merged must be >= 1")


def merge_schedule(n_scans: int, n_merged: int) -> set[int]:
    """The indices of the scans merged: n_merged of them, evenly through the recording."""
    if n_scans == 0:
        return set()
    return {int(i) for i in np.linspace(0, n_scans - 1, min(n_merged, n_scans)).round()}


def build_map_separated(
    scans: Sequence[LaserScan],
    config: MapBuildConfig | None = None,
    on_progress: ProgressFn | None = None,
) -> tuple[LineMap, Trajectory2D]:
    """Build a line map offline from a walk; returns (map, one pose per scan).

    The map's frame is the first scan's (eq. 3.11).  Scans that could not be
    matched are flagged in ``trajectory.meta["ok"]``.
    """
    cfg = config or MapBuildConfig()
    slam = LineSlam(cfg.slam)
    chosen = merge_schedule(len(scans), cfg.n_merged)
    steps: list[SlamStep] = []
    for i, scan in enumerate(scans):
        step = slam.update(scan, merge=i in chosen)
        if not step.merged and step.ok and slam.last_inlier_fraction < 1 - cfg.unmapped_fraction:
            slam.merge_last()  # the view holds much the map does not: merge it as well
            step = replace(step, merged=True, n_segments=int(slam.segments.shape[0]))
        steps.append(step)
        if on_progress is not None:
            on_progress(i + 1, len(scans))
    prov: dict[str, object] = {
        "builder": "separated",
        "merge_rule": cfg.slam.merge_rule,
        "scans": len(scans),
        "merged": int(sum(s.merged for s in steps)),
        "n_merged_scheduled": len(chosen),
    }
    return slam.line_map(prov), trajectory_of(steps)
