"""The examples of every command: shown at the end of its ``--help``, run by the tests.

One registry, :data:`EXAMPLES`, maps each command to its examples, in the order a
newcomer would run them (the ``localize`` example reads the map the ``map``
example wrote; ``replay``, ``stream`` and ``view`` read the ``demo`` run folder).
``tests/cli/test_examples.py`` runs every one of them, in this order, in one
scratch folder (``../shared/data`` resolved to the real data, ``/tmp/`` to the
scratch folder, fixed ports to free ones), and checks that each also appears in
the README or the docs, word for word.

A command added to the CLI needs at least one example here (the test fails
otherwise); give examples that finish in seconds on small real or simulated
inputs.  ``needs`` says what else an example needs: ``"devices"`` runs it with
the Hokuyo and MicroStrain emulators standing in for ``/dev/ttyACM0`` and
``/dev/ttyUSB0``; ``"ctrl-c"`` marks one that runs until interrupted (the test
stops it once it is up).
"""

from __future__ import annotations

from dataclasses import dataclass

from rich.markup import escape


@dataclass(frozen=True)
class Example:
    """One command line as a user types it, and what it does."""

    command: str
    what: str
    needs: str | None = None  # None | "devices" | "ctrl-c"


EXAMPLES: dict[str, tuple[Example, ...]] = {
    "map": (
        Example(
            "freewalk map sim:court --length 30 --out court.json --plot court.pdf",
            "Map the court from a simulated 30 m walk; write the map and a PDF figure.",
        ),
        Example(
            "freewalk map ../shared/data/rosbag/scan_tools-demo.bag --out bag.json --plot bag.png",
            "Map a real laser recording (a ROS bag; CARMEN logs work the same way).",
        ),
    ),
    "localize": (
        Example(
            "freewalk localize sim:court --map court.json --length 30 --trajectory loc.tum "
            "--plot loc.svg",
            "Locate every scan of another simulated walk in that map.",
        ),
    ),
    "evaluate": (
        Example(
            "freewalk evaluate csail.tum --relations "
            "../shared/data/slam-benchmark/mit-csail.relations "
            "--bag ../shared/data/slam-benchmark/mit-csail.bag",
            "Score a trajectory of the MIT CSAIL log on the benchmark's relations "
            "(the bag gives the laser's mounting).",
        ),
    ),
    "track": (
        Example(
            "freewalk track ../shared/data/imu/gait-driven/SensorConnectData_31.csv.gz "
            "--plot walk.png",
            "Dead-reckon a foot-IMU walk and score it against its measured footprints.",
        ),
    ),
    "simulate": (
        Example(
            "freewalk simulate --room square-10 --controller potential-field "
            "--limits imperceptible --length-m 200 --plot square.pdf",
            "The dissertation's potential field in a 10 x 10 m room; a PDF of the paths.",
        ),
        Example(
            "freewalk simulate --room court --controller s2c --paths 3 --length-m 100 "
            "--json s2c.json",
            "Three seeded 100 m paths under steer-to-centre: per-path means, 95 % intervals.",
        ),
    ),
    "demo": (
        Example(
            "freewalk demo --room court --minutes 0.5 --out runs/court",
            "The whole system in simulation: map the court, walk 30 s, write the run folder.",
        ),
    ),
    "replay": (
        Example(
            "freewalk replay runs/court",
            "Rerun the recorded session through the same loop; the outputs must be identical.",
        ),
    ),
    "stream": (
        Example(
            "freewalk stream runs/court --fast --websocket 127.0.0.1:8765 --out runs/court-stream",
            "Serve the run's poses over WebSocket (drop --fast to hold to the wall clock).",
        ),
    ),
    "view": (
        Example(
            "freewalk view runs/court --screenshot court.jpg --time 20",
            "The first-person view at t = 20 s, rendered offscreen to a JPEG.",
        ),
    ),
    "live": (
        Example(
            "freewalk live --map court.json --laser /dev/ttyACM0 --foot-imu /dev/ttyUSB0 "
            "--minutes 0.1 --out runs/live",
            "A 6 s session on the real laser and foot IMU (or their emulators).",
            needs="devices",
        ),
    ),
    "record": (
        Example(
            "freewalk record --laser /dev/ttyACM0 --foot-imu /dev/ttyUSB0 --duration 3 "
            "--out runs/rec",
            "Record 3 s of the laser and the foot IMU into a ROS 2 bag.",
            needs="devices",
        ),
    ),
    "devices": (
        Example(
            "freewalk devices --port /dev/ttyACM0",
            "List the serial ports (and this one) and what answers on each.",
            needs="devices",
        ),
    ),
    "sweep": (
        Example(
            "freewalk sweep benchmarks/sweeps/smoke.toml --out sweeps/smoke --workers 1",
            "The smallest sweep: two controllers, one room, two 30 m paths, into a Parquet table.",
        ),
    ),
    "emulate": (
        Example(
            "freewalk emulate hokuyo --link /tmp/ttyHOKUYO",
            "A protocol-exact Hokuyo on a pseudo-terminal, linked at a stable path.",
            needs="ctrl-c",
        ),
    ),
}


def examples_of(command: str) -> tuple[Example, ...]:
    """The examples of one command (empty when it has none)."""
    return EXAMPLES.get(command, ())


def epilog(command: str) -> str | None:
    """The ``Examples`` section at the end of a command's help (rich markup, escaped)."""
    examples = examples_of(command)
    if not examples:
        return None
    lines = ["[bold]Examples[/bold]"]
    for ex in examples:
        lines.append(f"[dim]# {escape(ex.what)}[/dim]\n{escape(ex.command)}")
    return "\n\n".join(lines)
