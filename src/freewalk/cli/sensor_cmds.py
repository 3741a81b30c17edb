"""Commands of the sensors part: ``record``, ``devices``, ``emulate``."""

from __future__ import annotations

import signal
import threading
from pathlib import Path
from types import FrameType
from typing import Annotated

import typer

from freewalk.cli.app import app
from freewalk.cli.common import console, print_summary, progress
from freewalk.cli.options import choice, number, output_folder, room_text
from freewalk.errors import ConfigError, InputError

RATE = number(ge=0, le=1, unit="a fraction of the packets")


@app.command("record")
def record_cmd(
    out: Annotated[
        Path,
        typer.Option("--out", help="New rosbag2 folder to write (MCAP).", callback=output_folder),
    ],
    laser: Annotated[
        str | None,
        typer.Option("--laser", help="Hokuyo port, e.g. /dev/ttyACM0.", metavar="PORT"),
    ] = None,
    foot_imu: Annotated[
        str | None, typer.Option("--foot-imu", help="3DM-GX3-25 port (foot).", metavar="PORT")
    ] = None,
    head_imu: Annotated[
        str | None,
        typer.Option("--head-imu", help="3DM-GX3 port (head), or 'isense'.", metavar="PORT|isense"),
    ] = None,
    duration: Annotated[
        float | None,
        typer.Option(
            "--duration",
            help="Seconds (default: until Ctrl-C).",
            callback=number(gt=0, le=7 * 24 * 3600, unit="s"),
        ),
    ] = None,
    foot_rate: Annotated[
        float,
        typer.Option(
            "--foot-rate",
            help="Foot IMU rate, 1000/n Hz.",
            callback=number(gt=0, le=1000, unit="Hz"),
        ),
    ] = 1000.0,
) -> None:
    """Record the live sensors into a ROS 2 bag: /scan, /imu/foot, /imu/head."""
    from freewalk.apps.record import RecordConfig, record

    stop = threading.Event()
    received: list[int] = []

    def on_term(signum: int, frame: FrameType | None) -> None:
        received.append(signum)
        stop.set()

    # Ctrl-C and SIGTERM end the loop between messages, so no write is cut in half
    handlers = (
        {sig: signal.signal(sig, on_term) for sig in (signal.SIGINT, signal.SIGTERM)}
        if _main_thread()
        else {}
    )
    cfg = RecordConfig(
        out=out,
        laser=laser,
        foot_imu=foot_imu,
        head_imu=head_imu,
        duration_s=duration,
        foot_rate_hz=foot_rate,
    )
    try:
        with progress("recording") as update:
            result = record(cfg, stop=stop, progress=update)
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    rows: dict[str, object] = {
        "bag": str(result.out),
        "seconds": result.duration_s,
        "stopped by": result.stopped_by,
    }
    rows.update({f"messages {k}": v for k, v in sorted(result.counts.items())})
    for name, stats in result.device_stats.items():
        dropped = {k: v for k, v in stats.items() if k != "packets" and v}
        rows[f"dropped {name}"] = ", ".join(f"{k}={v}" for k, v in dropped.items()) or "none"
    print_summary("recording", rows)
    if result.stopped_by.startswith("device lost"):
        raise typer.Exit(1)
    if received:  # the bag is closed and complete; the exit status says what ended it
        raise typer.Exit(128 + received[0])


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@app.command("devices")
def devices_cmd(
    port: Annotated[
        list[str] | None,
        typer.Option(
            "--port", help="Also probe this path (e.g. an emulator's pty).", metavar="PATH"
        ),
    ] = None,
    timeout: Annotated[
        float,
        typer.Option(
            "--timeout",
            help="Seconds to wait for the first byte of a reply.",
            callback=number(gt=0, le=60, unit="s"),
        ),
    ] = 0.5,
) -> None:
    """List the serial ports and what answers on each (Hokuyo SCIP 2.0, MicroStrain)."""
    from rich.table import Table

    from freewalk.sensors.probe import probe_all

    found = probe_all(port or [], timeout_s=timeout)
    table = Table(title="serial ports", title_justify="left")
    for col in ("port", "description", "answers"):
        table.add_column(col)
    for p in found:
        table.add_row(p.port, p.description, p.answer)
    if not found:
        console.print("no serial ports found (give --port PATH to probe one)")
        return
    console.print(table)


@app.command("emulate")
def emulate_cmd(
    device: Annotated[
        str,
        typer.Argument(
            help="The device to emulate: hokuyo | microstrain.",
            metavar="DEVICE",
            callback=choice("hokuyo", "microstrain"),
        ),
    ],
    room: Annotated[
        str,
        typer.Option(
            "--room", help="Room the emulated Hokuyo scans.", metavar="ROOM", callback=room_text
        ),
    ] = "hive",
    rate: Annotated[
        float | None,
        typer.Option(
            "--rate",
            help="Hokuyo scans/s (40) or MicroStrain packets/s until the driver sets "
            "its own (1000).",
            callback=number(gt=0, le=1000, unit="Hz"),
        ),
    ] = None,
    baud: Annotated[
        int,
        typer.Option(
            "--baud", help="The device's baud rate.", callback=number(ge=300, le=4_000_000)
        ),
    ] = 115200,
    link: Annotated[
        Path | None,
        typer.Option("--link", help="Also make this symlink to the pty (a stable path)."),
    ] = None,
    seed: Annotated[
        int,
        typer.Option("--seed", help="Seed of the faults and motion.", callback=number(ge=0)),
    ] = 0,
    checksum_errors: Annotated[
        float, typer.Option("--checksum-errors", help="Per-packet rate.", callback=RATE)
    ] = 0.0,
    truncations: Annotated[
        float, typer.Option("--truncations", help="Per-packet rate.", callback=RATE)
    ] = 0.0,
    garbage: Annotated[
        float, typer.Option("--garbage", help="Per-packet rate.", callback=RATE)
    ] = 0.0,
    walker: Annotated[
        str,
        typer.Option(
            "--walker",
            help="MicroStrain motion: simple (our stance/swing walk) or sim "
            "(freewalk.sim.gait's walking person).",
            metavar="simple|sim",
            callback=choice("simple", "sim"),
        ),
    ] = "simple",
    force: Annotated[
        bool, typer.Option("--force", help="Replace an existing file or link at --link.")
    ] = False,
) -> None:
    """Serve an emulated Hokuyo or MicroStrain on a pseudo-terminal until Ctrl-C."""
    from freewalk.sensors.emulators.pty_device import Faults, PtyDevice

    if link is not None and (link.exists() or link.is_symlink()) and not force:
        raise InputError(
            "exists already; the emulator's link would replace it and delete it on exit "
            "(give a new --link path, or --force)",
            path=link,
        )

    faults = Faults(checksum_errors, truncations, garbage, seed)
    em: PtyDevice
    if device == "hokuyo":
        from freewalk.sensors.emulators.hokuyo_emulator import HokuyoEmulator

        em = HokuyoEmulator(
            room=room, baudrate=baud, link=link, faults=faults, seed=seed, rate_hz=rate or 40.0
        )
    elif device == "microstrain":
        from freewalk.sensors.emulators.microstrain_emulator import MicrostrainEmulator

        em = MicrostrainEmulator(baudrate=baud, link=link, faults=faults, seed=seed, walker=walker)
        if rate:
            em.decimation = max(1, round(1000.0 / rate))
    else:
        raise ConfigError(f"unknown device '{device}': choose hokuyo or microstrain")
    typer.echo(em.path, nl=True)
    console.print(
        f"[dim]emulating a {device} on {em.path} ({baud} baud); Ctrl-C to stop[/dim]",
        highlight=False,
    )
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda signum, frame: stop.set())
    try:
        while not stop.is_set():
            em.step(em.tick_s)
    except KeyboardInterrupt:
        pass
    finally:
        em.unplug()
