"""``freewalk demo``, ``replay``, ``stream`` and ``view``: thin wrappers over freewalk.runtime."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from freewalk.cli.app import app
from freewalk.cli.common import console, print_summary, progress
from freewalk.cli.options import (
    ROOM_HELP,
    check_faults_in_session,
    choice,
    endpoint_text,
    existing,
    fault_texts,
    figure_file,
    metavar_of,
    number,
    output_folder,
    parse_floats,
    pose_text,
    room_text,
    size_text,
)
from freewalk.errors import ConfigError
from freewalk.locomotion.smooth import MODES as WALKING_MODES
from freewalk.redirect.limits import PRESETS
from freewalk.redirect.registry import CONTROLLERS

LIMITS = tuple(PRESETS)
MINUTES = number(gt=0, le=24 * 60, unit="minutes")
SEED = number(ge=0, le=2**32 - 1)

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
    slow = summary.get("frames_over_budget")
    if isinstance(slow, dict):
        rows[f"frames_over_{slow['budget_ms']:g}ms"] = (
            f"{slow['total']} (preempted {slow['preempted']}, "
            f"waited for a fix {slow['waited_for_fix']}, blocked {slow['blocked']}, "
            f"own {slow['own']})"
        )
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
OSC_OPTION = typer.Option("--osc", help=OSC_HELP, metavar="HOST:PORT", callback=endpoint_text)
WS_OPTION = typer.Option("--websocket", help=WS_HELP, metavar="HOST:PORT", callback=endpoint_text)
LIMITS_OPTION = typer.Option(
    "--limits", help="Gain limits preset.", metavar=metavar_of(LIMITS), callback=choice(*LIMITS)
)
CONTROLLER_OPTION = typer.Option(
    "--controller",
    help=f"Redirection controller: {', '.join(CONTROLLERS)}.",
    metavar="NAME",
    callback=choice(*CONTROLLERS),
)
MINUTES_OPTION = typer.Option("--minutes", help="Session length (minutes).", callback=MINUTES)
WALKING_OPTION = typer.Option(
    "--walking",
    help="Virtual walking: stride (the continuous body, default) or chv (the literal "
    "Ch. V mapping: the body moves only in the foot's swing).",
    metavar=metavar_of(WALKING_MODES),
    callback=choice(*WALKING_MODES),
)
RUN_ARGUMENT = typer.Argument(
    help="A run folder written by freewalk demo or live.", callback=existing("folder")
)

WEB_HELP = (
    "Serve the operator's live page (map, scan, paths, warnings, gauges) on HOST:PORT "
    "or PORT (loopback; e.g. 8080, 0 = any free port); implies --realtime."
)


def _web_sinks(web: str | None, room: str | None, map_path: Path | None, limits: str) -> list[Any]:
    """The live page's sink for --web (none without it); prints the address to open."""
    if web is None:
        return []
    from freewalk.logs.rooms import load_room
    from freewalk.viz.web import web_sink_for

    segments = load_room(room).segments if room else None
    sink = web_sink_for(web, segments, map_path, limits, title=f"freewalk ({limits} limits)")
    console.print(f"live page: {sink.url}")
    return [sink]


@app.command("demo")
def demo_cmd(
    room: Annotated[
        str,
        typer.Option(
            "--room",
            help=ROOM_HELP,
            metavar="ROOM",
            callback=room_text,
        ),
    ] = "court",
    controller: Annotated[str, CONTROLLER_OPTION] = "potential-field",
    limits: Annotated[str, LIMITS_OPTION] = "dissertation",
    minutes: Annotated[float, MINUTES_OPTION] = 10.0,
    walking: Annotated[str, WALKING_OPTION] = "stride",
    seed: Annotated[
        int, typer.Option("--seed", help="Seed of the person, path, sensors.", callback=SEED)
    ] = 0,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Run folder (default runs/demo-SEED).", callback=output_folder),
    ] = None,
    fault: Annotated[
        list[str] | None,
        typer.Option(
            "--fault",
            help="Inject a fault: KIND@START+DURATION[:RATE], e.g. laser-unplug@60+5 "
            "(kinds: laser-unplug, foot-dropout, head-dropout, corrupt-laser, corrupt-foot, "
            "corrupt-head). Repeatable.",
            metavar="KIND@START+DURATION",
            callback=fault_texts,
        ),
    ] = None,
    reset_buffer_m: Annotated[
        float,
        typer.Option(
            "--reset-buffer",
            help="Start a reset this close (m) to a wall ahead.",
            callback=number(ge=0, le=10, unit="m"),
        ),
    ] = 1.0,
    mapping_m: Annotated[
        float,
        typer.Option(
            "--mapping-m",
            help="Length (m) of the loop walked to map the room first.",
            callback=number(gt=0, le=10_000, unit="m"),
        ),
    ] = 60.0,
    osc: Annotated[str | None, OSC_OPTION] = None,
    websocket: Annotated[str | None, WS_OPTION] = None,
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
    web: Annotated[str | None, typer.Option("--web", help=WEB_HELP, metavar="HOST:PORT")] = None,
) -> None:
    """A complete simulated session: map the room, walk N minutes, write the run folder."""
    from freewalk.apps.demo import DemoConfig, run_demo
    from freewalk.runtime.faults import parse_fault

    check_faults_in_session("--fault", fault or [], minutes)
    cfg = DemoConfig(
        room=room,
        controller=controller,
        limits=limits,
        minutes=minutes,
        walking=walking,
        seed=seed,
        reset_buffer_m=reset_buffer_m,
        mapping_length_m=mapping_m,
        faults=tuple(parse_fault(f) for f in fault or []),
    )
    folder = out if out is not None else _free_folder(Path("runs") / f"demo-{seed}")
    sinks = _web_sinks(web, room, folder / "map.json", limits)
    sinks += _stream_sinks(osc, websocket, realtime or view or web is not None)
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
    run: Annotated[Path, RUN_ARGUMENT],
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Where to write (default RUN/replay).", callback=output_folder),
    ] = None,
    osc: Annotated[str | None, OSC_OPTION] = None,
    websocket: Annotated[str | None, WS_OPTION] = None,
    realtime: Annotated[bool, typer.Option("--realtime", help="Run at wall-clock pace.")] = False,
    force: Annotated[bool, typer.Option("--force", help=FORCE_HELP)] = False,
    web: Annotated[str | None, typer.Option("--web", help=WEB_HELP, metavar="HOST:PORT")] = None,
) -> None:
    """Rerun a recorded session from its bag through the same loop; compare the outputs."""
    from freewalk.apps.replay import replay
    from freewalk.viz.web import run_limits

    sinks = _web_sinks(web, None, run / "map.json", run_limits(run))
    sinks += _stream_sinks(osc, websocket, realtime or web is not None)
    with progress(f"replay {run}") as update:
        summary = replay(run, out, sinks=sinks, on_progress=update, force=force)
    print_summary(f"freewalk replay ({run})", _table(summary))
    if not all(summary["identical"].values()):
        raise typer.Exit(1)


@app.command("stream")
def stream_cmd(
    run: Annotated[
        Path | None,
        typer.Argument(help="A run folder to replay and stream.", callback=existing("folder")),
    ] = None,
    demo: Annotated[
        bool, typer.Option("--demo", help="Stream a live simulated session instead.")
    ] = False,
    osc: Annotated[str | None, OSC_OPTION] = None,
    websocket: Annotated[str | None, WS_OPTION] = "127.0.0.1:8765",
    minutes: Annotated[
        float, typer.Option("--minutes", help="--demo: session length.", callback=MINUTES)
    ] = 10.0,
    room: Annotated[
        str, typer.Option("--room", help="--demo: the room.", metavar="ROOM", callback=room_text)
    ] = "court",
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Where to write the outputs.", callback=output_folder),
    ] = None,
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
    run: Annotated[Path, RUN_ARGUMENT],
    screenshot: Annotated[
        Path | None,
        typer.Option(
            "--screenshot",
            help="Render one frame offscreen and save it (.png or .jpg).",
            callback=figure_file(raster_only=True),
        ),
    ] = None,
    t_s: Annotated[
        float | None,
        typer.Option(
            "--time",
            help="Session time (s) of the screenshot (default: the middle).",
            callback=number(ge=0, unit="s; at most the run's end"),
        ),
    ] = None,
    size: Annotated[
        str,
        typer.Option("--size", help="Window size WxH (pixels).", metavar="WxH", callback=size_text),
    ] = "800x600",
    web: Annotated[
        str | None,
        typer.Option(
            "--web",
            help="Play the run on the live page at HOST:PORT instead.",
            metavar="HOST:PORT",
        ),
    ] = None,
    speed: Annotated[
        float,
        typer.Option(
            "--speed",
            help="Playback speed on the live page (2 = twice wall-clock pace).",
            callback=number(gt=0, unit="x"),
        ),
    ] = 1.0,
) -> None:
    """The first-person farm view of a recorded session (window, or --screenshot)."""
    from freewalk.viz.viewer import view_run

    if web is not None:
        from freewalk.viz.web import play_run, run_limits

        sinks = _web_sinks(web, None, run / "map.json", run_limits(run))
        play_run(run, sinks[0], speed=speed)
        return

    w, h = (int(v) for v in size.lower().split("x"))  # checked by its callback
    path = view_run(run, screenshot, t_s, (w, h))
    if path is not None:
        console.print(f"wrote {path}")


@app.command("live")
def live_cmd(
    map_path: Annotated[
        Path,
        typer.Option(
            "--map",
            help="The room's line map (freewalk map --out MAP.json).",
            callback=existing(),
        ),
    ],
    out: Annotated[
        Path, typer.Option("--out", help="Run folder to write.", callback=output_folder)
    ],
    laser: Annotated[
        str | None, typer.Option("--laser", help="Hokuyo serial port.", metavar="PORT")
    ] = None,
    foot_imu: Annotated[
        str | None, typer.Option("--foot-imu", help="3DM-GX3-25 port.", metavar="PORT")
    ] = None,
    head_imu: Annotated[
        str | None,
        typer.Option("--head-imu", help="3DM-GX3 port or 'isense'.", metavar="PORT|isense"),
    ] = None,
    start: Annotated[
        str,
        typer.Option(
            "--start",
            help="Where the user starts in the map: X,Y,YAW_DEG.",
            metavar="X,Y,YAW_DEG",
            callback=pose_text(),
        ),
    ] = "0,0,0",
    controller: Annotated[str, CONTROLLER_OPTION] = "potential-field",
    limits: Annotated[str, LIMITS_OPTION] = "dissertation",
    minutes: Annotated[float, MINUTES_OPTION] = 10.0,
    walking: Annotated[str, WALKING_OPTION] = "stride",
    room: Annotated[
        str | None,
        typer.Option(
            "--room",
            help="Floor plan for absolute controllers (built-in name or .json).",
            metavar="ROOM",
            callback=room_text,
        ),
    ] = None,
    osc: Annotated[str | None, OSC_OPTION] = None,
    websocket: Annotated[str | None, WS_OPTION] = None,
    web: Annotated[str | None, typer.Option("--web", help=WEB_HELP, metavar="HOST:PORT")] = None,
) -> None:
    """A session on the live devices: locomotion, redirection, pose stream, recording."""
    import math

    from freewalk.apps.live import run_live

    x, y, yaw_deg = parse_floats("--start", start, ("X", "Y", "YAW_DEG"))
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
        extra_sinks=_web_sinks(web, room, map_path, limits) + _stream_sinks(osc, websocket, False),
        walking=walking,
    )
    print_summary(f"freewalk live ({out})", _table(summary))
