"""The live-device source: non-blocking polls, a device that is unplugged mid-session."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from freewalk.apps.live import DeviceSource
from freewalk.errors import DeviceError
from freewalk.logs.rooms import load_room
from freewalk.logs.rosbag import iter_bag
from freewalk.redirect.registry import make_controller
from freewalk.runtime.session import Session, SessionConfig
from freewalk.runtime.simsource import ClosedLoopSource

pytestmark = pytest.mark.slow  # long: the suite starts it first (tests/conftest.py)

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


def _live(tmp_path: Path, minutes: float, head_isense: bool = False) -> tuple[Path, Any]:
    """`freewalk live` against the Hokuyo and MicroStrain emulators on ptys."""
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
        args = ["live", "--laser", hok.path, "--foot-imu", ms.path]
        if head_isense:
            args += ["--head-imu", "isense"]
        args += ["--map", str(tmp_path / "map.json"), "--room", "hive", "--start", "10,7,0"]
        args += ["--minutes", str(minutes), "--out", str(out)]
        result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return out, json.loads((out / "summary.json").read_text())


def test_live_session_on_the_device_emulators_replays(tmp_path: Path) -> None:
    """A short live run on the emulators is a first-class run: its own clock, the room and
    the wall distances in its summary, and a replay that reproduces it; the virtual walk
    follows the emulated walk (a forward walk on a 10 m circle, 1.27 m/s)."""
    from freewalk.apps.replay import replay

    out, summary = _live(tmp_path, 0.12)
    assert summary["frames"] >= 300
    assert summary["room"] == "hive" and summary["min_wall_distance_m"] is not None
    assert summary["limit_violations"] == 0
    items = list(iter_bag(out / "session"))
    assert {"/scan", "/imu/foot", "/freewalk/session"} <= {t for t, _, _ in items}
    # time from the run's own start, not the host clock (the first frame comes once the
    # localiser and the recorder have started: within seconds of the start)
    virtual = np.loadtxt(out / "trajectory_virtual.tum")
    assert 0.0 <= virtual[0, 0] < 20.0 and virtual[-1, 0] - virtual[0, 0] < 60.0
    # the virtual walk goes the way the emulated person walks: forward (+x at the start),
    # as far as the walk the emulator delivered (its device clock: a starved emulator on a
    # loaded machine delivers less than the wall time)
    d = virtual[-1, 1:3] - virtual[0, 1:3]
    foot_t_s = [m.t_s for t, _, m in items if t == "/imu/foot"]
    delivered_s = min(foot_t_s[-1], virtual[-1, 0]) - foot_t_s[0]
    walked_s = delivered_s - 1.5  # the first strides start from rest
    assert np.hypot(*d) == pytest.approx(1.27 * walked_s, rel=0.35)
    assert d[0] > 0.8 * np.hypot(*d)
    # and it replays over the same run time (not to the host clock's 1.8e9 s), walking
    # the same walk (live, late events reach later frames: not bit-identical)
    rs = replay(out)
    assert rs["duration_s"] == pytest.approx(summary["duration_s"], abs=0.1)
    again = np.loadtxt(out / "replay" / "trajectory_virtual.tum")
    d2 = again[-1, 1:3] - again[0, 1:3]
    assert np.hypot(*(d2 - d)) < 0.25 * np.hypot(*d)


@pytest.fixture(scope="module")
def isense_stub(tmp_path_factory: pytest.TempPathFactory) -> str:
    """The stand-in libisense.so of tests/sensors (InterSense's layout; a head turning)."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    assert gcc is not None, "a C compiler is needed to build the isense stand-in"
    src = Path(__file__).parents[1] / "sensors" / "isense_stub.c"
    lib = tmp_path_factory.mktemp("isense") / "libisense.so"
    subprocess.run([gcc, "-shared", "-fPIC", "-O1", "-o", str(lib), str(src), "-lm"], check=True)
    return str(lib)


def test_live_with_an_orientation_only_head_loses_no_sample(
    tmp_path: Path, isense_stub: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The InterSense binding's samples (orientation only: NaN rate and acceleration) all
    reach the head; its yaw rate is derived from the orientation."""
    monkeypatch.setenv("FREEWALK_ISENSE_LIB", isense_stub)
    _, summary = _live(tmp_path, 0.06, head_isense=True)
    samples, faults = summary["samples"], summary["faults"]
    assert samples.get("head", 0) > 30  # polled once a frame (fewer on a loaded machine)
    assert samples["head_dropped_by_locomotion"] == 0
    assert "head_corrupt" not in faults and "head_out_of_order" not in faults, faults
    # (the stand-in's clock advances 10 ms per read, slower than the frames poll it, so
    # the health check may call the head late -- an outage of the stand-in, not a loss)
    # the stand-in's head turns steadily: the controller saw a yaw rate from it
    assert summary["controller_yaw_rate_deg_s_p99"] > 5.0
