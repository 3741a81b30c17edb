"""``freewalk track``: the foot pipeline on a recording (a thin wrapper over apps.tracking)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Annotated

import typer

from freewalk.cli.app import app
from freewalk.cli.common import console, print_summary
from freewalk.cli.options import choice, existing_path, figure_file, metavar_of, output_file
from freewalk.inertial.pipeline import DETECTORS, ESTIMATORS, FootTrackConfig
from freewalk.logs.sources import IMU_FORMATS

FORMATS = (*IMU_FORMATS, "rosbag")


@app.command("track")
def track(
    imufile: Annotated[
        Path,
        typer.Argument(
            help="Foot-IMU recording (SensorConnect CSV, xio CSV, PyShoe .mat, ROS bag); "
            ".gz is fine.",
            callback=existing_path,
        ),
    ],
    fmt: Annotated[
        str | None,
        typer.Option(
            "--format",
            help="The file's format (default: detected from the header).",
            metavar=metavar_of(FORMATS),
            callback=choice(*FORMATS),
        ),
    ] = None,
    imu_topic: Annotated[
        str | None, typer.Option("--imu-topic", help="IMU topic in a bag.", metavar="TOPIC")
    ] = None,
    trajectory: Annotated[
        Path | None,
        typer.Option(
            "--trajectory", help="Write one pose per stance (TUM).", callback=output_file()
        ),
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(
            "--plot",
            help="Write the figure: the track seen from above, against the footprints "
            "(.png/.pdf/.svg).",
            callback=figure_file(),
        ),
    ] = None,
    detector: Annotated[
        str,
        typer.Option(
            "--detector",
            help="Stance detector: adaptive (gait-adaptive SHOE), zupt (gait rule + accel "
            "gate), gait (|w_xy| > 1 rad/s), shoe.",
            metavar=metavar_of(DETECTORS),
            callback=choice(*DETECTORS),
        ),
    ] = FootTrackConfig.detector,
    estimator: Annotated[
        str,
        typer.Option(
            "--estimator",
            help="eskf (OpenShoe/PyShoe error-state Kalman filter) or strapdown "
            "(complementary filter + ZUPT with per-swing de-drift).",
            metavar=metavar_of(ESTIMATORS),
            callback=choice(*ESTIMATORS),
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
    from freewalk.apps.tracking import TrackRequest, track_file, write_outputs

    base = FootTrackConfig(detector=detector, estimator=estimator)
    config = replace(base, filter=replace(base.filter, use_mag=use_mag))
    report = track_file(TrackRequest(imufile, fmt, imu_topic, config, loop))
    print_summary(f"track {imufile.name}", report.summary)
    for out in write_outputs(report, trajectory, plot):
        console.print(f"wrote {out}")
