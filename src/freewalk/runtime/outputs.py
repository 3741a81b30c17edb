"""A session's results and the run folder's files: trajectories, paths plot, summary.

The run folder (``freewalk demo`` writes it, ``freewalk replay`` reads it)::

    RUN/session/                 ROS 2 bag (MCAP), see recorder.py
    RUN/map.json                 the line map the session localised in (logs/mapfile.py)
    RUN/room.json                the floor plan (simulation only: the truth's walls)
    RUN/trajectory_virtual.tum   base_link in virtual_world, every frame
    RUN/trajectory_real.tum      base_link in map as the system estimates it, every frame
    RUN/trajectory_truth.tum     base_link in map, the simulator's truth (simulation only)
    RUN/virtual_poses.jsonl      VirtualPose JSON (pose.py schema) every tf_every frames
    RUN/paths.png                real path blue, virtual path red, over the line map (Fig. 75)
    RUN/summary.json             the figures below

Every file is written atomically (``freewalk.logs.atomic``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from freewalk.core.pose import VirtualPose
from freewalk.core.types import FloatArray
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.logs.atomic import write_text_atomic
from freewalk.logs.tum import write_tum_2d
from freewalk.mapping.linemap import LineMap
from freewalk.runtime.session import Session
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


def summarize(run: SessionRun, plan: FloorPlan | None, meta: dict[str, Any]) -> dict[str, Any]:
    """The summary figures (summary.json; printed as a table by the CLI)."""
    s = run.session
    virtual, real, truth = run.virtual(), run.real(), run.truth()
    duration = float(virtual.t_s[-1] - virtual.t_s[0]) if len(virtual) > 1 else 0.0
    out: dict[str, Any] = {
        "schema": SUMMARY_SCHEMA,
        "room": meta.get("room"),
        "controller": meta.get("controller"),
        "limits": meta.get("limits"),
        "seed": meta.get("seed"),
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
    else:
        out["min_wall_distance_m"] = None
        out["min_wall_distance_source"] = "unknown (no room)"
    out["injected_rotation_deg"] = math.degrees(s.injected_abs_rad)
    out["reset_rotation_deg"] = math.degrees(s.reset_abs_rad)
    out["frame_ms_p50"] = _percentile_ms(s.frame_s, 50)
    out["frame_ms_p99"] = _percentile_ms(s.frame_s, 99)
    out["frame_ms_max"] = _percentile_ms(s.frame_s, 100)
    out["frame_cpu_ms_p50"] = _percentile_ms(s.frame_cpu_s, 50)
    out["frame_cpu_ms_p99"] = _percentile_ms(s.frame_cpu_s, 99)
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
        out["localization"] = {**loc.counts, "cpu_s": loc.work_cpu_s, "wall_s": loc.work_s}
        # Amortised: the fixes' CPU time spread over the frames, on top of each frame's own.
        per_frame_ms = 1e3 * loc.work_cpu_s / max(1, len(s.frame_cpu_s))
        out["localization_cpu_ms_per_frame"] = per_frame_ms
        out["frame_amortised_cpu_ms_p99"] = out["frame_cpu_ms_p99"] + per_frame_ms
    for sink in s.sinks:
        stats = getattr(sink, "stats", None)
        if callable(stats):
            out["stream"] = stats()
    out["elapsed_s"] = run.elapsed_s
    out["realtime_factor"] = duration / run.elapsed_s if run.elapsed_s > 0 else None
    out.update(run.extra)
    return out


def write_outputs(
    out_dir: Path,
    run: SessionRun,
    plan: FloorPlan | None,
    line_map: LineMap,
    meta: dict[str, Any],
    title: str = "",
) -> dict[str, Any]:
    """Write the trajectories, paths.png and summary.json; returns the summary."""
    from freewalk.viz.paths import plot_paths

    out_dir.mkdir(parents=True, exist_ok=True)
    virtual, real, truth = run.virtual(), run.real(), run.truth()
    write_tum_2d(out_dir / "trajectory_virtual.tum", virtual)
    write_tum_2d(out_dir / "trajectory_real.tum", real)
    if truth is not None:
        write_tum_2d(out_dir / "trajectory_truth.tum", truth)
    every = max(1, int(meta.get("tf_every", 3)))
    lines = [p.to_json() for p in run.poses[::every]]
    write_text_atomic(out_dir / "virtual_poses.jsonl", "\n".join(lines) + "\n")
    summary = summarize(run, plan, meta)
    plot_paths(
        real.positions_xy,
        virtual.positions_xy,
        line_map.segments,
        out_dir / "paths.png",
        title=f"{title}: {paths_title(summary)}" if title else paths_title(summary),
        truth_xy=None if truth is None else truth.positions_xy,
        walls_label="line map",
    )
    write_text_atomic(out_dir / "summary.json", json.dumps(summary, indent=1) + "\n")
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
