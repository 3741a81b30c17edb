"""Graph SLAM for 2D laser scans: a scan-to-map front end, keyframes, loop closure, gtsam.

Every scan (the front end, real time):

    predict the pose: the odometry's motion since the last scan when there is odometry
        (``odometry.OdometryPrior``: wheels, or a walker's foot-IMU dead reckoning),
        else the last velocity times the time since the last scan; across a jump in the
        odometry the last velocity is the prior and the odometry's motion a second
        hypothesis (its scans may have jumped with it: a log's buffered burst)
    match the scan with the local map (the points of the last ``local_keyframes``
        keyframes) from the prediction, the prediction as a weak prior
        (``register``: point-to-line on the map's line-like points, point-to-point
        elsewhere; the share of line pairs is reported)
    a poor match (few points within 0.1 m of the map): a correlative search around the
        prediction (``search.coarse_search``) and a second match from its best poses;
        still poor: keep the prediction and flag the scan
    moved ``keyframe_m`` / ``keyframe_rad`` since the last keyframe: make one

Every keyframe (the back end):

    a node, and an edge from the last keyframe (the front end's relative pose)
    a loop closure against older submaps (``loops.close_loop``: position candidates,
        a correlative place check, verification); a verified loop is an edge with a
        robust kernel, and the graph is optimised (``posegraph``, gtsam)
    the optimised keyframe poses move the local map and the current pose

Every scan's pose is its keyframe's pose composed with the front end's motion since that
keyframe, so the trajectory, the point map and the line map all follow the optimised
graph.  Times (with a ``clock``, e.g. ``time.process_time``; the pure package reads none
itself): seconds of the front end and of the back end per scan, apart.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray, IntArray
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_relative
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.mapping.loopcheck import ConsistencyConfig, LoopFilter, LoopStats
from freewalk.mapping.loops import LoopConfig, LoopEdge, close_loop
from freewalk.mapping.odometry import OdometryPrior
from freewalk.mapping.pointmap import PointMap, voxel_filter
from freewalk.mapping.posegraph import PoseGraph
from freewalk.mapping.register import RegisterConfig, Registration, register
from freewalk.mapping.search import CoarseSearchConfig, coarse_search_about_sensor

ProgressFn = Callable[[int, int], None]


@dataclass(frozen=True)
class GraphSlamConfig:
    """The front end's and the back end's parameters (ours; see the module docstring)."""

    scan_voxel_m: float = 0.05
    max_scan_points: int = 500
    max_range_m: float = 25.0
    map_voxel_m: float = 0.05
    local_keyframes: int = 15
    keyframe_m: float = 0.3
    keyframe_rad: float = np.deg2rad(10.0)
    min_points: int = 20
    good_fraction: float = 0.6  # a match with fewer points this near the map is poor
    fail_fraction: float = 0.3  # below this after the search: flag, keep the prediction
    max_speed_m_s: float = 3.0
    max_turn_rad_s: float = 4.0
    odometry_sigma: tuple[float, float, float] = (0.05, 0.05, np.deg2rad(10.0))
    hypothesis_m: float = 0.03  # match from both predictions when they differ this much
    hypothesis_rad: float = np.deg2rad(1.0)
    velocity_sigma: tuple[float, float, float] = (0.3, 0.3, np.deg2rad(10.0))
    edge_sigma: tuple[float, float, float] = (0.02, 0.02, np.deg2rad(0.5))
    flagged_edge_sigma: tuple[float, float, float] = (0.3, 0.3, np.deg2rad(5.0))
    register: RegisterConfig = field(default_factory=RegisterConfig)
    search: CoarseSearchConfig = field(
        default_factory=lambda: CoarseSearchConfig(
            x_window_m=0.5, y_window_m=0.5, yaw_window_rad=np.deg2rad(20.0), free_penalty=0.0
        )
    )
    # without odometry, a step beyond ICP's basin (scans 1 m / 35 deg apart: keyframe
    # logs) gets a wide search about the last pose (windows: 99 % of those logs' steps)
    search_above_m: float = 0.3
    search_above_rad: float = np.deg2rad(10.0)
    wide_search: CoarseSearchConfig = field(
        default_factory=lambda: CoarseSearchConfig(free_penalty=0.0)
    )
    loops: LoopConfig = field(default_factory=LoopConfig)
    consistency: ConsistencyConfig = field(default_factory=ConsistencyConfig)
    loop_closure: bool = True
    gnc_final: bool = True  # the last optimisation by GNC (TLS): drops loops that disagree


@dataclass(frozen=True)
class ScanRecord:
    """One scan's outcome in the front end."""

    t_s: float
    keyframe: int  # the keyframe this scan's pose is relative to
    T_kf_laser: FloatArray
    ok: bool
    searched: bool
    inlier_fraction: float
    line_fraction: float
    front_s: float
    back_s: float


@dataclass(frozen=True, eq=False)
class GraphSlamResult:
    """The optimised trajectory, keyframes, loop edges, per-scan records."""

    trajectory: Trajectory2D
    keyframe_poses: FloatArray
    keyframe_scans: IntArray
    keyframe_points: list[FloatArray]
    loops: list[LoopEdge]
    records: list[ScanRecord]
    optimize_s: float
    odometry_jumps: int
    loop_stats: LoopStats = field(default_factory=LoopStats)

    def point_map(self, voxel_m: float = 0.05) -> FloatArray:
        """All keyframe points at the optimised poses, thinned."""
        pts = [
            se2_apply(T, p) for T, p in zip(self.keyframe_poses, self.keyframe_points, strict=True)
        ]
        return voxel_filter(np.vstack(pts) if pts else np.zeros((0, 2)), voxel_m)


def _differs(a: FloatArray, b: FloatArray, dist_m: float, angle_rad: float) -> bool:
    d = se2_relative(a, b)
    return bool(np.hypot(d[0], d[1]) > dist_m or abs(d[2]) > angle_rad)


def _better(a: Registration, b: Registration) -> bool:
    """More of the scan on the map wins; a near tie goes to the smaller RMSE."""
    if abs(a.inlier_fraction - b.inlier_fraction) > 0.02:
        return a.inlier_fraction > b.inlier_fraction
    return a.rmse_m < b.rmse_m


def scan_points(scan: LaserScan, config: GraphSlamConfig) -> FloatArray:
    """The scan's valid returns within max_range_m, voxel-thinned, at most max_scan_points."""
    p = scan.points_xy()
    p = p[np.hypot(p[:, 0], p[:, 1]) <= config.max_range_m]
    p = voxel_filter(p, config.scan_voxel_m)
    if len(p) > config.max_scan_points:
        p = p[:: int(np.ceil(len(p) / config.max_scan_points))]
    return p


@dataclass
class GraphSlam:
    """Front end + pose graph: ``update(scan)`` per scan, ``result()`` at the end."""

    config: GraphSlamConfig = field(default_factory=GraphSlamConfig)
    odometry: OdometryPrior | None = None
    graph: PoseGraph = field(default_factory=PoseGraph)
    kf_points: list[FloatArray] = field(default_factory=list)
    kf_scans: list[int] = field(default_factory=list)
    loops: list[LoopEdge] = field(default_factory=list)
    records: list[ScanRecord] = field(default_factory=list)
    optimize_s: float = 0.0
    _T: FloatArray = field(default_factory=lambda: np.zeros(3))
    _velocity: FloatArray = field(default_factory=lambda: np.zeros(3))  # per second, laser frame
    _t_last: float | None = None
    _local: PointMap | None = None
    clock: Callable[[], float] | None = None  # e.g. time.process_time: per-scan CPU figures
    loop_filter: LoopFilter | None = None

    def __post_init__(self) -> None:
        if self.loop_filter is None:
            self.loop_filter = LoopFilter(self.config.consistency, self.config.loops.sigmas)

    def _now(self) -> float:
        return self.clock() if self.clock is not None else 0.0

    def update(self, scan: LaserScan) -> ScanRecord:
        """Match one scan, make a keyframe when due, close loops; returns its record."""
        c0 = self._now()
        cfg = self.config
        pts = scan_points(scan, cfg)
        if not self.graph.poses:
            if len(pts) < cfg.min_points:
                return self._record(scan, False, False, None, c0, 0.0)
            return self._first(scan, pts, c0)
        # predict the pose: odometry, else constant velocity; both when they differ
        dt = scan.t_s - (self._t_last if self._t_last is not None else scan.t_s)
        guesses = [se2_compose(self._T, self._velocity * max(dt, 0.0))]
        sigma = cfg.velocity_sigma
        odo = jump = None
        if self.odometry is not None and self._t_last is not None:
            odo = self.odometry.motion(self._t_last, scan.t_s)
            if odo is None:  # across a jump: not the prior, but a hypothesis for the scan
                jump = self.odometry.motion(self._t_last, scan.t_s, across_jumps=True)
        if odo is not None:
            guesses.insert(0, se2_compose(self._T, odo))
            sigma = cfg.odometry_sigma
        elif jump is not None:
            guesses.append(se2_compose(self._T, jump))
        pred = guesses[0]
        # match the scan with the local map; search around the prediction if poor
        reg, searched = self._match(pts, guesses, sigma, odo is not None)
        ok = reg is not None and reg.inlier_fraction >= cfg.fail_fraction
        T_new = reg.T_map_laser if ok and reg is not None else pred
        self._advance(T_new, scan.t_s, dt, ok)
        # a keyframe when the sensor has moved enough
        back = 0.0
        kf = self.graph.poses[-1]
        step = se2_relative(kf, self._T)
        if np.hypot(step[0], step[1]) >= cfg.keyframe_m or abs(step[2]) >= cfg.keyframe_rad:
            front_end = self._now() - c0
            b0 = self._now()
            self._keyframe(len(self.records), pts, step, ok)
            back = self._now() - b0
            return self._record(scan, ok, searched, reg, c0, back, front_end)
        return self._record(scan, ok, searched, reg, c0, back)

    # ---------------------------------------------------------------- front end
    def _first(self, scan: LaserScan, pts: FloatArray, c0: float) -> ScanRecord:
        self.graph.add_node(self._T)
        self.kf_points.append(pts)
        self.kf_scans.append(len(self.records))
        self._rebuild_local()
        self._t_last = scan.t_s
        return self._record(scan, True, False, None, c0, 0.0)

    def _match(
        self, pts: FloatArray, guesses: list[FloatArray], sigma: ArrayLike, predicted: bool
    ) -> tuple[Registration | None, bool]:
        """The best match from the predictions (odometry first); a search when all are poor.

        Without odometry (``predicted`` False) a step beyond ICP's basin also gets a wide
        search about the last pose: the last velocity does not predict a keyframe log's
        0.7-1 m, 20-35 deg steps; odometry does (the bags' 0.2 m, 20 deg steps at 5 Hz).
        """
        cfg = self.config
        if len(pts) < cfg.min_points or self._local is None:
            return None, False
        best: Registration | None = None
        for k, guess in enumerate(guesses):
            if k and not _differs(guess, guesses[0], cfg.hypothesis_m, cfg.hypothesis_rad):
                continue
            reg = register(pts, self._local, guess, cfg.register, guesses[0], sigma)
            if reg.ok and (best is None or _better(reg, best)):
                best = reg
        large = not predicted and any(
            _differs(self._T, T, cfg.search_above_m, cfg.search_above_rad)
            for T in [guesses[0]] + ([best.T_map_laser] if best is not None else [])
        )
        if best is not None and best.inlier_fraction >= cfg.good_fraction and not large:
            return best, False
        # a poor match: correlative search around the prediction, re-match from its best;
        # a large step (a keyframe log): a wide search about the last pose too
        searches = [(guesses[0], cfg.search)] + ([(self._T, cfg.wide_search)] if large else [])
        for center, scfg in searches:
            for T_guess, _ in coarse_search_about_sensor(pts, self._local.points, center, scfg):
                trial = register(pts, self._local, T_guess, cfg.register)
                if trial.ok and (best is None or _better(trial, best)):
                    best = trial
        return best, True

    def _advance(self, T_new: FloatArray, t_s: float, dt: float, ok: bool) -> None:
        cfg = self.config
        step = se2_relative(self._T, T_new)
        if ok and dt > 0:
            v = step / dt
            speed = float(np.hypot(v[0], v[1]))
            if speed > cfg.max_speed_m_s:
                v[:2] *= cfg.max_speed_m_s / speed
            v[2] = float(np.clip(v[2], -cfg.max_turn_rad_s, cfg.max_turn_rad_s))
            self._velocity = v
        self._T = T_new
        self._t_last = t_s

    def _rebuild_local(self) -> None:
        n = self.config.local_keyframes
        poses, pts = self.graph.poses[-n:], self.kf_points[-n:]
        cloud = np.vstack([se2_apply(T, p) for T, p in zip(poses, pts, strict=True)])
        self._local = PointMap.build(cloud, self.config.map_voxel_m)

    # ---------------------------------------------------------------- back end
    def _keyframe(self, scan_index: int, pts: FloatArray, step: FloatArray, ok: bool) -> None:
        cfg = self.config
        prev = len(self.graph.poses) - 1
        k = self.graph.add_node(self._T)
        self.graph.add_edge(prev, k, step, cfg.edge_sigma if ok else cfg.flagged_edge_sigma)
        self.kf_points.append(pts)
        self.kf_scans.append(scan_index)
        if cfg.loop_closure:
            loop = close_loop(self.graph.poses, self.kf_points, k, cfg.loops)
            assert self.loop_filter is not None
            added = (
                self.loop_filter.offer(loop, self.graph.poses, self.graph.relative_covariance)
                if loop is not None
                else []
            )
            for lp in added:
                self.loops.append(lp)
                self.graph.add_edge(lp.j, lp.k, lp.T_j_k, cfg.loops.sigmas, loop=True)
            if added:
                o0 = self._now()
                self.graph.optimize()
                self.optimize_s += self._now() - o0
                self._T = self.graph.poses[-1].copy()
        self._rebuild_local()

    def _record(
        self,
        scan: LaserScan,
        ok: bool,
        searched: bool,
        reg: Registration | None,
        c0: float,
        back_s: float,
        front_s: float | None = None,
    ) -> ScanRecord:
        kf = max(len(self.graph.poses) - 1, 0)
        T_kf = self.graph.poses[kf] if self.graph.poses else np.zeros(3)
        rec = ScanRecord(
            t_s=scan.t_s,
            keyframe=kf,
            T_kf_laser=se2_relative(T_kf, self._T),
            ok=ok,
            searched=searched,
            inlier_fraction=reg.inlier_fraction if reg is not None else 0.0,
            line_fraction=reg.line_fraction if reg is not None else 0.0,
            front_s=front_s if front_s is not None else self._now() - c0 - back_s,
            back_s=back_s,
        )
        self.records.append(rec)
        return rec

    def result(self) -> GraphSlamResult:
        """The trajectory from the optimised keyframe poses (one final optimisation)."""
        stats = self.loop_filter.stats if self.loop_filter is not None else LoopStats()
        if self.graph.poses and self.graph.n_loops:
            o0 = self._now()
            n_before = len(self.graph.dropped)
            self.graph.optimize(gnc=self.config.gnc_final)
            self.optimize_s += self._now() - o0
            gone = {(e.i, e.j) for e in self.graph.dropped[n_before:]}
            stats.dropped_by_gnc += len(gone)
            self.loops = [lp for lp in self.loops if (lp.j, lp.k) not in gone]
        P = np.asarray(self.graph.poses, dtype=float).reshape(-1, 3)
        recs = self.records
        if len(P):
            poses = se2_compose(
                P[[r.keyframe for r in recs]], np.array([r.T_kf_laser for r in recs])
            )
        else:
            poses = np.zeros((len(recs), 3))
        traj = Trajectory2D(
            t_s=np.array([r.t_s for r in recs], dtype=float),
            poses=np.asarray(poses, dtype=float).reshape(-1, 3),
            frame="map",
            child_frame="laser",
            meta={"ok": [r.ok for r in recs], "mode": "graph"},
        )
        return GraphSlamResult(
            trajectory=traj,
            keyframe_poses=P,
            keyframe_scans=np.asarray(self.kf_scans, dtype=np.int64),
            keyframe_points=list(self.kf_points),
            loops=list(self.loops),
            records=list(recs),
            optimize_s=self.optimize_s,
            odometry_jumps=self.odometry.jumps if self.odometry is not None else 0,
            loop_stats=stats,
        )


def run_graph_slam(
    scans: Sequence[LaserScan],
    config: GraphSlamConfig | None = None,
    odometry: OdometryPrior | None = None,
    on_progress: ProgressFn | None = None,
    clock: Callable[[], float] | None = None,
) -> GraphSlamResult:
    """Graph SLAM over a recording; odometry (T_odom_base over time) is optional."""
    slam = GraphSlam(config if config is not None else GraphSlamConfig(), odometry, clock=clock)
    for i, scan in enumerate(scans):
        slam.update(scan)
        if on_progress is not None:
            on_progress(i + 1, len(scans))
    return slam.result()
