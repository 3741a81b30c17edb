"""``freewalk simulate``: redirected walking in a simulated room."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from freewalk.cli.app import app
from freewalk.cli.common import console, progress
from freewalk.cli.options import (
    ROOM_HELP,
    choice,
    figure_file,
    metavar_of,
    number,
    one_of,
    output_file,
    pose_text,
    room_text,
)
from freewalk.logs.atomic import write_text_atomic
from freewalk.redirect.limits import PRESETS
from freewalk.redirect.registry import CONTROLLERS
from freewalk.redirect.resets import RESET_KINDS
from freewalk.sim.paths import PATHS
from freewalk.sim.rdw import RANGE_SENSORS
from freewalk.sim.virtual_worlds import VIRTUAL_WORLDS
from freewalk.sim.walkers import WALKERS

LIMITS = tuple(PRESETS)
JSON_FILE = output_file(".json")
FIGURE_FILE = figure_file()

# (label, summary key): the per-path means the table shows with their 95 % intervals.
ROWS = (
    ("virtual distance (m)", "virtual_distance_m"),
    ("real distance (m)", "real_distance_m"),
    ("resets", "resets"),
    ("resets per 100 m", "resets_per_100m"),
    ("virtual m between resets", "mean_virtual_distance_between_resets_m"),
    ("mean wall distance (m)", "mean_wall_distance_m"),
    ("injected rotation (deg)", "injected_rotation_deg"),
    ("peak injected rate (deg/s)", "peak_injected_rate_deg_s"),
    ("time in resets (s)", "time_in_resets_s"),
    ("forced resets (wall contact)", "forced_resets"),
    ("frames over the limits", "limit_violations"),
)
# Shown with several walkers in the room.
WALKER_ROWS = (
    ("contacts between walkers", "contacts"),
    ("min separation (m)", "min_separation_m"),
    ("person resets per walker", "person_resets"),
)


def _table(title: str, s: dict[str, Any], walkers: int = 1) -> Table:
    """Per-path means with their 95 % intervals; the minimum wall distance over all paths."""
    n = int(s["runs"])
    table = Table(title=title, title_justify="left")
    table.add_column("quantity", style="bold")
    table.add_column("mean per path" if n > 1 else "value", justify="right")
    if n > 1:
        table.add_column(f"95 % interval (n = {n})", justify="right")
    for label, key in ROWS + (WALKER_ROWS if walkers > 1 else ()):
        if key not in s:
            continue
        row = [label, f"{s[key]:.4g}"]
        if n > 1:
            half = s.get(key + "_ci95")
            row.append("" if half is None else f"{s[key] - half:.4g} .. {s[key] + half:.4g}")
        table.add_row(*row)
    row = ["min wall distance (m)", f"{s['min_wall_distance_m']:.4g}"]
    table.add_row(*row, *(["(minimum over all paths)"] if n > 1 else []))
    return table


@app.command("simulate")
def simulate_cmd(
    room: str = typer.Option(
        ...,
        "--room",
        help=ROOM_HELP,
        metavar="ROOM",
        callback=room_text,
    ),
    controller: str = typer.Option(
        ...,
        "--controller",
        help=one_of("The redirection controller (docs/redirect.md).", CONTROLLERS),
        metavar="NAME",
        callback=choice(*CONTROLLERS),
    ),
    limits: str = typer.Option(
        "dissertation",
        "--limits",
        help="Gain limits preset.",
        metavar=metavar_of(LIMITS),
        callback=choice(*LIMITS),
    ),
    path: str = typer.Option(
        "random",
        "--path",
        help=one_of("The virtual path's kind.", PATHS),
        metavar="KIND",
        callback=choice(*PATHS),
    ),
    paths: int = typer.Option(
        1, "--paths", help="Number of seeded virtual paths.", callback=number(ge=1, le=10_000)
    ),
    length_m: float | None = typer.Option(
        None,
        "--length-m",
        help="Path length (m; default 400 m random, 1000 m straight).",
        callback=number(gt=0, le=100_000, unit="m"),
    ),
    seed: int = typer.Option(
        0,
        "--seed",
        help="Seed of the first path (then seed+1, ...).",
        callback=number(ge=0, le=2**32 - 1),
    ),
    walker: str = typer.Option(
        "toolkit",
        "--walker",
        help="The simulated person.",
        metavar=metavar_of(WALKERS),
        callback=choice(*WALKERS),
    ),
    reset: str = typer.Option(
        "2:1",
        "--reset",
        help=one_of("Reset strategy at a wall.", RESET_KINDS),
        metavar="KIND",
        callback=choice(*RESET_KINDS),
    ),
    beams: int = typer.Option(
        1081,
        "--beams",
        help="Simulated laser beams (laser controllers).",
        callback=number(ge=3, le=100_000),
    ),
    walkers: int = typer.Option(
        1, "--walkers", help="People sharing the room.", callback=number(ge=1, le=8)
    ),
    range_sensor: str = typer.Option(
        "laser",
        "--range-sensor",
        help="What laser controllers see.",
        metavar=metavar_of(RANGE_SENSORS),
        callback=choice(*RANGE_SENSORS),
    ),
    srl_models: str | None = typer.Option(
        None,
        "--srl-models",
        help="Folder of OpenRDW's SRLNet_*.onnx (controller srl).",
        metavar="PATH",
    ),
    virtual_world: str = typer.Option(
        "open",
        "--virtual-world",
        help="The virtual world the paths are walked in.",
        metavar=metavar_of(VIRTUAL_WORLDS),
        callback=choice(*VIRTUAL_WORLDS),
    ),
    start: str | None = typer.Option(
        None,
        "--start",
        help="Start pose X,Y,HEADING_DEG in the room (default: centre, +x).",
        metavar="X,Y,HEADING_DEG",
        callback=pose_text(("X", "Y", "HEADING_DEG")),
    ),
    json_out: Annotated[
        Path | None,
        typer.Option("--json", help="Write the report as JSON.", callback=JSON_FILE),
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(
            "--plot",
            help="Write the first path's figure: the room to scale, real and virtual paths "
            "(.png/.pdf/.svg).",
            callback=FIGURE_FILE,
        ),
    ] = None,
) -> None:
    """Walk virtual paths under a redirection controller; print the metrics."""
    from freewalk.apps.simulate import SimulateRequest, parse_start, simulate

    req = SimulateRequest(
        room,
        controller,
        limits,
        path,
        paths,
        length_m,
        seed,
        walker,
        reset,
        beams,
        parse_start(start),  # checked finite by its callback
        walkers=walkers,
        range_sensor=range_sensor,
        srl_models=srl_models,
        virtual_world=virtual_world,
    )
    with progress("simulating") as update:
        out = simulate(req, update)
    rep = out.report
    s = rep["summary"]
    n = len(rep["runs"])
    what = f"per-path means of {n} {path} paths" if n > 1 else f"one {path} path"
    if walkers > 1:
        what = f"per-walker means, {walkers} walkers x {n} {path} paths"
    title = f"{rep['controller']} in {rep['room']}, {rep['limits']} limits: {what}"
    console.print(_table(title, s, walkers))
    if json_out is not None:
        write_text_atomic(json_out, json.dumps(rep, indent=1))
        typer.echo(f"wrote {json_out}")
    if plot is not None:
        from freewalk.logs.rooms import load_room
        from freewalk.viz.paths import plot_paths

        r = out.results[0]
        m = r.metrics
        plot_paths(
            r.real_xy,
            r.virtual_xy,
            load_room(room),
            plot,
            title=f"{controller} in {rep['room']} ({limits} limits), seed {seed}: virtual "
            f"{m['virtual_distance_m']:.0f} m, real {m['real_distance_m']:.0f} m, "
            f"{m['resets']} resets" + (" (walker 1)" if walkers > 1 else ""),
            resets_xy=r.resets_xy,
        )
        typer.echo(f"wrote {plot}")
    if rep.get("interrupted"):
        from freewalk.apps.interrupt import Interrupted, last_signal

        raise Interrupted(f"interrupted after {len(rep['runs'])} of {paths} paths", last_signal())
