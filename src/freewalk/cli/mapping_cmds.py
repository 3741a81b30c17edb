"""``freewalk map`` and ``freewalk localize`` (thin wrappers over freewalk.apps.mapping)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer

from freewalk.cli.app import app
from freewalk.cli.common import console, print_summary, progress
from freewalk.cli.options import (
    choice,
    existing,
    figure_file,
    metavar_of,
    number,
    output_file,
    parse_floats,
    pose_text,
    source_text,
)
from freewalk.mapping.line_merge import MERGE_RULES

SOURCE_HELP = (
    "A CARMEN log (.log/.log.gz/.clf), a ROS bag, or sim:ROOM for a simulated walk "
    "(ballroom, court, hive, corridor, office, l-shaped, square-N, rect-WxH)."
)


MODES = ("graph", "line", "point")
WALKS = ("loop", "random")
LENGTH = number(gt=0, le=100_000, unit="m")
SEED = number(ge=0, le=2**32 - 1)
PLOT = figure_file()
PLOT_HELP = "Write the figure: map, trajectory against the truth, error per scan (.png/.pdf/.svg)."
# Options that map and localize share (one definition each).
SEED_OPTION = typer.Option("--seed", help="Seed of a simulated walk.", callback=SEED)
WALK_OPTION = typer.Option(
    "--walk", help="sim: the walk's shape.", metavar=metavar_of(WALKS), callback=choice(*WALKS)
)
LENGTH_OPTION = typer.Option("--length", help="sim: walk length (m).", callback=LENGTH)
LASER_TOPIC_OPTION = typer.Option(
    "--laser-topic", help="LaserScan topic in a bag.", metavar="TOPIC"
)
PLOT_OPTION = typer.Option("--plot", help=PLOT_HELP, callback=PLOT)


def _tum_options(frame: str) -> tuple[Any, Any]:
    """--trajectory and --ground-truth, whose poses are in ``frame``."""
    return (
        typer.Option(
            "--trajectory",
            help=f"Write one pose per scan (TUM), frame: {frame}.",
            callback=output_file(),
        ),
        typer.Option(
            "--ground-truth",
            help=f"Write the true poses (TUM) in {frame} frame.",
            callback=output_file(),
        ),
    )


MAP_TUM = _tum_options("the first scan's")
LOCALIZE_TUM = _tum_options("the map's")


def _pose(text: str | None, option: str) -> list[float] | None:
    """X,Y,YAW_DEG -> [x, y, yaw_rad]; None stays None (checked by the option's callback)."""
    if text is None:
        return None
    x, y, deg = parse_floats(option, text, ("X", "Y", "YAW_DEG"))
    return [x, y, math.radians(deg)]


@app.command("map")
def map_cmd(
    source: Annotated[str, typer.Argument(help=SOURCE_HELP, callback=source_text)],
    out: Annotated[
        Path, typer.Option("--out", help="Write the map here (JSON).", callback=output_file())
    ],
    trajectory: Annotated[Path | None, MAP_TUM[0]] = None,
    ground_truth: Annotated[Path | None, MAP_TUM[1]] = None,
    plot: Annotated[Path | None, PLOT_OPTION] = None,
    grid: Annotated[
        Path | None,
        typer.Option(
            "--grid",
            help="Write an occupancy grid for ROS map_server (NAME.yaml + NAME.pgm).",
            callback=output_file(".yaml"),
        ),
    ] = None,
    mode: Annotated[
        str | None,
        typer.Option(
            "--mode",
            help="graph (default: graph SLAM with loop closure) | line (the dissertation's "
            "line SLAM; the default with --separated or --merge) | point (its point SLAM).",
            metavar=metavar_of(MODES),
            callback=choice(*MODES),
        ),
    ] = None,
    no_odometry: Annotated[
        bool,
        typer.Option("--no-odometry", help="Graph mode: ignore the log's odometry (/odom)."),
    ] = False,
    separated: Annotated[
        bool,
        typer.Option(
            "--separated",
            help="Separated offline map building (Ch. IV-B): denser merge, only some scans merged.",
        ),
    ] = False,
    merge: Annotated[
        str | None,
        typer.Option(
            "--merge",
            help="Line merge rule: view (Ch. III-D, the SLAM default) | replace "
            "(Ch. IV-B, the --separated default) | anchor (keep the old map, add the new).",
            metavar=metavar_of(MERGE_RULES),
            callback=choice(*MERGE_RULES),
        ),
    ] = None,
    seed: Annotated[int, SEED_OPTION] = 0,
    walk: Annotated[str, WALK_OPTION] = "loop",
    length_m: Annotated[float, LENGTH_OPTION] = 60.0,
    laser_topic: Annotated[str | None, LASER_TOPIC_OPTION] = None,
) -> None:
    """Map a room from laser scans: line map, trajectory, errors against ground truth."""
    from freewalk.apps.mapping import MapRequest, map_source, write_outputs

    req = MapRequest(
        source,
        mode,
        separated,
        merge,
        seed,
        laser_topic,
        walk,
        length_m,
        use_odometry=not no_odometry,
    )
    with progress("mapping") as update:
        report = map_source(req, update)
    print_summary(f"map {source}", report.summary)
    for path in write_outputs(report, out, trajectory, ground_truth, plot, grid=grid):
        console.print(f"wrote {path}")


@app.command("localize")
def localize_cmd(
    source: Annotated[str, typer.Argument(help=SOURCE_HELP, callback=source_text)],
    map_file: Annotated[
        Path, typer.Option("--map", help="A map from `freewalk map`.", callback=existing())
    ],
    trajectory: Annotated[Path | None, LOCALIZE_TUM[0]] = None,
    ground_truth: Annotated[Path | None, LOCALIZE_TUM[1]] = None,
    plot: Annotated[Path | None, PLOT_OPTION] = None,
    initial: Annotated[
        str | None,
        typer.Option(
            "--initial",
            help="First pose X,Y,YAW_DEG in the map (default: the truth's first pose "
            "for a simulated walk, else the map's origin).",
            metavar="X,Y,YAW_DEG",
            callback=pose_text(),
        ),
    ] = None,
    search: Annotated[
        bool, typer.Option("--search", help="Find the first pose by a global grid search.")
    ] = False,
    seed: Annotated[int, SEED_OPTION] = 1,
    walk: Annotated[str, WALK_OPTION] = "random",
    length_m: Annotated[float, LENGTH_OPTION] = 60.0,
    laser_topic: Annotated[str | None, LASER_TOPIC_OPTION] = None,
) -> None:
    """Localise every scan of a source against a fixed map (Ch. IV-C)."""
    from freewalk.apps.mapping import LocalizeRequest, localize_source, write_outputs

    T0 = _pose(initial, "--initial")
    req = LocalizeRequest(
        source,
        map_file,
        seed,
        laser_topic,
        walk,
        length_m,
        None if T0 is None else (T0[0], T0[1], T0[2]),
        search,
    )
    with progress("localising") as update:
        report = localize_source(req, update)
    print_summary(f"localize {source}", report.summary)
    for path in write_outputs(report, None, trajectory, ground_truth, plot):
        console.print(f"wrote {path}")


@app.command("evaluate")
def evaluate_cmd(
    trajectory: Annotated[
        Path,
        typer.Argument(help="A TUM trajectory (freewalk's or any).", callback=existing()),
    ],
    relations: Annotated[
        Path,
        typer.Option(
            "--relations", help="A .relations file (Kümmerle et al. 2009).", callback=existing()
        ),
    ],
    bag: Annotated[
        Path | None,
        typer.Option(
            "--bag",
            help="The log's bag: its tf_static gives the laser's mounting.",
            callback=existing(),
        ),
    ] = None,
    laser_offset: Annotated[
        str | None,
        typer.Option(
            "--laser-offset",
            help="T_base_laser X,Y,YAW_DEG (instead of --bag).",
            metavar="X,Y,YAW_DEG",
            callback=pose_text(),
        ),
    ] = None,
    child_frame: Annotated[
        str | None,
        typer.Option(
            "--child-frame",
            help="laser | base_link (default: the TUM header's, else base_link).",
            metavar="laser|base_link",
            callback=choice("laser", "base_link"),
        ),
    ] = None,
    max_dt_ms: Annotated[
        float,
        typer.Option(
            "--max-dt-ms",
            help="Stamp tolerance when matching poses (ms).",
            callback=number(gt=0, le=10_000, unit="ms"),
        ),
    ] = 1.0,
) -> None:
    """Score a trajectory on relations: mean/std of its translation and rotation errors."""
    from freewalk.apps.evaluate import EvaluateRequest, evaluate_trajectory

    offset = _pose(laser_offset, "--laser-offset")
    report = evaluate_trajectory(
        EvaluateRequest(
            trajectory,
            relations,
            bag,
            None if offset is None else (offset[0], offset[1], offset[2]),
            child_frame,
            max_dt_ms * 1e-3,
        )
    )
    print_summary(f"evaluate {trajectory}", report.summary)
