"""``freewalk demo``, ``replay``, ``stream`` and ``view``: thin wrappers over freewalk.runtime."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from freewalk.cli.app import app
from freewalk.cli.common import console, print_summary, progress
from freewalk.errors import ConfigError

TABLE_KEYS = (
    "room",
    "controller",
    "limits",
    "duration_s",
    "virtual_distance_m",
    "real_distance_m",
    "resets",
    "min_wall_distance_m",
    "injected_rotation_deg",
    "reset_rotation_deg",
    "frame_ms_p50",
    "frame_ms_p99",
    "frame_cpu_ms_p99",
    "real_estimate_rmse_m",
    "virtual_extent_m",
    "realtime_factor",
    "elapsed_s",
    "faults",
)


def _table(summary: dict[str, Any]) -> dict[str, Any]:
    rows = {k: summary[k] for k in TABLE_KEYS if k in summary}
    faults = rows.get("faults")
    if isinstance(faults, dict):
        rows["faults"] = ", ".join(f"{k}={v}" for k, v in faults.items()) or "none"
    if "identical" in summary:
        rows["identical to the recording"] = ", ".join(
            f"{k}: {'yes' if v else 'NO'}" for k, v in summary["identical"].items()
        )
    return rows


def _stream_sinks(
    osc: str | None, websocket: str | None, realtime: bool, max_clients: int | None = None
) -> list[Any]:
    from freewalk.runtime.stream import PoseStream, RealtimePacer, StreamConfig, parse_endpoint

    sinks: list[Any] = []
    if osc or websocket:
        limit = {} if max_clients is None else {"max_clients": max_clients}
        sinks.append(
            PoseStream(
                StreamConfig(
                    osc=parse_endpoint(osc) if osc else None,
                    websocket=parse_endpoint(websocket) if websocket else None,
                    **limit,
                )
            )
        )
        if websocket:
            console.print(f"pose stream: WebSocket on ws://{websocket}")
        if osc:
            console.print(f"pose stream: OSC to udp://{osc} {'/freewalk/pose'}")
    if realtime:
        sinks.append(RealtimePacer())
    return sinks


def _free_folder(folder: Path) -> Path:
    """The default run folder, or the next free one (demo-0-2, ...) so make demo can rerun."""
    from freewalk.logs.runfolder import RunFolder

    return RunFolder.at(folder).next_free().root


FORCE_HELP = "Write into a non-empty --out folder, replacing what is there."
OSC_HELP = "Stream poses over OSC/UDP to HOST:PORT (e.g. 127.0.0.1:9000)."
WS_HELP = "Serve poses over WebSocket on HOST:PORT (e.g. 127.0.0.1:8765)."


@app.command("demo")
def demo_cmd(
    room: Annotated[
        str, typer.Option("--room", help="Built-in room, square-N, rect-WxH or a floor-plan .json.")
    ] = "court",
    controller: Annotated[
        str,
        typer.Option(
            "--controller", help="Redirection controller (freewalk simulate --help lists them)."
        ),
    ] = "potential-field",
    limits: Annotated[
        str, typer.Option("--limits", help="dissertation | imperceptible.")
    ] = "dissertation",
    minutes: Annotated[float, typer.Option("--minutes", help="Session length.")] = 10.0,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the person, path, sensors.")] = 0,
    out: Annotated[
        Path | None, typer.Option("--out", help="Run folder (default runs/demo-SEED).")
    ] = None,
    fault: Annotated[
        list[str] | None,
        typer.Option(
            "--fault",
            help="Inject a fault: KIND@START+DURATION[:RATE], e.g. laser-unplug@60+5 "
            "(kinds: laser-unplug, foot-dropout, head-dropout, corrupt-laser, corrupt-foot, "
            "corrupt-head). Repeatable.",
        ),
    ] = None,
    reset_buffer_m: Annotated[
        float, typer.Option("--reset-buffer", help="Start a reset this close (m) to a wall ahead.")
    ] = 1.0,
    mapping_m: Annotated[
        float,
        typer.Option("--mapping-m", help="Length (m) of the loop walked to map the room first."),
    ] = 60.0,
    osc: Annotated[str | None, typer.Option("--osc", help=OSC_HELP)] = None,
    websocket: Annotated[str | None, typer.Option("--websocket", help=WS_HELP)] = None,
    realtime: Annotated[
        bool, typer.Option("--realtime", help="Run at wall-clock pace (for a live VR client).")
    ] = False,
    view: Annotated[
        bool,
        typer.Option(
            "--view",
            help="Show the live first-person farm view "
            "in a window (needs a display; implies --realtime).",
        ),
    ] = False,
    force: Annotated[bool, typer.Option("--force", help=FORCE_HELP)] = False,
) -> None:
    """A complete simulated session: map the room, walk N minutes, write the run folder."""
    from freewalk.apps.demo import DemoConfig, run_demo
    from freewalk.runtime.faults import parse_fault

    cfg = DemoConfig(
        room=room,
        controller=controller,
        limits=limits,
        minutes=minutes,
        seed=seed,
        reset_buffer_m=reset_buffer_m,
        mapping_length_m=mapping_m,
        faults=tuple(parse_fault(f) for f in fault or []),
    )
    folder = out if out is not None else _free_folder(Path("runs") / f"demo-{seed}")
    sinks = _stream_sinks(osc, websocket, realtime or view)
    if view:
        from freewalk.logs.rooms import load_room
        from freewalk.viz.viewer import FarmViewer, ViewerSink, has_display

        if not has_display():
            raise ConfigError(
                "--view needs a display; use freewalk view RUN --screenshot OUT.png afterwards"
            )
        plan = load_room(room)
        sinks.append(
            ViewerSink(
                FarmViewer(
                    plan.segments,
                    offscreen=False,
                    origin_xy=(float(plan.center[0]), float(plan.center[1])),
                ),
                every=2,
            )
        )
    with progress(f"demo: mapping {room}, then {minutes:g} min") as update:
        summary = run_demo(cfg, folder, extra_sinks=sinks, on_progress=update, force=force)
    print_summary(f"freewalk demo ({folder})", _table(summary))
    console.print(
        f"wrote {folder}/ (session/, map.json, trajectory_*.tum, paths.png, summary.json)"
    )


@app.command("replay")
def replay_cmd(
    run: Annotated[Path, typer.Argument(help="A run folder written by freewalk demo.")],
    out: Annotated[
        Path | None, typer.Option("--out", help="Where to write (default RUN/replay).")
    ] = None,
    osc: Annotated[str | None, typer.Option("--osc", help=OSC_HELP)] = None,
    websocket: Annotated[str | None, typer.Option("--websocket", help=WS_HELP)] = None,
    realtime: Annotated[bool, typer.Option("--realtime", help="Wall-clock pace.")] = False,
    force: Annotated[bool, typer.Option("--force", help=FORCE_HELP)] = False,
) -> None:
    """Rerun a recorded session from its bag through the same loop; compare the outputs."""
    from freewalk.apps.replay import replay

    with progress(f"replay {run}") as update:
        summary = replay(
            run,
            out,
            sinks=_stream_sinks(osc, websocket, realtime),
            on_progress=update,
            force=force,
        )
    print_summary(f"freewalk replay ({run})", _table(summary))
    if not all(summary["identical"].values()):
        raise typer.Exit(1)


@app.command("stream")
def stream_cmd(
    run: Annotated[Path | None, typer.Argument(help="A run folder to replay and stream.")] = None,
    demo: Annotated[
        bool, typer.Option("--demo", help="Stream a live simulated session instead.")
    ] = False,
    osc: Annotated[str | None, typer.Option("--osc", help=OSC_HELP)] = None,
    websocket: Annotated[str | None, typer.Option("--websocket", help=WS_HELP)] = "127.0.0.1:8765",
    minutes: Annotated[float, typer.Option("--minutes", help="--demo: session length.")] = 10.0,
    room: Annotated[str, typer.Option("--room", help="--demo: the room.")] = "court",
    out: Annotated[Path | None, typer.Option("--out", help="Where to write the outputs.")] = None,
    fast: Annotated[bool, typer.Option("--fast", help="Do not hold to the wall clock.")] = False,
    force: Annotated[bool, typer.Option("--force", help=FORCE_HELP)] = False,
    max_clients: Annotated[
        int, typer.Option("--max-clients", help="WebSocket clients served at once (more: refused).")
    ] = 16,
) -> None:
    """Stream VirtualPoses to a VR engine (OSC and/or WebSocket) at the display rate."""
    if (run is None) == (not demo):
        raise ConfigError("give a RUN folder or --demo (not both)")
    sinks = _stream_sinks(osc, websocket, not fast, max_clients)
    if demo:
        from freewalk.apps.demo import DemoConfig, run_demo

        folder = out if out is not None else _free_folder(Path("runs") / "stream-demo")
        summary = run_demo(
            DemoConfig(room=room, minutes=minutes), folder, extra_sinks=sinks, force=force
        )
    else:
        from freewalk.apps.replay import replay

        assert run is not None
        summary = replay(run, out, sinks=sinks, force=force)
    print_summary("freewalk stream", _table(summary) | summary.get("stream", {}))


@app.command("view")
def view_cmd(
    run: Annotated[Path, typer.Argument(help="A run folder written by freewalk demo.")],
    screenshot: Annotated[
        Path | None,
        typer.Option("--screenshot", help="Render one frame offscreen and save it as PNG."),
    ] = None,
    t_s: Annotated[
        float | None,
        typer.Option("--time", help="Session time (s) of the screenshot (default: the middle)."),
    ] = None,
    size: Annotated[str, typer.Option("--size", help="Window size WxH.")] = "800x600",
) -> None:
    """The first-person farm view of a recorded session (window, or --screenshot)."""
    from freewalk.viz.viewer import view_run

    try:
        w, h = (int(v) for v in size.lower().split("x"))
    except ValueError as exc:
        raise ConfigError(f"--size must be WxH, got {size!r}") from exc
    path = view_run(run, screenshot, t_s, (w, h))
    if path is not None:
        console.print(f"wrote {path}")


@app.command("live")
def live_cmd(
    map_path: Annotated[
        Path, typer.Option("--map", help="The room's line map (freewalk map --out MAP.json).")
    ],
    out: Annotated[Path, typer.Option("--out", help="Run folder to write.")],
    laser: Annotated[str | None, typer.Option("--laser", help="Hokuyo serial port.")] = None,
    foot_imu: Annotated[str | None, typer.Option("--foot-imu", help="3DM-GX3-25 port.")] = None,
    head_imu: Annotated[
        str | None, typer.Option("--head-imu", help="3DM-GX3 port or 'isense'.")
    ] = None,
    start: Annotated[
        str, typer.Option("--start", help="Where the user starts in the map: X,Y,YAW_DEG.")
    ] = "0,0,0",
    controller: Annotated[
        str, typer.Option("--controller", help="Redirection controller.")
    ] = "potential-field",
    limits: Annotated[
        str, typer.Option("--limits", help="dissertation | imperceptible.")
    ] = "dissertation",
    minutes: Annotated[float, typer.Option("--minutes", help="Session length.")] = 10.0,
    room: Annotated[
        str | None,
        typer.Option(
            "--room", help="Floor plan for absolute controllers (built-in name or .json)."
        ),
    ] = None,
    osc: Annotated[str | None, typer.Option("--osc", help=OSC_HELP)] = None,
    websocket: Annotated[str | None, typer.Option("--websocket", help=WS_HELP)] = None,
) -> None:
    """A session on the live devices: locomotion, redirection, pose stream, recording."""
    import math

    from freewalk.apps.live import run_live

    try:
        x, y, yaw_deg = (float(v) for v in start.split(","))
    except ValueError as exc:
        raise ConfigError(f"--start must be X,Y,YAW_DEG, got {start!r}") from exc
    summary = run_live(
        laser,
        foot_imu,
        head_imu,
        str(map_path),
        (x, y, math.radians(yaw_deg)),
        str(out),
        controller,
        limits,
        minutes,
        room,
        extra_sinks=_stream_sinks(osc, websocket, False),
    )
    print_summary(f"freewalk live ({out})", _table(summary))
