"""The ``map`` and ``localize`` jobs: sources in, maps, trajectories, figures and errors out.

``map_source`` and ``localize_source`` are the library calls behind
``freewalk map`` and ``freewalk localize``.  A SOURCE is a recording (a CARMEN log
or a ROS bag, through :func:`freewalk.logs.sources.load_laser_log`) or
``sim:ROOM`` (a simulated walk with the UTM-30LX model, :mod:`freewalk.sim.carrier`).

Frames: ``map`` mode gives one pose per scan in the first scan's frame (eq. 3.11);
its ground truth is re-expressed in that frame, and the map file records the true
pose of that frame in the source's world (``provenance["T_world_map"]``) when the
source has ground truth.  ``localize`` gives poses in the map's frame and
uses ``T_world_map`` to express the new source's ground truth in it.
Output files are written atomically.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from freewalk.errors import ConfigError, InputError, MapError
from freewalk.geometry.se2 import se2_compose, se2_inverse
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.logs.sources import LaserLog, load_laser_log
from freewalk.logsetup import get_logger, stage
from freewalk.mapping.graph_slam import GraphSlamResult
from freewalk.mapping.line_merge import MERGE_RULES, merge_lines
from freewalk.mapping.linemap import LineMap, transform_segments
from freewalk.mapping.lines import extract_segments
from freewalk.mapping.localize import LocalizerConfig, global_localize, localize_scans
from freewalk.mapping.mapbuild import MapBuildConfig, build_map_separated
from freewalk.mapping.odometry import OdometryPrior
from freewalk.mapping.slam_line import LineSlamConfig, run_line_slam

logger = get_logger(__name__)

ProgressFn = Callable[[int, int], None]
MODES = ("graph", "line", "point")
WALKS = ("loop", "random")


@dataclass(frozen=True, eq=False)
class MappingReport:
    """What ``freewalk map`` / ``freewalk localize`` print and write."""

    log: LaserLog
    line_map: LineMap
    trajectory: Trajectory2D
    ground_truth: Trajectory2D | None
    summary: dict[str, object] = field(default_factory=dict)
    graph: GraphSlamResult | None = None  # the graph SLAM's keyframes and loop closures


def load_source(
    source: str,
    seed: int = 0,
    laser_topic: str | None = None,
    walk: str = "loop",
    length_m: float = 60.0,
) -> LaserLog:
    """A LaserLog from a file or from ``sim:ROOM`` (a walk of ``walk`` kind and length)."""
    with stage(logger, f"read {source}") as figures:
        laser_log = _load_source(source, seed, laser_topic, walk, length_m)
        scans = laser_log.scans
        figures["scans"] = len(scans)
        if scans:
            figures["beams"] = len(scans[0].ranges_m)
            figures["seconds"] = scans[-1].t_s - scans[0].t_s
        figures["ground truth"] = "yes" if laser_log.ground_truth is not None else "no"
        for key in ("timestamps", "rejected", "dropped"):
            if key in laser_log.meta:
                figures[key] = laser_log.meta[key]
    return laser_log


def _load_source(
    source: str, seed: int, laser_topic: str | None, walk: str, length_m: float
) -> LaserLog:
    if source.startswith("sim:"):
        from freewalk.logs.rooms import load_room
        from freewalk.sim.carrier import simulate_walk

        if walk not in WALKS:
            raise ConfigError(f"--walk must be one of {', '.join(WALKS)}, got {walk!r}")
        return simulate_walk(load_room(source[4:]), walk, length_m, seed)
    log = load_laser_log(source, laser_topic)
    if not log.scans:
        raise InputError("the log holds no laser scans", path=source)
    return log


class _Timer:
    """Per-scan wall time from the progress callback (called once after each scan)."""

    def __init__(self, forward: ProgressFn | None) -> None:
        self.forward = forward
        self.ms: list[float] = []
        self._t = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        self.ms.append(1e3 * (now - self._t))
        self._t = now
        logger.debug("scan %d/%d: %.1f ms", done, total, self.ms[-1])
        if self.forward is not None:
            self.forward(done, total)


def _in_frame(T_world_frame: ArrayLike, gt: Trajectory2D, frame: str) -> Trajectory2D:
    poses = se2_compose(se2_inverse(T_world_frame), gt.poses)
    return Trajectory2D(t_s=gt.t_s.copy(), poses=poses, frame=frame, child_frame="laser")


def _summary(
    log: LaserLog, traj: Trajectory2D, gt: Trajectory2D | None, ms: list[float], ok: list[bool]
) -> dict[str, object]:
    from freewalk.mapping.metrics import evaluate

    out: dict[str, object] = {
        "source": log.source,
        "scans": len(traj),
        "flagged_scans": int(len(ok) - sum(ok)),
        "wall_ms_per_scan_p50": float(np.median(ms)) if ms else float("nan"),
        "wall_ms_per_scan_p95": float(np.percentile(ms, 95)) if ms else float("nan"),
        "path_length_m": traj.path_length_m(),
    }
    if gt is not None and len(gt) == len(traj) and len(traj) > 1:
        err = np.hypot(*(traj.positions_xy - gt.positions_xy).T)
        e = evaluate(traj.poses, gt.poses)
        out.update(
            {
                "position_error_rms_m": float(np.sqrt(np.mean(err**2))),
                "position_error_p99_m": float(np.percentile(err, 99)),
                "end_point_error_m": float(err[-1]),
                "ate_rmse_aligned_m": e.ate_m.rmse,
                "relative_error_per_step_m": e.rel_step_m.mean,
            }
        )
    return out


def _point_mode(log: LaserLog, on_progress: ProgressFn) -> tuple[LineMap, Trajectory2D]:
    """Point SLAM (freewalk.mapping.slam_point); the map gets lines of keyframe scans too."""
    from freewalk.mapping.slam_point import run_point_slam

    traj, map_xy, _ = run_point_slam(log.scans, on_progress=on_progress)
    segs, last = np.empty((0, 4)), None
    for scan, T in zip(log.scans, traj.poses, strict=True):
        if last is not None and np.hypot(*(T[:2] - last[:2])) < 1.0:
            continue  # lines of scans 1 m apart, placed at the point-SLAM poses
        new = transform_segments(T, extract_segments(scan.points_xy()))
        segs = merge_lines(
            segs, new, T, "replace", (scan.angle_min_rad, scan.angle_max_rad), scan.range_max_m
        )
        last = T
    return LineMap(segments=segs, points=map_xy, provenance={"builder": "point-slam"}), traj


def _build(
    log: LaserLog, mode: str, separated: bool, merge_rule: str | None, timer: _Timer
) -> tuple[LineMap, Trajectory2D]:
    """The map and trajectory of one of the three builders."""
    if mode == "point":
        return _point_mode(log, timer)
    if separated:
        build = MapBuildConfig()
        if merge_rule is not None:
            build = replace(build, slam=replace(build.slam, merge_rule=merge_rule))
        return build_map_separated(log.scans, build, on_progress=timer)
    slam = LineSlamConfig(merge_rule=merge_rule or "view")
    line_map, traj, _ = run_line_slam(log.scans, slam, on_progress=timer)
    return line_map, traj


def _stage_figures(traj: Trajectory2D, ms: list[float]) -> dict[str, object]:
    """What -v reports of a SLAM or localisation stage."""
    ok: list[object] = list(traj.meta.get("ok", []))  # type: ignore[call-overload]
    figures: dict[str, object] = {"poses": len(traj), "path m": traj.path_length_m()}
    if ok:
        figures["flagged"] = sum(not bool(v) for v in ok)
    if ms:
        figures["wall_ms_per_scan_p50"] = float(np.median(ms))
    return figures


def _log_errors(summary: dict[str, object]) -> None:
    keys = ("position_error_rms_m", "end_point_error_m", "ate_rmse_aligned_m")
    if any(k in summary for k in keys):
        shown = ", ".join(f"{k} {float(summary[k]):.3g}" for k in keys if k in summary)  # type: ignore[arg-type]
        logger.info("against the truth: %s", shown)


def check_stamps(log: LaserLog) -> None:
    """Scans without stamps are one clear error; stamps that go backwards a counted warning."""
    t = np.array([s.t_s for s in log.scans], dtype=float)
    counts = log.meta.get("counts")
    dropped = int(counts.get("out_of_order", 0)) if isinstance(counts, dict) else 0
    if dropped and dropped >= len(t):  # the reader kept only scans whose stamp increases
        raise InputError(
            f"the scans carry no usable stamps: {dropped} of {dropped + len(t)} do not "
            "increase (header.stamp missing?); the mapping needs each scan's time",
            path=log.source,
        )
    if len(t) > 1 and (not np.all(np.isfinite(t)) or np.ptp(t) == 0.0):
        raise InputError(
            f"the {len(t)} scans carry no usable stamps (all equal to {t[0]:g} or not finite): "
            "the mapping needs each scan's time (header.stamp)",
            path=log.source,
        )
    back = int(np.sum(np.diff(t) <= 0))
    if back:
        logger.warning(
            "%s: %d scan stamps do not increase; motion priors are skipped there", log.source, back
        )


def _odometry_prior(
    log: LaserLog, odometry: Trajectory2D | None, use: bool
) -> OdometryPrior | None:
    """The OdometryPrior of the source (a bag's /odom) or of a given trajectory, or None."""
    odo = odometry if odometry is not None else log.odometry
    if not use or odo is None or len(odo) < 2:
        return None
    mount = log.T_base_laser if log.T_base_laser is not None else np.zeros(3)
    prior = OdometryPrior.from_poses(odo.t_s, odo.poses, mount)
    if prior.jumps:
        logger.warning(
            "%s: the odometry jumps %d times (faster than %.1f m/s or %.1f rad/s); "
            "no odometry prior across those steps",
            log.source,
            prior.jumps,
            prior.config.max_speed_m_s,
            prior.config.max_turn_rad_s,
        )
    return prior


def _graph_mode(
    log: LaserLog, on_progress: ProgressFn, odometry: Trajectory2D | None, use_odometry: bool
) -> tuple[LineMap, Trajectory2D, GraphSlamResult, dict[str, object]]:
    """Graph SLAM (freewalk.mapping.graph_slam); lines of keyframes 1 m apart at their poses."""
    from freewalk.mapping.graph_slam import run_graph_slam

    check_stamps(log)
    prior = _odometry_prior(log, odometry, use_odometry)
    res = run_graph_slam(
        log.scans, odometry=prior, on_progress=on_progress, clock=time.process_time
    )
    segs, last = np.empty((0, 4)), None
    for i, T in zip(res.keyframe_scans, res.keyframe_poses, strict=True):
        if last is not None and np.hypot(*(T[:2] - last[:2])) < 1.0:
            continue
        scan = log.scans[int(i)]
        new = transform_segments(T, extract_segments(scan.points_xy()))
        segs = merge_lines(
            segs, new, T, "replace", (scan.angle_min_rad, scan.angle_max_rad), scan.range_max_m
        )
        last = T
    line_map = LineMap(segs, res.point_map(), provenance={"builder": "graph-slam"})
    front = np.array([r.front_s for r in res.records])
    back = np.array([r.back_s for r in res.records])
    lines = float(np.mean([r.line_fraction for r in res.records])) if res.records else 0.0
    info: dict[str, object] = {
        "odometry": (
            "none (constant velocity)"
            if prior is None
            else f"{'given' if odometry is not None else log.meta.get('odometry topic', 'log')}"
            f", {prior.jumps} jumps skipped"
        ),
        "matching": f"point-to-line on {100 * lines:.0f} % of pairs, point-to-point on the rest",
        "keyframes": len(res.keyframe_poses),
        "loop_closures": len(res.loops),
        "front_end_cpu_ms_per_scan_mean": 1e3 * float(front.mean()) if len(front) else 0.0,
        "front_end_cpu_ms_per_scan_p99": 1e3 * float(np.percentile(front, 99))
        if len(front)
        else 0.0,
        "back_end_cpu_ms_per_scan": 1e3 * float(back.sum() / max(len(back), 1)),
        "optimisation_s": res.optimize_s,
    }
    return line_map, res.trajectory, res, info


@dataclass(frozen=True, eq=False)
class MapRequest:
    """What ``freewalk map`` builds: a source and how to map it.

    ``mode`` None: graph, or line when ``separated`` or ``merge_rule`` is given.
    ``merge_rule`` (line mode): view | replace | anchor; default view for SLAM (the
    dissertation's real-time rule), replace for the separated building (Ch. IV-B).
    ``odometry`` (graph mode): T_odom_base over time from what the user has (a walker's
    foot-IMU dead reckoning); default: the source's own (a bag's /odom), if any.
    ``seed``, ``walk``, ``length_m``: the simulated walk of a ``sim:ROOM`` source.
    """

    source: str
    mode: str | None = None
    separated: bool = False
    merge_rule: str | None = None
    seed: int = 0
    laser_topic: str | None = None
    walk: str = "loop"
    length_m: float = 60.0
    odometry: Trajectory2D | None = None
    use_odometry: bool = True


@dataclass(frozen=True)
class LocalizeRequest:
    """What ``freewalk localize`` does: a source localised against a map file.

    The first pose: ``initial`` [x, y, yaw_rad] when given; else a global search when
    ``search``; else, when the source has ground truth and the map knows its place in
    that world (``T_world_map``), the true first pose (the dissertation's runs started
    at a known origin); else the map's origin.
    """

    source: str
    map_path: Path
    seed: int = 1
    laser_topic: str | None = None
    walk: str = "random"
    length_m: float = 60.0
    initial: tuple[float, float, float] | None = None
    search: bool = False


def _mode_of(req: MapRequest) -> str:
    """The mapping mode, checked against the line-mode options."""
    mode = req.mode
    if mode is None:  # the default: graph SLAM, unless a line-mode option asks for line SLAM
        mode = "line" if req.separated or req.merge_rule is not None else "graph"
    if mode not in MODES:
        raise ConfigError(f"--mode must be one of {', '.join(MODES)}, got {mode!r}")
    if req.merge_rule is not None and req.merge_rule not in MERGE_RULES:
        raise ConfigError(
            f"--merge must be one of {', '.join(MERGE_RULES)}, got {req.merge_rule!r}"
        )
    if mode != "line" and req.separated:
        raise ConfigError(f"--separated builds a line map; it needs --mode line, not {mode}")
    if mode != "line" and req.merge_rule is not None:
        raise ConfigError(f"--merge is a rule of the line mode; it needs --mode line, not {mode}")
    return mode


def map_source(req: MapRequest, on_progress: ProgressFn | None = None) -> MappingReport:
    """Build a map from a source: graph SLAM (default), line SLAM, separated, or point SLAM."""
    mode = _mode_of(req)
    log = load_source(req.source, req.seed, req.laser_topic, req.walk, req.length_m)
    timer = _Timer(on_progress)
    graph: GraphSlamResult | None = None
    info: dict[str, object] = {}
    what = {"graph": "graph SLAM", "point": "point SLAM"}.get(mode) or (
        "separated map building" if req.separated else "line SLAM"
    )
    with stage(logger, what) as figures:
        if mode == "graph":
            line_map, traj, graph, info = _graph_mode(log, timer, req.odometry, req.use_odometry)
        else:
            line_map, traj = _build(log, mode, req.separated, req.merge_rule, timer)
        figures.update(_stage_figures(traj, timer.ms))
        figures["map_segments"] = len(line_map)
    prov = dict(line_map.provenance)
    prov.update({"source": log.source, "mode": mode, "separated": req.separated, "seed": req.seed})
    gt = None
    if log.ground_truth is not None and len(log.ground_truth) == len(traj):
        prov["T_world_map"] = [float(v) for v in log.ground_truth.poses[0]]
        gt = _in_frame(log.ground_truth.poses[0], log.ground_truth, "map")
    line_map = LineMap(line_map.segments, line_map.points, provenance=prov)
    ok = [bool(v) for v in traj.meta.get("ok", [True] * len(traj))]  # type: ignore[attr-defined]
    summary = _summary(log, traj, gt, timer.ms, ok)
    summary["map_segments"] = len(line_map)
    summary.update(info)
    _log_errors(summary)
    return MappingReport(log, line_map, traj, gt, summary, graph)


def localize_source(req: LocalizeRequest, on_progress: ProgressFn | None = None) -> MappingReport:
    """Localise every scan of a source against a map file (Ch. IV-C)."""
    from freewalk.logs.mapfile import read_map

    with stage(logger, f"read map {req.map_path}") as figures:
        line_map = read_map(req.map_path)
        figures["segments"] = len(line_map)
    if len(line_map) == 0:
        raise MapError("the map holds no line segments to localise against", path=req.map_path)
    log = load_source(req.source, req.seed, req.laser_topic, req.walk, req.length_m)
    T_world_map = line_map.provenance.get("T_world_map")
    gt = None
    if log.ground_truth is not None and T_world_map is not None:
        gt = _in_frame(np.asarray(T_world_map, dtype=float), log.ground_truth, line_map.frame)
    config = LocalizerConfig()
    if req.initial is not None:
        T0 = np.asarray(req.initial, dtype=float)
    elif req.search:
        T0 = global_localize(line_map, log.scans[0], config).T_map_laser
    elif gt is not None:
        T0 = gt.poses[0]
    else:
        T0 = np.zeros(3)
    timer = _Timer(on_progress)
    with stage(logger, "localise") as figures:
        traj, results = localize_scans(line_map, log.scans, T0, config, timer)
        figures.update(_stage_figures(traj, timer.ms))
        figures["not matched"] = sum(not r.ok for r in results)
    summary = _summary(log, traj, gt, timer.ms, [r.ok for r in results])
    summary["map_segments"] = len(line_map)
    summary["escape_restarts"] = int(sum(r.restarts for r in results))
    _log_errors(summary)
    return MappingReport(log, line_map, traj, gt, summary)


def write_outputs(
    report: MappingReport,
    out_map: Path | None = None,
    trajectory: Path | None = None,
    ground_truth: Path | None = None,
    plot: Path | None = None,
    title: str = "",
    grid: Path | None = None,
) -> list[Path]:
    """Write whichever outputs were asked for; returns their paths.

    ``grid``: an occupancy grid for ROS map_server (NAME.yaml + NAME.pgm) from the graph
    SLAM's keyframe scans at their optimised poses.
    """
    from freewalk.logs.tum import write_tum_2d

    written: list[Path] = []
    if out_map is not None:
        from freewalk.logs.mapfile import write_map

        written.append(write_map(out_map, report.line_map))
    if trajectory is not None:
        written.append(write_tum_2d(trajectory, report.trajectory))
    if ground_truth is not None:
        if report.ground_truth is None:
            why = report.log.meta.get("ground_truth")
            raise InputError(
                "the source has no ground truth to write (--ground-truth)"
                + (f": {why}" if isinstance(why, str) and why.startswith("none") else ""),
                path=report.log.source,
            )
        written.append(write_tum_2d(ground_truth, report.ground_truth))
    if grid is not None:
        from freewalk.logs.occupancy import write_map_server
        from freewalk.mapping.occupancy import occupancy_grid

        if report.graph is None:
            raise ConfigError("--grid needs the graph SLAM (the default --mode graph)")
        g = report.graph
        scans = [report.log.scans[int(i)] for i in g.keyframe_scans]
        written += write_map_server(grid, occupancy_grid(scans, g.keyframe_poses))
    if plot is not None:
        from freewalk.viz.maps import plot_map

        loops = None
        if report.graph is not None:
            K = report.graph.keyframe_poses
            loops = np.array([[K[lp.j, :2], K[lp.k, :2]] for lp in report.graph.loops])
        written.append(
            plot_map(
                plot,
                report.line_map,
                report.trajectory,
                report.ground_truth,
                title or _plot_title(report),
                loops_xy=loops,
            )
        )
    return written


def _plot_title(report: MappingReport) -> str:
    """The map figure's title: the source, its size and (with truth) its error."""
    s = report.summary
    title = (
        f"{Path(report.log.source).name}: {len(report.line_map)} lines, "
        f"{len(report.trajectory)} scans, {report.trajectory.path_length_m():.0f} m"
    )
    if "ate_rmse_aligned_m" in s:
        title += f", ATE {float(s['ate_rmse_aligned_m']):.2f} m"  # type: ignore[arg-type]
    if report.graph is not None:
        title += f", graph SLAM, {len(report.graph.loops)} loop closures"
    return title
