"""Real-time line-based SLAM (dissertation Ch. III-G.3, Fig. 41-44).

The map starts as the first scan converted into lines, at the pose
Q_0 = [1, 0, 0, 0], D_0 = 0 (eq. 3.11).  For every new scan the cycle is:

1. Predict the pose (constant velocity: the last pose moved by the last motion).
2. Match the old line map with the new point scan by ICP, with the local-minimum
   escape (:mod:`freewalk.mapping.line_icp`).
3. Convert the new scan into a line scan (:mod:`freewalk.mapping.lines`).
4. Correct the transformation with the line features when corresponding segments
   are found (:mod:`freewalk.mapping.correction`); the correction is kept only
   when it does not make the point-to-line residual worse (a choice: the
   dissertation warns that a wrong pair "will only worsen the original alignment").
5. Merge the two line scans into the new old map (:mod:`freewalk.mapping.line_merge`).

The pose chaining of eq. 3.10 is the SE(2) composition: the match gives T_map_laser
directly because the map is held in the first scan's frame.

Choices: merging every one of 40 scans a second would rebuild the map 40 times a
second for nothing, so step 5 runs at keyframes (``merge_every_m`` /
``merge_every_rad`` of motion since the last merge; 0 merges every scan as the
dissertation did at its ~1 Hz).  A scan with fewer than ``min_points`` valid returns,
or whose match fails, keeps the predicted pose, is flagged, and the run goes on.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_inverse, se2_relative
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.mapping.correction import CorrectionConfig, correct
from freewalk.mapping.escape import LINE_ESCAPE, EscapeConfig
from freewalk.mapping.icp import MatchResult
from freewalk.mapping.line_icp import (
    LineIcpConfig,
    SegmentIndex,
    bounded_mean_m,
    match_line_map,
    match_with_escape,
    residual_at,
)
from freewalk.mapping.line_merge import merge_lines
from freewalk.mapping.linemap import LineMap, transform_segments
from freewalk.mapping.lines import LineConfig, extract_segments
from freewalk.mapping.motion import (
    MAX_SPEED_M_S,
    MAX_TURN_RAD_S,
    TIME_CONSTANT_S,
    VelocityPrior,
)
from freewalk.mapping.search import CoarseSearchConfig, coarse_search
from freewalk.mapping.steps import SlamStep, trajectory_of

ProgressFn = Callable[[int, int], None]


@dataclass(frozen=True)
class LineSlamConfig:
    """Line-based SLAM parameters (Ch. III-G.3); the parts' own configs are nested."""

    lines: LineConfig = field(default_factory=LineConfig)
    icp: LineIcpConfig = field(default_factory=lambda: LineIcpConfig(min_inlier_fraction=0.3))
    escape: EscapeConfig = LINE_ESCAPE
    correction: CorrectionConfig = field(default_factory=CorrectionConfig)
    use_correction: bool = True
    merge_rule: str = "view"  # Ch. III-D's rule; see line_merge for "replace" and "anchor"
    merge_every_m: float = 1.0  # merge at keyframes this far apart ...
    merge_every_rad: float = 0.35  # ... or turned this much (0 and 0: every scan)
    duplicate_m: float = 0.15  # "replace"/"anchor": old and new closer than this are one wall
    min_points: int = 20  # fewer valid returns: keep the prior, flag the scan
    keep_points_every: int = 4  # keep every n-th point of merged scans in LineMap.points
    max_points: int = 50000  # cap of LineMap.points (the oldest go first)
    coarse_search: str = "auto"  # "auto" | "always" | "never" (freewalk.mapping.search)
    search: CoarseSearchConfig = field(default_factory=CoarseSearchConfig)
    poor_fit_m: float = 0.06  # "auto": search when the inliers' mean distance is above this
    search_above_m: float = 0.3  # "auto": ... or the matched step is longer than this
    search_above_rad: float = float(np.deg2rad(10.0))  # ... or turns more than this
    max_speed_m_s: float = MAX_SPEED_M_S  # the predicted motion is clamped to these
    max_turn_rad_s: float = MAX_TURN_RAD_S
    motion_time_constant_s: float = TIME_CONSTANT_S  # the velocity prior's filter
    better_by_m: float = 0.003  # another start wins only if its bounded mean is this much lower

    def __post_init__(self) -> None:
        if self.coarse_search not in ("auto", "always", "never"):
            raise ConfigError(
                f"LineSlamConfig.coarse_search must be auto, always or never, "
                f"not {self.coarse_search!r}"
            )


class LineSlam:
    """The real-time line-based SLAM cycle (the step function ``update``)."""

    def __init__(self, config: LineSlamConfig | None = None) -> None:
        self.config = config or LineSlamConfig()
        self.segments = np.empty((0, 4))
        self.points: list[FloatArray] = []
        self._index: SegmentIndex | None = None
        self._pose = np.zeros(3)  # eq. 3.11
        c = self.config
        self._prior = VelocityPrior(c.max_speed_m_s, c.max_turn_rad_s, c.motion_time_constant_s)
        self._last_merge: FloatArray | None = None
        self._last: tuple[LaserScan, FloatArray, FloatArray] | None = None
        self.last_inlier_fraction = 1.0
        self.n_scans = 0

    @property
    def pose(self) -> FloatArray:
        return self._pose.copy()

    def line_map(self, provenance: dict[str, object] | None = None) -> LineMap:
        """The map so far (frame: the first scan's, called ``map``)."""
        pts = np.vstack(self.points) if self.points else None
        return LineMap(segments=self.segments.copy(), points=pts, provenance=dict(provenance or {}))

    def update(self, scan: LaserScan, merge: bool | None = None) -> SlamStep:
        """One cycle; ``merge`` forces (True) or forbids (False) the merge, None = keyframes."""
        cfg = self.config
        self.n_scans += 1
        prior = self._prior.predict(self._pose, scan.t_s)  # step 1
        points = scan.points_xy()
        if points.shape[0] < cfg.min_points:
            return self._keep(scan, prior, f"too few valid points ({points.shape[0]})")
        if self._index is None:  # the first usable scan starts the map
            self._merge(scan, points, extract_segments(points, cfg.lines), prior)
            self._remember(scan.t_s, prior)
            return self._step(scan, True, "", 0.0, 0, 0, True)
        # Step 2: match the old line map with the new point scan (+ escape, + search).
        match, restarts = self._match(points, prior)
        if not match.ok:
            return self._keep(scan, prior, match.reason)
        T, rmse = match.T_target_source, match.rmse_m
        self.last_inlier_fraction = match.inlier_fraction
        # Step 3: the new scan as lines.
        new_lines = extract_segments(points, cfg.lines)
        # Step 4: the line-feature correction, kept only if it does not hurt.
        n_pairs = 0
        if cfg.use_correction:
            T, rmse, n_pairs = self._correct(points, new_lines, match)
        self._remember(scan.t_s, T)
        # Step 5: merge at keyframes (or when told).
        do_merge = self._is_keyframe(T) if merge is None else merge
        self._last = (scan, points, new_lines)
        if do_merge:
            self._merge(scan, points, new_lines, T)
        return self._step(scan, True, "", rmse, restarts, n_pairs, do_merge)

    def _match(self, points: FloatArray, prior: FloatArray) -> tuple[MatchResult, int]:
        """ICP from the prediction; when poor or far, from standing still and from a search."""
        cfg, index = self.config, self._index
        assert index is not None
        best, restarts = match_with_escape(points, index, prior, cfg.icp, cfg.escape)
        if cfg.coarse_search == "never":
            return best, restarts
        score: float | None = None  # the bounded mean of the best, computed when needed

        def consider(res: MatchResult) -> None:
            nonlocal best, score
            if not res.ok:
                return
            sc = bounded_mean_m(points, index, res.T_target_source, config=cfg.icp)
            if score is None and best.ok:
                score = bounded_mean_m(points, index, best.T_target_source, config=cfg.icp)
            if not best.ok or score is None or sc < score - cfg.better_by_m:
                best, score = res, sc

        poor = not best.ok or best.mean_distance_m > cfg.poor_fit_m
        if poor and np.any(self._prior.velocity != 0):  # the prediction may be the problem
            still, n = match_with_escape(points, index, self._pose, cfg.icp, cfg.escape)
            restarts += n
            consider(still)
            poor = not best.ok or best.mean_distance_m > cfg.poor_fit_m
        step = se2_relative(self._pose, best.T_target_source)
        large = (
            float(np.hypot(step[0], step[1])) > cfg.search_above_m
            or abs(float(step[2])) > cfg.search_above_rad
        )
        if cfg.coarse_search == "always" or poor or large:
            for T0 in self._search(points, prior):
                consider(match_line_map(points, index, T0, cfg.icp))
        return best, restarts

    def _search(self, points: FloatArray, prior: FloatArray) -> list[FloatArray]:
        """Coarse correlative search around the prediction, against the map's samples."""
        assert self._index is not None
        samples = self._index.tree.data if self._index.tree is not None else np.empty((0, 2))
        local = se2_apply(se2_inverse(prior), np.asarray(samples, dtype=float))
        near = local[np.hypot(local[:, 0], local[:, 1]) <= self.config.search.max_range_m]
        if len(near) < self.config.min_points:
            return []
        found = coarse_search(points, near, np.zeros(3), self.config.search)
        return [se2_compose(prior, T) for T, _ in found]

    def merge_last(self) -> None:
        """Merge the last matched scan into the map (when the caller decides afterwards)."""
        if self._last is not None:
            self._merge(*self._last, self._pose)

    def _correct(
        self, points: FloatArray, new_lines: FloatArray, match: MatchResult
    ) -> tuple[FloatArray, float, int]:
        assert self._index is not None
        T = match.T_target_source
        old_in_laser = transform_segments(se2_inverse(T), self.segments)
        dT, pairs = correct(old_in_laser, new_lines, self.config.correction)
        if not pairs:
            return T, match.rmse_m, 0
        T_new = se2_compose(T, se2_inverse(dT))  # T_laser_map' = dT * T_laser_map
        check = residual_at(points, self._index, T_new, self.config.icp)
        if (
            check.ok
            and check.rmse_m < match.rmse_m
            and check.inlier_fraction >= match.inlier_fraction - 0.01
        ):
            return T_new, check.rmse_m, len(pairs)
        return T, match.rmse_m, 0

    def _remember(self, t_s: float, T: FloatArray) -> None:
        """Update the velocity with the motion to T and keep T as the pose."""
        self._prior.moved(self._pose, T, t_s)
        self._pose = T.copy()

    def _is_keyframe(self, T: FloatArray) -> bool:
        cfg = self.config
        if self._last_merge is None:
            return True
        d = se2_relative(self._last_merge, T)
        return bool(np.hypot(d[0], d[1]) >= cfg.merge_every_m or abs(d[2]) >= cfg.merge_every_rad)

    def _merge(
        self, scan: LaserScan, points: FloatArray, new_lines: FloatArray, T: FloatArray
    ) -> None:
        cfg = self.config
        new_map = transform_segments(T, new_lines)
        view = (scan.angle_min_rad, scan.angle_max_rad)
        self.segments = merge_lines(
            self.segments,
            new_map,
            T,
            cfg.merge_rule,
            view,
            scan.range_max_m,
            cfg.duplicate_m,
            min_length_m=cfg.lines.min_length_m,
        )
        self._index = SegmentIndex(self.segments, cfg.icp.sample_spacing_m)
        self._last_merge = T.copy()
        self.points.append(se2_apply(T, points[:: max(cfg.keep_points_every, 1)]))
        while sum(len(p) for p in self.points) > cfg.max_points and len(self.points) > 1:
            self.points.pop(0)

    def _keep(self, scan: LaserScan, prior: FloatArray, reason: str) -> SlamStep:
        """A scan that cannot be used: keep the motion prior, flag it, go on."""
        self._remember(scan.t_s, prior)
        return self._step(scan, False, reason, float("inf"), 0, 0, False)

    def _step(
        self,
        scan: LaserScan,
        ok: bool,
        reason: str,
        rmse: float,
        restarts: int,
        n_pairs: int,
        merged: bool,
    ) -> SlamStep:
        return SlamStep(
            t_s=scan.t_s,
            T_map_laser=self._pose.copy(),
            ok=ok,
            reason=reason,
            rmse_m=rmse,
            restarts=restarts,
            n_pairs_corrected=n_pairs,
            merged=merged,
            n_segments=int(self.segments.shape[0]),
        )


def run_line_slam(
    scans: Sequence[LaserScan],
    config: LineSlamConfig | None = None,
    on_progress: ProgressFn | None = None,
    T_init: ArrayLike | None = None,
) -> tuple[LineMap, Trajectory2D, NDArray[np.bool_]]:
    """Line SLAM over a recording: (map, one pose per scan, flagged scans)."""
    slam = LineSlam(config)
    if T_init is not None:
        slam._pose = np.asarray(T_init, dtype=float).copy()
    steps: list[SlamStep] = []
    for i, scan in enumerate(scans):
        steps.append(slam.update(scan))
        if on_progress is not None:
            on_progress(i + 1, len(scans))
    cfg = slam.config
    prov: dict[str, object] = {
        "builder": "line-slam",
        "merge_rule": cfg.merge_rule,
        "scans": len(scans),
        "merged": int(sum(s.merged for s in steps)),
    }
    flags = np.array([not s.ok for s in steps], dtype=bool)
    return slam.line_map(prov), trajectory_of(steps), flags
