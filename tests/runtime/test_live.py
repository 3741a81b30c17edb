"""The live-device source: non-blocking polls, a device that is unplugged mid-session."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from freewalk.apps.live import DeviceSource
from freewalk.errors import DeviceError
from freewalk.logs.rooms import load_room
from freewalk.logs.rosbag import iter_bag
from freewalk.redirect.registry import make_controller
from freewalk.runtime.session import Session, SessionConfig
from freewalk.runtime.simsource import ClosedLoopSource

PLAN = load_room("square-10")
START = (5.0, 5.0, 0.0)


class _FakeDriver:
    """Hands out pre-made messages as a serial driver would, then 'unplugs' at unplug_s."""

    def __init__(self, messages: list, unplug_s: float | None = None, polled: bool = False):
        self.messages = messages
        self.unplug_s = unplug_s
        self.clock = 0.0
        self.closed = False
        if polled:  # the InterSense style: read() one sample at a time
            self.read = self._read_one

    def _due(self) -> list:
        if self.unplug_s is not None and self.clock >= self.unplug_s:
            raise DeviceError("no answer from the device (unplugged?)")
        out = [m for m in self.messages if m.t_s <= self.clock + 0.05]  # up to 50 ms early
        self.messages = self.messages[len(out) :]
        return out

    def poll(self, timeout_s: float = 0.0) -> list:
        return self._due()

    def _read_one(self) -> object:
        due = self._due()
        if due[1:]:
            self.messages = due[1:] + self.messages
        return due[0] if due else None

    def close(self) -> None:
        self.closed = True


def test_device_source_drives_the_session_and_survives_an_unplug() -> None:
    # Record what a simulated person's devices would send, then serve it "live".
    sim = ClosedLoopSource(PLAN, START, 6.0, seed=8)
    sim._cmd = (0.8, 0.1)  # walk a gentle curve (no closed loop needed here)
    events = []
    for k in range(6 * 60 + 1):
        events.extend(sim.poll(k / 60.0))
    by = {s: [m for st, m in events if st == s] for s in ("foot", "head", "laser")}
    drivers = {
        "foot": _FakeDriver(by["foot"]),
        "head": _FakeDriver(by["head"], polled=True),
        "laser": _FakeDriver(by["laser"], unplug_s=3.0),
    }
    source = DeviceSource(drivers)

    class _Clock:
        def on_events(self, events: object) -> None:
            pass

        def on_frame(self, pose: object) -> None:
            for d in drivers.values():
                d.clock = pose.t_s + 1.0 / 60.0  # type: ignore[attr-defined]

        def close(self) -> None:
            pass

    session = Session(
        make_controller("potential-field"), config=SessionConfig(start_pose=START), sinks=[_Clock()]
    )
    poses = session.run(source, 6.0)
    session.close()
    assert len(poses) == 6 * 60 + 1
    assert "laser" in source.lost and drivers["laser"].closed
    assert session.faults["laser_outage"] == 1
    assert not poses[-1].steering_ok and poses[-1].walking_enabled
    moved = np.hypot(*(poses[-1].position_m[:2] - poses[0].position_m[:2]))
    assert moved > 1.0  # the foot and head kept coming
    t = [m.t_s for st, m in events if st == "laser"]
    assert t == sorted(t)


def test_live_session_on_the_device_emulators(tmp_path: Path) -> None:
    """`freewalk live` against the Hokuyo and MicroStrain emulators on ptys (3 s)."""
    from typer.testing import CliRunner

    from freewalk.cli import app
    from freewalk.logs.mapfile import write_map
    from freewalk.mapping.linemap import LineMap
    from freewalk.sensors.emulators.hokuyo_emulator import HokuyoEmulator
    from freewalk.sensors.emulators.microstrain_emulator import MicrostrainEmulator
    from freewalk.world.floorplan import polygon_edges

    hive = load_room("hive")
    write_map(tmp_path / "map.json", LineMap(segments=polygon_edges(hive.walls)))
    out = tmp_path / "run"
    with HokuyoEmulator() as hok, MicrostrainEmulator() as ms:
        result = CliRunner().invoke(
            app,
            [
                "live",
                "--laser",
                hok.path,
                "--foot-imu",
                ms.path,
                "--map",
                str(tmp_path / "map.json"),
                "--start",
                "10,7,0",
                "--minutes",
                "0.05",
                "--out",
                str(out),
            ],
        )
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] >= 100
    assert (out / "trajectory_virtual.tum").is_file()
    topics = {t for t, _, _ in iter_bag(out / "session")}
    assert {"/scan", "/imu/foot", "/freewalk/session"} <= topics
