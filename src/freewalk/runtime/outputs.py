"""A session's results and the run folder's files: trajectories, paths plot, summary.

The folder's layout is :class:`freewalk.logs.runfolder.RunFolder`'s; the session's
settings :class:`freewalk.runtime.spec.SessionSpec`.  Every file is written atomically
(``freewalk.logs.atomic``).  The summary holds the same figures for every run (demo,
replay, live): distances, resets, wall distances (truth, or the estimate against the
room or the map), the chain as the walker feels it (``motion_figures``), frame times and
localisation.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from freewalk.core.pose import VirtualPose
from freewalk.core.types import FloatArray
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.logs.atomic import write_text_atomic
from freewalk.logs.runfolder import RunFolder
from freewalk.logs.tum import write_tum_2d
from freewalk.mapping.linemap import LineMap
from freewalk.runtime.session import Session
from freewalk.runtime.spec import SessionSpec
from freewalk.world.floorplan import FloorPlan
from freewalk.world.raycast import point_segment_distances

SUMMARY_SCHEMA = "freewalk.summary/1"


@dataclass
class SessionRun:
    """What one session produced: its poses, its session object, the truth if simulated."""

    poses: list[VirtualPose]
    session: Session
    elapsed_s: float
    truth_t_s: FloatArray | None = None
    truth_poses: FloatArray | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def virtual(self) -> Trajectory2D:
        return Trajectory2D(
            t_s=np.array([p.t_s for p in self.poses]),
            poses=np.array([p.T_virtual_world_base for p in self.poses]),
            frame="virtual_world",
            child_frame="base_link",
        )

    def real(self) -> Trajectory2D:
        return Trajectory2D(
            t_s=np.array([p.t_s for p in self.poses]),
            poses=np.array([p.T_map_base for p in self.poses]),
            frame="map",
            child_frame="base_link",
        )

    def truth(self) -> Trajectory2D | None:
        if self.truth_t_s is None or self.truth_poses is None or not len(self.truth_t_s):
            return None
        return Trajectory2D(
            t_s=self.truth_t_s, poses=self.truth_poses, frame="map", child_frame="base_link_truth"
        )


def wall_distances(plan: FloorPlan, xy: FloatArray) -> FloatArray:
    """Distance (m) from each position to the nearest wall or obstacle; negative outside."""
    d = point_segment_distances(xy, plan.segments)
    from freewalk.world.floorplan import points_in_polygon

    inside = points_in_polygon(xy, plan.walls)
    for obs in plan.obstacles:
        inside &= ~points_in_polygon(xy, obs)
    return np.where(inside, d, -d)


def _percentile_ms(values_s: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values_s) * 1e3, q)) if values_s else float("nan")


FRAME_BUDGET_MS = 2.0  # the frame loop's own budget at 60 Hz (the rest is the renderer's)


def slow_frames(
    frame_s: Sequence[float],
    preempted: Sequence[int],
    blocked: Sequence[int],
    waited_fix: Sequence[bool] = (),
    cpu_s: Sequence[float] = (),
) -> dict[str, Any]:
    """Frames over the budget and why: ``preempted`` (the scheduler gave the core away
    during it: the machine's load), ``waited_for_fix`` (not preempted; it waited for a late
    localisation fix, which a run not held to the wall clock does by design, so that it
    is the same on any machine), ``blocked`` (not preempted; it waited on a lock, the
    interpreter lock or I/O), ``own`` (none of these: the loop's own work); and the wall
    p99 of the frames that were not preempted (what the loop costs when it has its core).
    A frame whose own CPU time is over the budget is ``own`` whatever else happened in it.
    The switch counts are 0 where the system does not count them per thread."""
    w_ms = np.asarray(frame_s, dtype=float) * 1e3
    n = len(w_ms)

    def flags(values: Sequence[float], above: float) -> np.ndarray:
        """values > above per frame; all False when not given for every frame."""
        v = np.asarray(values, dtype=float)
        return v > above if len(v) == n else np.zeros(n, dtype=bool)

    own = flags(cpu_s, FRAME_BUDGET_MS / 1e3)
    pre = flags(preempted, 0.0) & ~own
    fix = flags(waited_fix, 0.0) & ~pre & ~own
    blk = flags(blocked, 0.0) & ~pre & ~fix & ~own
    slow = w_ms > FRAME_BUDGET_MS
    kept = w_ms[~pre]
    return {
        "frames_over_budget": {
            "budget_ms": FRAME_BUDGET_MS,
            "total": int(slow.sum()),
            "preempted": int((slow & pre).sum()),
            "waited_for_fix": int((slow & fix).sum()),
            "blocked": int((slow & blk).sum()),
            "own": int((slow & ~pre & ~fix & ~blk).sum()),
        },
        "frame_ms_p99_not_preempted": float(np.percentile(kept, 99)) if len(kept) else math.nan,
    }


def _pct(values: FloatArray, q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else float("nan")


def motion_figures(run: SessionRun) -> dict[str, Any]:
    """The chain as the walker feels it, from the session's per-frame trace (and the truth
    when there is one): the world rotation per frame against the limit, the camera's yaw
    rate against the head's, the virtual walk against the true one."""
    s, tr = run.session, run.session.trace
    t = np.asarray(tr.t_s)
    out: dict[str, Any] = {
        "limit_violations": int(s.counts["limit_violations"]),
        "frames_clamped": int(s.counts["frames_clamped"]),
    }
    if len(t) < 3:
        return out
    dt = np.diff(t)
    world = np.abs(np.asarray(tr.world_rad))
    allowed = np.asarray(tr.allowed_rad)
    out["world_rotation_deg_per_frame_max"] = float(np.degrees(world.max()))
    out["world_rotation_deg_per_frame_p99"] = float(np.degrees(_pct(world, 99)))
    ratio = np.where(
        allowed > 0, world / np.maximum(allowed, 1e-300), np.where(world > 0, np.inf, 0)
    )
    out["world_rotation_over_limit_max"] = float(ratio.max())  # <= 1: within the limit
    steering = ~np.asarray(tr.resetting)[1:]
    steer_rate = world[1:][steering] / dt[steering]
    out["steering_rate_deg_s_max"] = float(np.degrees(steer_rate.max())) if steering.any() else 0.0
    out["steering_rate_deg_s_p99"] = float(np.degrees(_pct(steer_rate, 99)))
    cam_rate = np.abs(np.diff(np.asarray(tr.camera_yaw_rad))) / dt
    out["camera_yaw_rate_deg_s_max"] = float(np.degrees(cam_rate.max()))
    out["camera_yaw_rate_deg_s_p99"] = float(np.degrees(_pct(cam_rate, 99)))
    ctrl = np.abs(np.asarray(tr.yaw_rate_rad_s))
    out["controller_yaw_rate_deg_s_max"] = float(np.degrees(ctrl.max()))
    out["controller_yaw_rate_deg_s_p99"] = float(np.degrees(_pct(ctrl, 99)))
    out["controller_speed_m_s_max"] = float(np.max(tr.speed_m_s))
    virt_v = np.asarray(tr.virtual_step_m)[1:] / dt
    resetting = np.asarray(tr.resetting)[1:]
    truth = run.truth()
    if truth is not None and len(truth) > 2:
        tx = np.interp(t, truth.t_s, truth.poses[:, 0])
        ty = np.interp(t, truth.t_s, truth.poses[:, 1])
        yaw = np.interp(t, truth.t_s, np.unwrap(truth.poses[:, 2]))
        true_v = np.hypot(np.diff(tx), np.diff(ty)) / dt
        head_rate = np.abs(np.diff(yaw)) / dt
        out["motion_reference"] = "truth"
    else:
        true_v = np.asarray(tr.speed_m_s)[1:]
        head_rate = ctrl[1:]
        out["motion_reference"] = "the real estimate (no truth)"
    out["true_head_yaw_rate_deg_s_max"] = float(np.degrees(head_rate.max()))
    out["true_head_yaw_rate_deg_s_p99"] = float(np.degrees(_pct(head_rate, 99)))
    # the camera may turn as fast as the head plus what the limits allow to be injected
    excess = cam_rate - (head_rate + allowed[1:] / dt)
    out["camera_rate_over_head_plus_limit_frames"] = int(np.sum(excess > np.radians(5.0)))
    walking = (true_v > 0.2) & ~resetting
    still = walking & (virt_v < 0.05)
    out["walking_frames"] = int(walking.sum())
    out["walking_frames_without_virtual_motion"] = float(still.sum() / max(1, walking.sum()))
    out["virtual_speed_m_s_p99"] = _pct(virt_v, 99)
    out["true_speed_m_s_p99"] = _pct(true_v, 99)
    out["virtual_walk_latency_s"] = latency_s(true_v, virt_v, float(np.median(dt)))
    return out


def latency_s(true_v: FloatArray, virt_v: FloatArray, dt: float, max_s: float = 2.0) -> float:
    """How late the virtual walk is (s): the time shift of the true distance-walked curve
    that best matches the virtual one (the virtual curve scaled to the same total, so a
    gain or a length error is not read as a delay)."""
    n = len(true_v)
    k_max = min(int(max_s / dt), n // 2)
    d_true, d_virt = np.cumsum(true_v) * dt, np.cumsum(virt_v) * dt
    if n < 10 or k_max < 1 or d_true[-1] <= 0 or d_virt[-1] <= 0:
        return float("nan")
    d_virt = d_virt * (d_true[-1] / d_virt[-1])
    scores = [float(np.mean((d_virt[k:] - d_true[: n - k]) ** 2)) for k in range(k_max + 1)]
    return float(np.argmin(scores) * dt)


def sink_stats(sinks: Sequence[object]) -> dict[str, dict[str, int]]:
    """Each sink's counts under its own key (``stats_key``: "recorder", "stream", "web"),
    so the pose stream and the live page in one run do not overwrite each other."""
    out: dict[str, dict[str, int]] = {}
    for sink in sinks:
        stats = getattr(sink, "stats", None)
        if not callable(stats):
            continue
        key = base = str(getattr(sink, "stats_key", type(sink).__name__))
        n = 1
        while key in out:  # a second sink of the same kind: "stream_2"
            n += 1
            key = f"{base}_{n}"
        out[key] = stats()
    return out


def summarize(
    run: SessionRun, plan: FloorPlan | None, spec: SessionSpec, line_map: LineMap | None = None
) -> dict[str, Any]:
    """The summary figures (summary.json; printed as a table by the CLI)."""
    s = run.session
    virtual, real, truth = run.virtual(), run.real(), run.truth()
    duration = float(virtual.t_s[-1] - virtual.t_s[0]) if len(virtual) > 1 else 0.0
    out: dict[str, Any] = {
        "schema": SUMMARY_SCHEMA,
        "room": spec.room,
        "controller": spec.controller,
        "limits": spec.limits,
        "seed": spec.seed,
        "walking": spec.walking,
        "duration_s": duration,
        "frames": len(run.poses),
        "virtual_distance_m": virtual.path_length_m(),
        "real_distance_m": (truth or real).path_length_m(),
        "real_distance_estimated_m": real.path_length_m(),
        "resets": int(s.counts["resets"]),
        "reset_kinds": dict(s.reset_kinds),
    }
    if truth is not None and plan is not None:
        d = wall_distances(plan, truth.positions_xy)
        out["min_wall_distance_m"] = float(d.min())
        out["min_wall_distance_source"] = "truth"
        out["left_walk_area"] = bool(np.any(~plan.contains(truth.positions_xy)))
    elif plan is not None:
        out["min_wall_distance_m"] = float(wall_distances(plan, real.positions_xy).min())
        out["min_wall_distance_source"] = "estimate"
    elif line_map is not None and len(line_map.segments) and len(real):
        d = point_segment_distances(real.positions_xy, line_map.segments)
        out["min_wall_distance_m"] = float(d.min())
        out["min_wall_distance_source"] = "estimate, to the map's lines (no room)"
    else:
        out["min_wall_distance_m"] = None
        out["min_wall_distance_source"] = "unknown (no room, no map)"
    out["injected_rotation_deg"] = math.degrees(s.injected_abs_rad)
    out["reset_rotation_deg"] = math.degrees(s.reset_abs_rad)
    out["frame_ms_p50"] = _percentile_ms(s.frame_s, 50)
    out["frame_ms_p99"] = _percentile_ms(s.frame_s, 99)
    out["frame_ms_max"] = _percentile_ms(s.frame_s, 100)
    out["frame_cpu_ms_p50"] = _percentile_ms(s.frame_cpu_s, 50)
    out["frame_cpu_ms_p99"] = _percentile_ms(s.frame_cpu_s, 99)
    out["frame_cpu_ms_max"] = _percentile_ms(s.frame_cpu_s, 100)
    out.update(
        slow_frames(
            s.frame_s, s.frame_preempted, s.frame_blocked, s.frame_waited_fix, s.frame_cpu_s
        )
    )
    out["cpu_split"] = s.cpu_split  # the loop's and the localiser's CPUs (paced runs)
    out.update(motion_figures(run))
    loco = s.locomotion.counts
    out["samples"] = {
        **{k: int(v) for k, v in sorted(s.health.accepted.items())},
        "foot_dropped_by_locomotion": int(loco["foot_dropped"]),
        "head_dropped_by_locomotion": int(loco["head_dropped"]),
    }
    out["faults"] = {k: (round(v, 3) if k.endswith("_s") else int(v)) for k, v in s.faults.items()}
    if truth is not None:
        # The truth at the estimate's times (a replay has it at the TF rate only).
        tx = np.interp(real.t_s, truth.t_s, truth.poses[:, 0])
        ty = np.interp(real.t_s, truth.t_s, truth.poses[:, 1])
        err = np.hypot(real.poses[:, 0] - tx, real.poses[:, 1] - ty)
        out["real_estimate_rmse_m"] = float(np.sqrt(np.mean(err**2)))
        out["real_estimate_max_error_m"] = float(err.max())
    if plan is not None:
        vxy = virtual.positions_xy
        out["virtual_extent_m"] = float(np.max(np.hypot(*(vxy - vxy[0]).T)))
        outside = ~plan.contains(vxy)
        out["virtual_share_outside_room"] = float(np.mean(outside))
    if s.localizer is not None:
        loc = s.localizer
        out["localization"] = {
            **loc.counts,
            "rate_hz": loc.counts["ok"] / duration if duration > 0 else 0.0,
            "worker": loc.schedule.worker,
            "cpu_s": loc.cpu_s,
            "wall_s": loc.wall_s,
            "frame_wait_s": loc.wait_s,
            "dead_reckoning_share": loc.counts["dead_reckoning_frames"] / max(1, len(run.poses)),
        }
        # Amortised: the fixes' CPU time spread over the frames, on top of each frame's own.
        per_frame_ms = 1e3 * loc.cpu_s / max(1, len(s.frame_cpu_s))
        out["localization_cpu_ms_per_frame"] = per_frame_ms
        out["frame_amortised_cpu_ms_p99"] = out["frame_cpu_ms_p99"] + per_frame_ms
    out.update(sink_stats(s.sinks))
    out["elapsed_s"] = run.elapsed_s
    out["realtime_factor"] = duration / run.elapsed_s if run.elapsed_s > 0 else None
    out.update(run.extra)
    return out


def write_outputs(
    folder: RunFolder,
    run: SessionRun,
    plan: FloorPlan | None,
    line_map: LineMap,
    spec: SessionSpec,
    title: str = "",
) -> dict[str, Any]:
    """Write the trajectories, paths.png and summary.json; returns the summary."""
    from freewalk.viz.paths import plot_paths

    folder.root.mkdir(parents=True, exist_ok=True)
    virtual, real, truth = run.virtual(), run.real(), run.truth()
    write_tum_2d(folder.trajectory_virtual, virtual)
    write_tum_2d(folder.trajectory_real, real)
    if truth is not None:
        write_tum_2d(folder.trajectory_truth, truth)
    every = max(1, spec.tf_every)
    lines = [p.to_json() for p in run.poses[::every]]
    write_text_atomic(folder.virtual_poses, "\n".join(lines) + "\n")
    summary = summarize(run, plan, spec, line_map)
    plot_paths(
        real.positions_xy,
        virtual.positions_xy,
        line_map.segments,
        folder.paths_png,
        title=f"{title}: {paths_title(summary)}" if title else paths_title(summary),
        truth_xy=None if truth is None else truth.positions_xy,
        walls_label="line map",
    )
    write_summary(folder, summary)
    return summary


def paths_title(summary: dict[str, Any]) -> str:
    """The paths figure's title: who steered where, and the run's figures (never "None")."""
    who = str(summary.get("controller") or "session")
    room = summary.get("room")
    where = f" in {room}" if room else " (live, no floor plan)"
    figures = [
        f"{summary.get('duration_s', 0.0) / 60.0:.1f} min",
        f"virtual {summary.get('virtual_distance_m', 0.0):.0f} m",
        f"real {summary.get('real_distance_m', 0.0):.0f} m",
        f"{summary.get('resets', 0)} resets",
    ]
    if summary.get("real_estimate_rmse_m") is not None:
        figures.append(f"position error rms {summary['real_estimate_rmse_m']:.2f} m")
    return f"{who}{where}: " + ", ".join(figures)


def write_summary(folder: RunFolder, summary: dict[str, Any]) -> None:
    write_text_atomic(folder.summary, json.dumps(summary, indent=1) + "\n")
