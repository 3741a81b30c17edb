"""``freewalk track``: the foot pipeline on a recording (a thin wrapper over inertial_jobs)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Annotated

import typer

from freewalk.cli.app import app
from freewalk.cli.common import console, print_summary
from freewalk.errors import ConfigError
from freewalk.inertial.pipeline import DETECTORS, ESTIMATORS, FootTrackConfig


@app.command("track")
def track(
    imufile: Annotated[
        Path,
        typer.Argument(
            help="Foot-IMU recording (SensorConnect CSV, xio CSV, PyShoe .mat, ROS bag); "
            ".gz is fine."
        ),
    ],
    fmt: Annotated[
        str | None,
        typer.Option(
            "--format",
            help="sensorconnect | xio | pyshoe | rosbag (default: detected from the header).",
        ),
    ] = None,
    imu_topic: Annotated[
        str | None, typer.Option("--imu-topic", help="IMU topic in a bag.")
    ] = None,
    trajectory: Annotated[
        Path | None, typer.Option("--trajectory", help="Write one pose per stance (TUM).")
    ] = None,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write a PNG of the track.")] = None,
    detector: Annotated[
        str,
        typer.Option(
            "--detector",
            help="Stance detector: adaptive (gait-adaptive SHOE), zupt (gait rule + accel "
            "gate), gait (|w_xy| > 1 rad/s), shoe.",
        ),
    ] = FootTrackConfig.detector,
    estimator: Annotated[
        str,
        typer.Option(
            "--estimator",
            help="eskf (OpenShoe/PyShoe error-state Kalman filter) or strapdown "
            "(complementary filter + ZUPT with per-swing de-drift).",
        ),
    ] = FootTrackConfig.estimator,
    use_mag: Annotated[
        bool,
        typer.Option("--mag/--no-mag", help="Let the magnetometer set yaw (off: gyro-only yaw)."),
    ] = False,
    loop: Annotated[
        bool,
        typer.Option("--loop", help="The walk ends at its start: report the loop-closure error."),
    ] = False,
) -> None:
    """Dead-reckon a foot-mounted IMU: distance walked, strides, error against ground truth."""
    from freewalk.apps.tracking import track_file, write_outputs

    if detector not in DETECTORS:
        raise ConfigError(f"--detector must be one of {', '.join(DETECTORS)}, got {detector!r}")
    if estimator not in ESTIMATORS:
        raise ConfigError(f"--estimator must be one of {', '.join(ESTIMATORS)}, got {estimator!r}")
    base = FootTrackConfig(detector=detector, estimator=estimator)
    config = replace(base, filter=replace(base.filter, use_mag=use_mag))
    report = track_file(imufile, fmt, imu_topic, config, loop)
    print_summary(f"track {imufile.name}", report.summary)
    for out in write_outputs(report, trajectory, plot):
        console.print(f"wrote {out}")
