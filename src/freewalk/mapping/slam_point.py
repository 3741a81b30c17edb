"""The real-time point-based map-building and localisation cycle (dissertation Ch. III.E).

The first scan is the original old scan (the map; its sensor frame is ``map``).
For every new scan the cycle

    predicts the pose from the last motion (a constant-velocity prior; ours)
    matches the old map with the new scan by ICP               (III.B-C, E)
        with the local-minimum escape                          (III.H)
        polished by point-to-line ICP                           (ours, ``plicp``)
        and, when the fit is still poor, a coarse search for the initial guess
        over +-1 m, +-35 deg around the prediction              (ours, ``search``)
    chains the sensor pose                                     (eq. 3.10-3.11)
    merges the new scan into the map by the three rules        (III.D)

A scan with too few valid points, or whose best match stays poor, is flagged: the
pose keeps the motion prior, the scan is merged there (``merge_flagged``; never a
scan with too few points), and the cycle goes on.  The
map is kept in the ``map`` frame (the dissertation keeps it in the current sensor
frame; the two differ by the chained pose only).  Map points farther than the
crop radius from the predicted sensor position take no part in the match.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_inverse, se2_relative
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.mapping.chain import chain_pose
from freewalk.mapping.escape import EscapeConfig, icp_with_escape
from freewalk.mapping.icp import IcpConfig, MatchResult, icp_point_to_point
from freewalk.mapping.merge import MergeConfig, old_points_kept
from freewalk.mapping.plicp import icp_point_to_line, scan_normals
from freewalk.mapping.quality import FitQuality, FreeSpace, ReverseCheck, fit_quality
from freewalk.mapping.search import CoarseSearchConfig, coarse_search
from freewalk.mapping.steps import SlamStep, trajectory_of


@dataclass(frozen=True)
class PointSlamConfig:
    """The cycle's parts and its own choices (all ours unless a section is named).

    icp: the point-to-point ICP (III.B-E defaults) with a looser step tolerance (1 mm,
        1 mrad) than standalone, because the point-to-line polish finishes the match.
    coarse_search: "auto" (when the fit from the prediction is poor, or the matched step
        is larger than search_above_m / search_above_rad), "always", "never".
    poor_fit_m: the fit score (``quality.FitQuality.score_m``) above which the search runs.
    fail_fit_m: above this the scan is flagged and not merged.
    crop_radius_m: map points farther than this from the predicted position are ignored.
    constant_velocity: predict with the last motion (else: no motion).
    polish: "point-to-line" (ours, ``plicp``: removes point-to-point's along-wall bias)
        or "none" (the dissertation's point-to-point result as it is).
    polish_degeneracy: the polish keeps the match along directions whose information is
        below this share of the best-observed one (0: plain least squares).
    max_age_scans: ours: forget old map points merged more than this many scans ago
        (None: the dissertation's rules alone; their kept points live until seen again).
    merge_flagged: merge a flagged scan (with enough points) at the prior pose, so that
        the map keeps up when the carrier walks into space no match could cover.
    """

    icp: IcpConfig = field(
        default_factory=lambda: IcpConfig(step_tolerance_m=1e-3, step_tolerance_rad=1e-3)
    )
    escape: EscapeConfig = field(default_factory=EscapeConfig)
    search: CoarseSearchConfig = field(default_factory=CoarseSearchConfig)
    merge: MergeConfig = field(default_factory=MergeConfig)
    coarse_search: str = "auto"
    poor_fit_m: float = 0.06
    fail_fit_m: float = 0.15
    crop_radius_m: float = 40.0
    constant_velocity: bool = True
    min_points: int = 20
    reverse_points: int = 180
    search_above_m: float = 0.3
    merge_flagged: bool = True
    polish: str = "point-to-line"
    max_age_scans: int | None = None
    polish_max_shift_m: float = 0.1
    polish_points: int = 2000
    polish_degeneracy: float = 0.0
    polish_max_turn_rad: float = np.deg2rad(3.0)
    search_above_rad: float = np.deg2rad(10.0)

    def __post_init__(self) -> None:
        if self.polish not in ("point-to-line", "none"):
            raise ConfigError(f"polish must be point-to-line or none, not {self.polish!r}")
        if self.coarse_search not in ("auto", "always", "never"):
            raise ConfigError(
                f"coarse_search must be auto, always or never, not {self.coarse_search!r}"
            )


@dataclass
class PointSlam:
    """The point-based SLAM cycle: ``update(scan)`` per scan."""

    config: PointSlamConfig = field(default_factory=PointSlamConfig)
    map_xy: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    T_map_laser: FloatArray = field(default_factory=lambda: np.zeros(3))
    velocity: FloatArray = field(default_factory=lambda: np.zeros(3))
    n_scans: int = 0
    map_born: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    _last_free: FreeSpace | None = None

    def update(self, scan: LaserScan) -> SlamStep:
        """Match, chain and merge one scan; flag it (and keep the prior) when it fails."""
        cfg = self.config
        pts = scan.points_xy()
        view = (scan.angle_min_rad, scan.angle_max_rad)
        self.n_scans += 1
        # the first scan is the original old scan
        if self.n_scans == 1 or len(self.map_xy) == 0:
            if len(pts) < cfg.min_points:
                self.n_scans = 0
                return self._flag(scan, self.T_map_laser, f"only {len(pts)} valid points")
            self.map_xy = se2_apply(self.T_map_laser, pts)
            self.map_born = np.zeros(len(pts), dtype=np.int64)
            self._last_free = FreeSpace(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges_m)
            return SlamStep(scan.t_s, self.T_map_laser.copy(), True, n_map_points=len(self.map_xy))
        # predict the pose with the last motion
        prior = (
            se2_compose(self.T_map_laser, self.velocity)
            if cfg.constant_velocity
            else self.T_map_laser.copy()
        )
        if len(pts) < cfg.min_points:
            return self._keep_prior(scan, prior, f"only {len(pts)} valid points")
        # match the old map (source) with the new scan (target), from the prediction
        src = self._crop(prior)
        tree = cKDTree(pts)
        free = FreeSpace(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges_m)
        T_still = se2_inverse(self.T_map_laser)  # T_laser_map if the sensor did not move
        rev = self._reverse(pts)
        best, q, restarts = icp_with_escape(
            src, pts, se2_inverse(prior), cfg.icp, cfg.escape, tree, view, free, rev
        )
        searched = False
        poor = cfg.coarse_search == "auto" and (not best.ok or q.score_m > cfg.poor_fit_m)
        # a poor fit: try from standing still, then search around it (no prior)
        if poor and cfg.constant_velocity and np.any(self.velocity != 0):
            res, rq, n = icp_with_escape(
                src, pts, T_still, cfg.icp, cfg.escape, tree, view, free, rev
            )
            restarts += n
            if res.ok and (not best.ok or rq.score_m < q.score_m):
                best, q = res, rq
            poor = not best.ok or q.score_m > cfg.poor_fit_m
        # a large step is outside ICP's reliable basin: search as well (ours)
        steps = np.array(
            [se2_relative(self.T_map_laser, se2_inverse(best.T_target_source)), self.velocity]
        )
        large = cfg.coarse_search == "auto" and bool(
            np.any(np.hypot(steps[:, 0], steps[:, 1]) > cfg.search_above_m)
            or np.any(np.abs(steps[:, 2]) > cfg.search_above_rad)
        )
        if cfg.coarse_search == "always" or poor or large:
            searched = True
            best, q = self._search(src, pts, tree, view, free, rev, T_still, best, q)
        if best.ok and cfg.polish == "point-to-line":
            best, q = self._polish(src, pts, tree, view, free, rev, best, q)
        if not best.ok:
            return self._keep_prior(scan, prior, best.reason, best, q, searched)
        if q.score_m > cfg.fail_fit_m:
            return self._keep_prior(
                scan, prior, f"poor fit: bounded mean residual {q.score_m:.3f} m", best, q, searched
            )
        # chain the pose (eq. 3.10) and merge by the three rules (III.D)
        T_new = chain_pose(np.zeros(3), best.T_target_source)  # inverse of T_laser_map
        self.velocity = se2_relative(self.T_map_laser, T_new)
        self.T_map_laser = T_new
        self._merge(pts, T_new, view)
        self._last_free = free
        return SlamStep(
            scan.t_s,
            T_new.copy(),
            True,
            match=best,
            fit=q,
            searched=searched,
            restarts=restarts,
            n_map_points=len(self.map_xy),
        )

    def _merge(self, pts: FloatArray, T_map_laser: FloatArray, view: tuple[float, float]) -> None:
        """The three merge rules (III.D), and our optional age limit on old points."""
        keep = old_points_kept(self.map_xy, T_map_laser, view, self.config.merge)
        if self.config.max_age_scans is not None:
            keep &= self.map_born >= self.n_scans - self.config.max_age_scans
        self.map_xy = np.vstack([se2_apply(T_map_laser, pts), self.map_xy[keep]])
        self.map_born = np.concatenate(
            [np.full(len(pts), self.n_scans, dtype=np.int64), self.map_born[keep]]
        )

    def _polish(
        self,
        src: FloatArray,
        pts: FloatArray,
        tree: cKDTree,
        view: tuple[float, float],
        free: FreeSpace,
        rev: ReverseCheck | None,
        best: MatchResult,
        q: FitQuality,
    ) -> tuple[MatchResult, FitQuality]:
        """Refine the match by point-to-line ICP; keep it unless it jumps away.

        The fit score is a point-to-point measure and prefers the biased point-to-point
        pose, so the polish is accepted whenever it stays within polish_max_shift_m
        and polish_max_turn_rad of the match it starts from.
        """
        cfg = replace(self.config.icp, min_downsampled_points=self.config.polish_points)
        res = icp_point_to_line(
            src,
            pts,
            best.T_target_source,
            cfg,
            tree,
            view,
            scan_normals(pts),
            self.config.polish_degeneracy,
        )
        if not res.ok:
            return best, q
        d = se2_relative(best.T_target_source, res.T_target_source)
        if (
            float(np.hypot(d[0], d[1])) > self.config.polish_max_shift_m
            or abs(float(d[2])) > self.config.polish_max_turn_rad
        ):
            return best, q
        return res, q  # the fit of the match it polished (the score cannot tell them apart)

    def _reverse(self, pts: FloatArray) -> ReverseCheck | None:
        """The check of the new scan against the free space of the last merged scan."""
        if self._last_free is None:
            return None
        step = max(1, len(pts) // self.config.reverse_points)
        return ReverseCheck(self._last_free, self.T_map_laser.copy(), pts[::step])

    def _crop(self, prior: FloatArray) -> FloatArray:
        d = np.linalg.norm(self.map_xy - prior[:2], axis=1)
        return self.map_xy[d <= self.config.crop_radius_m]

    def _search(
        self,
        src: FloatArray,
        pts: FloatArray,
        tree: cKDTree,
        view: tuple[float, float],
        free: FreeSpace,
        rev: ReverseCheck | None,
        T_center: FloatArray,
        best: MatchResult,
        q: FitQuality,
    ) -> tuple[MatchResult, FitQuality]:
        """Refine each of the coarse search's best guesses by ICP; keep the best fit."""
        cap = self.config.escape.quality_cap_m
        for T_guess, _score in coarse_search(src, pts, T_center, self.config.search, free, view):
            res = icp_point_to_point(src, pts, T_guess, self.config.icp, tree, view)
            if not res.ok:
                continue
            rq = fit_quality(
                src, tree, res.T_target_source, view, cap, free_space=free, reverse=rev
            )
            if not best.ok or rq.score_m < q.score_m:
                best, q = res, rq
        return best, q

    def _keep_prior(
        self,
        scan: LaserScan,
        prior: FloatArray,
        reason: str,
        match: MatchResult | None = None,
        fit: FitQuality | None = None,
        searched: bool = False,
    ) -> SlamStep:
        self.T_map_laser = prior
        pts = scan.points_xy()
        if self.config.merge_flagged and len(pts) >= self.config.min_points:
            # merge the unmatched scan at the prior, so the map follows into new space
            view = (scan.angle_min_rad, scan.angle_max_rad)
            self._merge(pts, prior, view)
            self._last_free = FreeSpace(scan.angle_min_rad, scan.angle_increment_rad, scan.ranges_m)
        return SlamStep(
            scan.t_s,
            prior.copy(),
            False,
            reason,
            match=match,
            fit=fit,
            searched=searched,
            n_map_points=len(self.map_xy),
        )

    def _flag(self, scan: LaserScan, pose: FloatArray, reason: str) -> SlamStep:
        return SlamStep(scan.t_s, pose.copy(), False, reason, n_map_points=len(self.map_xy))


def run_point_slam(
    scans: Sequence[LaserScan],
    config: PointSlamConfig | None = None,
    on_progress: Callable[[int, int], None] | None = None,
) -> tuple[Trajectory2D, FloatArray, list[SlamStep]]:
    """Run the cycle over scans: (trajectory T_map_laser, point map, per-scan steps).

    The flags are the returned steps' ``ok`` and ``reason``.
    """
    slam = PointSlam(config if config is not None else PointSlamConfig())
    steps: list[SlamStep] = []
    for i, scan in enumerate(scans):
        steps.append(slam.update(scan))
        if on_progress is not None:
            on_progress(i + 1, len(scans))
    flagged = int(sum(not s.ok for s in steps))
    traj = trajectory_of(steps, meta={"mode": "point", "flagged": flagged})
    return traj, slam.map_xy.copy(), steps
