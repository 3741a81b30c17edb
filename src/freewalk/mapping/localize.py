"""Localisation against a fixed line map (dissertation Ch. IV-C, Fig. 52-55).

The separated localisation is the line-based SLAM cycle without the merge: every
new scan is matched against the map built beforehand, and the map is never
changed, so the error of one cycle does not carry into the next (the
dissertation's argument for bounded error).  Per scan:

1. Predict the pose: the caller's prior (odometry, the runtime's fused pose) or,
   without one, the last pose moved by the last motion (constant velocity).
2. Match the scan's points against the map by line-to-point ICP, with the
   local-minimum escape (:mod:`freewalk.mapping.line_icp`).
3. Accept the match when it is ok; otherwise keep the prediction and flag the scan.

:class:`Localizer` is the step function (``update(scan, T_prior)``);
:func:`localize_scans` is the batch helper.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.mapping.escape import LINE_ESCAPE, EscapeConfig
from freewalk.mapping.line_icp import LineIcpConfig, SegmentIndex, match_with_escape
from freewalk.mapping.linemap import LineMap
from freewalk.mapping.motion import (
    MAX_SPEED_M_S,
    MAX_TURN_RAD_S,
    TIME_CONSTANT_S,
    VelocityPrior,
)

ProgressFn = Callable[[int, int], None]


@dataclass(frozen=True)
class LocalizerConfig:
    """Localisation parameters (Ch. IV-C); the matcher's own are in ``icp`` and ``escape``."""

    icp: LineIcpConfig = field(default_factory=LineIcpConfig)
    escape: EscapeConfig = LINE_ESCAPE
    constant_velocity: bool = True  # predict with the last motion when no prior is given
    max_speed_m_s: float = MAX_SPEED_M_S  # the predicted motion is clamped to these
    max_turn_rad_s: float = MAX_TURN_RAD_S
    motion_time_constant_s: float = TIME_CONSTANT_S  # the velocity prior's filter
    min_points: int = 20  # a scan with fewer valid returns is not matched


@dataclass(frozen=True)
class LocalizationResult:
    """One scan's pose in the map; ``ok`` False means the prediction was kept."""

    t_s: float
    T_map_laser: FloatArray
    ok: bool
    rmse_m: float
    n_pairs: int
    iterations: int
    restarts: int
    inlier_fraction: float
    reason: str = ""


class Localizer:
    """Scan-by-scan localisation against a fixed LineMap (the step function)."""

    def __init__(
        self,
        line_map: LineMap,
        config: LocalizerConfig | None = None,
        T_init: ArrayLike | None = None,
    ) -> None:
        self.config = config or LocalizerConfig()
        self.line_map = line_map
        self.index = SegmentIndex(line_map.segments, self.config.icp.sample_spacing_m)
        self._pose = np.zeros(3) if T_init is None else np.asarray(T_init, dtype=float).copy()
        c = self.config
        self._prior = VelocityPrior(c.max_speed_m_s, c.max_turn_rad_s, c.motion_time_constant_s)

    @property
    def pose(self) -> FloatArray:
        """The last estimate T_map_laser."""
        return self._pose.copy()

    def reset(self, T_map_laser: ArrayLike) -> None:
        """Start again from a known pose (no motion)."""
        self._pose = np.asarray(T_map_laser, dtype=float).copy()
        self._prior.reset()

    def predict(self, t_s: float | None = None) -> FloatArray:
        """Step 1 without a prior: the last pose moved on by the velocity to time t_s
        (to one more interval like the last when t_s is not given)."""
        if not self.config.constant_velocity:
            return self._pose.copy()
        return self._prior.predict(self._pose, t_s)

    def _remember(self, t_s: float, T: FloatArray) -> None:
        """Update the velocity with the motion to T and keep T as the last pose."""
        self._prior.moved(self._pose, T, t_s)
        self._pose = T.copy()

    def update(self, scan: LaserScan, T_prior: ArrayLike | None = None) -> LocalizationResult:
        """Locate one scan in the map; returns its pose T_map_laser."""
        prior = self.predict(scan.t_s) if T_prior is None else np.asarray(T_prior, dtype=float)
        points = scan.points_xy()
        if points.shape[0] < self.config.min_points:
            return self._keep(scan.t_s, prior, f"too few valid points ({points.shape[0]})")
        # Step 2: line-to-point ICP with the escape.
        match, restarts = match_with_escape(
            points, self.index, prior, self.config.icp, self.config.escape
        )
        if not match.ok:
            return self._keep(scan.t_s, prior, match.reason, match)
        # Step 3: accept; remember the motion for the next prediction.
        T = match.T_target_source
        self._remember(scan.t_s, T)
        return LocalizationResult(
            t_s=scan.t_s,
            T_map_laser=T.copy(),
            ok=True,
            rmse_m=match.rmse_m,
            n_pairs=match.n_pairs,
            iterations=match.iterations,
            restarts=restarts,
            inlier_fraction=match.inlier_fraction,
        )

    def _keep(
        self, t_s: float, prior: FloatArray, reason: str, match: object | None = None
    ) -> LocalizationResult:
        """A failed scan: keep the prediction, flag it, go on."""
        self._remember(t_s, prior)
        rmse = float(getattr(match, "rmse_m", float("inf")))
        return LocalizationResult(
            t_s=t_s,
            T_map_laser=prior.copy(),
            ok=False,
            rmse_m=rmse,
            n_pairs=int(getattr(match, "n_pairs", 0)),
            iterations=int(getattr(match, "iterations", 0)),
            restarts=0,
            inlier_fraction=float(getattr(match, "inlier_fraction", 0.0)),
            reason=reason,
        )


@dataclass(frozen=True)
class SearchConfig:
    """The coarse global search for the first pose (a choice: the dissertation starts at a
    known origin).  Poses on a grid are scored by how many scan points land on the map."""

    step_m: float = 1.0  # position grid over the map's bounds
    step_rad: float = float(np.deg2rad(10.0))  # heading grid
    n_points: int = 60  # scan points used for scoring
    inlier_m: float = 0.3  # a point within this of the map counts
    clearance_m: float = 0.3  # candidate positions at least this far from every wall
    n_refine: int = 12  # best candidates refined by ICP


def global_localize(
    line_map: LineMap,
    scan: LaserScan,
    config: LocalizerConfig | None = None,
    search: SearchConfig | None = None,
) -> LocalizationResult:
    """The pose of one scan in the map with no prior: grid search, then ICP on the best.

    A symmetric room (a plain rectangle) has several equally good answers; the
    search returns one of them.
    """
    cfg, sc = config or LocalizerConfig(), search or SearchConfig()
    loc = Localizer(line_map, cfg)
    tree = loc.index.tree
    pts = scan.points_xy()
    if tree is None or pts.shape[0] < cfg.min_points:
        return loc._keep(scan.t_s, np.zeros(3), "no map or too few points for the search")
    sub = pts[np.linspace(0, len(pts) - 1, min(sc.n_points, len(pts))).astype(int)]
    x0, y0, x1, y1 = line_map.bounds()
    gx, gy = np.meshgrid(np.arange(x0, x1, sc.step_m), np.arange(y0, y1, sc.step_m))
    cand = np.column_stack([gx.ravel(), gy.ravel()])
    cand = cand[tree.query(cand, k=1)[0] >= sc.clearance_m]
    scored: list[tuple[float, FloatArray]] = []
    for h in np.arange(-np.pi, np.pi, sc.step_rad):
        # Score every position at this heading: scan points within inlier_m of the map.
        c, s = np.cos(h), np.sin(h)
        rot = sub @ np.array([[c, s], [-s, c]])
        d, _ = tree.query(
            (cand[:, None, :] + rot[None]).reshape(-1, 2), k=1, distance_upper_bound=sc.inlier_m
        )
        score = np.isfinite(d).reshape(len(cand), -1).sum(axis=1)
        for k in np.argsort(-score)[: sc.n_refine]:
            scored.append((float(score[k]), np.array([cand[k, 0], cand[k, 1], h])))
    scored.sort(key=lambda item: -item[0])
    best: LocalizationResult | None = None
    for _, T in scored[: sc.n_refine]:
        loc.reset(T)
        res = loc.update(scan, T_prior=T)
        if res.ok and (
            best is None
            or (res.inlier_fraction, -res.rmse_m) > (best.inlier_fraction, -best.rmse_m)
        ):
            best = res
    if best is None:
        return loc._keep(
            scan.t_s, scored[0][1] if scored else np.zeros(3), "the global search found no pose"
        )
    return best


def localize_scans(
    line_map: LineMap,
    scans: Sequence[LaserScan],
    T_init: ArrayLike,
    config: LocalizerConfig | None = None,
    on_progress: ProgressFn | None = None,
) -> tuple[Trajectory2D, list[LocalizationResult]]:
    """Localise every scan (the batch helper); one pose per scan, in the map's frame."""
    loc = Localizer(line_map, config, T_init)
    results: list[LocalizationResult] = []
    for i, scan in enumerate(scans):
        results.append(loc.update(scan))
        if on_progress is not None:
            on_progress(i + 1, len(scans))
    poses = np.array([r.T_map_laser for r in results]).reshape(-1, 3)
    traj = Trajectory2D(
        t_s=np.array([s.t_s for s in scans], dtype=float),
        poses=poses,
        frame=line_map.frame,
        child_frame="laser",
        meta={"ok": [r.ok for r in results]},
    )
    return traj, results
