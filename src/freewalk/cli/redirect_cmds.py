"""``freewalk simulate``: redirected walking in a simulated room."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from freewalk.cli.app import app
from freewalk.cli.common import print_summary, progress
from freewalk.logs.atomic import write_text_atomic
from freewalk.redirect.registry import CONTROLLERS


@app.command("simulate")
def simulate_cmd(
    room: str = typer.Option(..., "--room", help="Built-in room, square-N, rect-WxH or .json."),
    controller: str = typer.Option(..., "--controller", help=f"One of {', '.join(CONTROLLERS)}."),
    limits: str = typer.Option("dissertation", "--limits", help="dissertation | imperceptible."),
    path: str = typer.Option(
        "random", "--path", help="random | straight | walk-straight | walk-randomly."
    ),
    paths: int = typer.Option(1, "--paths", help="Number of seeded virtual paths."),
    length_m: float | None = typer.Option(
        None, "--length-m", help="Path length (default 400 m random, 1000 m straight)."
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of the first path (then seed+1, ...)."),
    walker: str = typer.Option("toolkit", "--walker", help="toolkit | human | human-gentle."),
    reset: str = typer.Option("2:1", "--reset", help="2:1 | reset-to-center | reset-to-gradient."),
    beams: int = typer.Option(1081, "--beams", help="Simulated laser beams (laser controllers)."),
    start: str | None = typer.Option(
        None, "--start", help="Start pose 'x,y,heading_deg' (default: centre, +x)."
    ),
    json_out: str | None = typer.Option(None, "--json", help="Write the report as JSON."),
    plot: str | None = typer.Option(None, "--plot", help="PNG of the first run's paths."),
    walkers: int = typer.Option(1, "--walkers", help="People sharing the room (1-8)."),
    range_sensor: str = typer.Option(
        "laser", "--range-sensor", help="laser | ultrasonic (what laser controllers see)."
    ),
    srl_models: str | None = typer.Option(
        None, "--srl-models", help="Folder of OpenRDW's SRLNet_*.onnx (controller srl)."
    ),
    virtual_world: str = typer.Option(
        "open", "--virtual-world", help="open | apartment | office | corridors."
    ),
) -> None:
    """Walk virtual paths under a redirection controller; print the metrics."""
    from freewalk.apps.simulate import parse_start, simulate

    with progress("simulating") as update:
        out = simulate(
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
            parse_start(start),
            on_progress=update,
            walkers=walkers,
            range_sensor=range_sensor,
            srl_models=srl_models,
            virtual_world=virtual_world,
        )
    rep = out.report
    s = rep["summary"]
    print_summary(
        f"{rep['controller']} in {rep['room']} ({rep['limits']} limits, {len(rep['runs'])} x {path}"
        + (f", {walkers} walkers; per walker)" if walkers > 1 else ")"),
        {
            "virtual distance (m)": s["virtual_distance_m"],
            "real distance (m)": s["real_distance_m"],
            "resets": s["resets"],
            "resets per 100 m": s["resets_per_100m"],
            "virtual m between resets": s["mean_virtual_distance_between_resets_m"],
            "min wall distance (m)": s["min_wall_distance_m"],
            "mean wall distance (m)": s["mean_wall_distance_m"],
            "injected rotation (deg)": s["injected_rotation_deg"],
            "peak injected rate (deg/s)": s["peak_injected_rate_deg_s"],
            "time in resets (s)": s["time_in_resets_s"],
            "forced resets (wall contact)": s["forced_resets"],
            "frames over the limits": s["limit_violations"],
            **(
                {
                    "contacts between walkers": s["contacts"],
                    "min separation (m)": s["min_separation_m"],
                    "person resets per walker": s["person_resets"],
                }
                if walkers > 1
                else {}
            ),
        },
    )
    if json_out is not None:
        write_text_atomic(Path(json_out), json.dumps(rep, indent=1))
        typer.echo(f"wrote {json_out}")
    if plot is not None:
        from freewalk.logs.rooms import load_room
        from freewalk.viz.paths import plot_paths

        r = out.results[0]
        plot_paths(
            r.real_xy,
            r.virtual_xy,
            load_room(room),
            Path(plot),
            title=f"{controller} in {rep['room']} ({limits}): real blue, virtual red"
            + (" (walker 1)" if walkers > 1 else ""),
            resets_xy=r.resets_xy,
        )
        typer.echo(f"wrote {plot}")
    if rep.get("interrupted"):
        from freewalk.apps.interrupt import Interrupted, last_signal

        raise Interrupted(f"interrupted after {len(rep['runs'])} of {paths} paths", last_signal())
