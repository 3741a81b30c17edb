"""Interrupted and killed runs: Ctrl-C and SIGTERM end cleanly with the run written;
SIGKILL of the whole process group leaves a bag that rosbags reads as it is.

The commands run as real processes in their own process group, and the signal goes to
the group (what a terminal's Ctrl-C does), so the bag writer's child process gets it too.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rosbags")

pytestmark = pytest.mark.slow  # long: the suite starts it first (tests/conftest.py)

CLI = [sys.executable, "-c", "from freewalk.cli import main; main()"]
DEMO = ["demo", "--room", "square-10", "--minutes", "5", "--mapping-m", "15"]


def _closed_files(bag: Path) -> list[Path]:
    return sorted(bag.glob(f"{bag.name}_*.mcap"))


def _wait_for_files(proc: subprocess.Popen[str], bag: Path, n: int, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and len(_closed_files(bag)) < n:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    assert len(_closed_files(bag)) >= n, "the run did not get far enough in time"


def _rosbags_messages(bag: Path) -> list[tuple[str, int]]:
    """(topic, log time ns) of every message, read by rosbags itself (no repair)."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        return [(c.topic, t) for c, t, _ in reader.messages()]


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_demo_writes_the_run_so_far(tmp_path: Path, sig: int, code: int) -> None:
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [*CLI, *DEMO, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        _wait_for_files(proc, out / "session", 2, timeout_s=90)
        os.killpg(proc.pid, sig)  # the whole group, as a terminal's Ctrl-C
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == code, err
    assert "Traceback" not in err and err.strip().startswith("freewalk: interrupted"), err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["frames"] > 60
    for name in ("trajectory_virtual.tum", "trajectory_real.tum", "virtual_poses.jsonl"):
        assert (out / name).stat().st_size > 0
    n_tum = sum(1 for line in (out / "trajectory_virtual.tum").open() if not line.startswith("#"))
    assert n_tum == summary["frames"]
    # the bag was closed by its writer: every message in it, no file left open
    assert not (out / "session" / "session.mcap").exists()
    topics = {t for t, _ in _rosbags_messages(out / "session")}
    assert {"/scan", "/imu/foot", "/imu/head", "/freewalk/virtual_pose"} <= topics
    if sig == signal.SIGINT:  # the interrupted run replays bit for bit, as far as it went
        from freewalk.apps.replay import replay

        assert all(replay(out)["identical"].values())


def test_sigkilled_demo_leaves_a_bag_rosbags_reads(tmp_path: Path) -> None:
    """SIGKILL of the group: no clean close anywhere; the closed files of the split bag
    are complete, and the newest was closed within about a second of the kill."""
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [*CLI, *DEMO, "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        _wait_for_files(proc, out / "session", 3, timeout_s=90)  # type: ignore[arg-type]
        time.sleep(0.5)
        t_kill = time.time()
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    bag = out / "session"
    msgs = _rosbags_messages(bag)  # rosbags reads the killed bag as it is
    assert sum(1 for t, _ in msgs if t == "/scan") > 20
    newest = max(f.stat().st_mtime for f in _closed_files(bag))
    # lost: what came after the newest closed file; 1 s split interval + scheduling slack
    assert t_kill - newest < 1.0 + 0.75, t_kill - newest
    from freewalk.logs.rosbag import read_bag_scans

    assert read_bag_scans(bag, "/scan").meta["reader"] == "rosbags"


def test_sigkilled_record_keeps_all_but_the_last_second(tmp_path: Path) -> None:
    from freewalk.sensors.emulators.microstrain_emulator import MicrostrainEmulator

    out = tmp_path / "rec"
    with MicrostrainEmulator() as ms:
        proc = subprocess.Popen(
            [*CLI, "record", "--foot-imu", ms.path, "--out", str(out)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        try:
            _wait_for_files(proc, out, 3, timeout_s=60)
            time.sleep(0.5)
            t_kill = time.time()
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        finally:
            if proc.poll() is None:
                proc.kill()
    msgs = _rosbags_messages(out)
    imu_ns = [t for topic, t in msgs if topic == "/imu/foot"]
    assert len(imu_ns) > 1000
    # log times are the host receive times: the newest kept is at most ~1 s before the kill
    lost_s = t_kill - max(imu_ns) / 1e9
    assert 0.0 <= lost_s < 1.0 + 0.75, lost_s


def test_interrupted_simulate_reports_the_paths_walked() -> None:
    from freewalk.apps.simulate import SimulateRequest, simulate

    def progress(done: int, total: int) -> None:
        if done == 2:
            raise KeyboardInterrupt

    rep = simulate(SimulateRequest("square-10", "none", paths=5, length_m=20.0), progress).report
    assert rep["interrupted"] is True and len(rep["runs"]) == 2
    assert (
        simulate(SimulateRequest("square-10", "none", paths=1, length_m=20.0)).report["interrupted"]
        is False
    )


class _InterruptAt:
    """A session sink that raises KeyboardInterrupt at one frame, as Ctrl-C would there."""

    def __init__(self, frame: int) -> None:
        self.frame = frame

    def on_events(self, events: object) -> None:
        pass

    def on_frame(self, pose: object) -> None:
        if getattr(pose, "frame", -1) == self.frame:
            raise KeyboardInterrupt

    def close(self) -> None:
        pass


def test_interrupted_replay_writes_what_it_replayed(tmp_path: Path) -> None:
    from freewalk.apps.demo import DemoConfig, run_demo
    from freewalk.apps.interrupt import Interrupted
    from freewalk.apps.replay import replay

    run = tmp_path / "run"
    run_demo(DemoConfig(room="square-10", minutes=0.1, mapping_length_m=15, seed=2), run)
    with pytest.raises(Interrupted, match="wrote the replay so far"):
        replay(run, sinks=[_InterruptAt(120)])
    summary = json.loads((run / "replay" / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["frames"] == 120
    with pytest.raises(Exception, match="not empty"):  # a second replay needs --force
        replay(run)
    assert replay(run, force=True)["interrupted"] is False
