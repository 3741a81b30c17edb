"""The ``track`` job: read a foot-IMU recording, run the foot pipeline, evaluate, write.

``track_file(TrackRequest(path, ...))`` is the one library call behind ``freewalk track``: it
loads the file (format from the header unless given), runs
:func:`freewalk.inertial.pipeline.track_foot`, and evaluates against whatever
ground truth the file has (SensorConnect footprints; loop closure when the
caller says the walk is a loop; the motion-capture position at every sample
for a PyShoe walk, after aligning the start point and initial heading).  A walk
in which no stride is detected says so in the summary (``note``) rather than
reporting a zero-length track as a result.  The trajectory has one pose per detected
stance in the level ``odom`` frame whose origin is the first footprint; its
heading is the direction the foot travels (foot yaw + the measured mounting
offset).  Output files are written atomically.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from freewalk.geometry.trajectory import Trajectory2D
from freewalk.inertial.evaluation import truth_error
from freewalk.inertial.pipeline import (
    FootTrack,
    FootTrackConfig,
    footprint_error,
    loop_closure_error,
)
from freewalk.inertial.pipeline import (
    track_foot as _track_foot,
)
from freewalk.logs.sources import ImuLog, load_imu_log
from freewalk.logsetup import get_logger, stage

logger = get_logger(__name__)


@dataclass(frozen=True)
class TrackRequest:
    """What ``freewalk track`` runs: a recording, how to read it, the pipeline's config.

    ``fmt`` None: the format is detected from the header; ``topic``: the IMU topic of
    a bag; ``loop``: the walk ends where it began (report the loop-closure error).
    """

    path: Path
    fmt: str | None = None
    topic: str | None = None
    config: FootTrackConfig = field(default_factory=FootTrackConfig)
    loop: bool = False


@dataclass(frozen=True, eq=False)
class TrackReport:
    """What ``freewalk track`` prints and writes."""

    log: ImuLog
    track: FootTrack
    trajectory: Trajectory2D
    summary: dict[str, object] = field(default_factory=dict)
    footprints: dict[str, float | int] | None = None
    loop: dict[str, float] | None = None
    truth: dict[str, float] | None = None


def trajectory_of(track: FootTrack) -> Trajectory2D:
    """One pose [x, y, heading] per stance, origin at the first footprint (frame odom)."""
    poses = track.footprint_poses()
    if len(poses):
        poses[:, :2] -= poses[0, :2]
    return Trajectory2D(
        t_s=track.zupt.stride_t_s.copy(),
        poses=poses,
        frame="odom",
        child_frame="foot_imu",
        meta={"heading_offset_rad": track.heading_offset_rad},
    )


def track_log(
    log: ImuLog, config: FootTrackConfig | None = None, loop: bool = False
) -> TrackReport:
    """Run the foot pipeline on a loaded recording and evaluate it."""
    config = config or FootTrackConfig()
    with stage(logger, f"foot pipeline ({config.detector} stance detector)") as figures:
        tr = _track_foot(log.imu, config)
        figures["strides"] = tr.zupt.n_strides
        figures["distance m"] = tr.zupt.distance_m
        figures["stance share"] = float(tr.stance.mean())
    for k, xy in enumerate(tr.zupt.stride_positions_m[:, :2]):
        logger.debug("stride %d: x %.3f m, y %.3f m", k, xy[0], xy[1])
    imu = log.imu
    summary: dict[str, object] = {
        "file": log.source,
        "format": log.format,
        "samples": len(imu),
        "duration_s": float(imu.t_s[-1] - imu.t_s[0]),
        "rate_hz": imu.rate_hz,
        "detector": config.detector,
        "estimator": config.estimator,
        "magnetometer": bool(
            config.estimator == "strapdown" and config.filter.use_mag and imu.mag_t is not None
        ),
        "strides": tr.zupt.n_strides,
        "distance_m": tr.zupt.distance_m,
        "start_to_end_m": float(np.linalg.norm(tr.zupt.positions_m[-1, :2])),
        "stance_share": float(tr.stance.mean()),
        "mounting_heading_offset_deg": float(np.degrees(tr.heading_offset_rad)),
    }
    counts = log.meta.get("counts", {})
    if isinstance(counts, dict):
        for key in (
            "repeated_timestamps",
            "non_monotonic",
            "nan_rows",
            "gaps",
            "invalid_samples",
            "invalid_orientation",
            "truth_nan_rows",
            "saturated_accel",
            "saturated_gyro",
        ):
            if counts.get(key):
                summary[f"input_{key}"] = counts[key]
    fp = None
    if "footprints_m" in log.meta and "footprint_strides" in log.meta:
        fp = footprint_error(
            tr, np.asarray(log.meta["footprints_m"]), np.asarray(log.meta["footprint_strides"])
        )
        logger.info(
            "against the %d measured footprints: mean error %.3f m, %.2f %% of %.1f m",
            len(log.meta["footprints_m"]),  # type: ignore[arg-type]
            fp["mean_error_m"],
            fp["mean_error_pct"],
            fp["distance_truth_m"],
        )
        summary.update(
            {
                "strides_truth": fp["strides_truth"],
                "distance_truth_m": fp["distance_truth_m"],
                "footprint_error_mean_m": fp["mean_error_m"],
                "footprint_error_pct": fp["mean_error_pct"],
            }
        )
    if tr.zupt.n_strides == 0:
        summary["note"] = "no stride detected: the foot never left stance (a standing-only walk?)"
    gt = None
    if "truth_positions_m" in log.meta:
        gt = truth_error(tr.zupt.positions_m, np.asarray(log.meta["truth_positions_m"]))
        summary.update(
            {
                "truth_path_m": gt["path_length_truth_m"],
                "truth_error_armse_2d_m": gt["armse_2d_m"],
                "truth_error_mean_m": gt["mean_error_m"],
                "truth_error_pct": gt["mean_error_pct"],
            }
        )
        if "authors_best_error_m" in log.meta:
            summary["authors_best_armse_2d_m"] = log.meta["authors_best_error_m"]
    lp = None
    if loop:
        lp = loop_closure_error(tr)
        summary.update(
            {"loop_closure_m": lp["end_to_start_m"], "loop_closure_pct": lp["error_pct"]}
        )
    return TrackReport(log, tr, trajectory_of(tr), summary, fp, lp, gt)


def track_file(req: TrackRequest) -> TrackReport:
    """Load an IMU recording (format detected from its header) and track the foot."""
    with stage(logger, f"read {req.path}") as figures:
        log = load_imu_log(req.path, req.fmt, req.topic)
        figures.update({"format": log.format, "samples": len(log.imu), "rate Hz": log.imu.rate_hz})
        counts = log.meta.get("counts", {})
        if isinstance(counts, dict):
            figures["rows"] = counts.get("rows", len(log.imu))
            problems = {k.replace("_", " "): v for k, v in counts.items() if k != "rows" and v}
            figures["rejected or repaired"] = problems or "none"
        figures["ground truth"] = "footprints" if "footprints_m" in log.meta else "none"
    return track_log(log, req.config, req.loop)


def write_outputs(
    report: TrackReport, trajectory: Path | None = None, plot: Path | None = None
) -> list[Path]:
    """Write the TUM trajectory and / or the plot; returns the written paths."""
    out: list[Path] = []
    if trajectory is not None:
        from freewalk.logs.tum import write_tum_2d

        out.append(write_tum_2d(trajectory, report.trajectory))
    if plot is not None:
        from freewalk.viz.track import plot_track

        out.append(plot_track(report, plot))
    return out
