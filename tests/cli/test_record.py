"""`freewalk record`, `devices` and `emulate` against the emulators on ptys."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from freewalk.apps.record import RecordConfig, record
from freewalk.cli import app, main
from freewalk.logs.rosbag import iter_bag, read_bag_imu, read_bag_scans
from freewalk.sensors.emulators.hokuyo_emulator import HokuyoEmulator
from freewalk.sensors.emulators.microstrain_emulator import MicrostrainEmulator

runner = CliRunner()
REPO = Path(__file__).resolve().parents[2]


def test_record_laser_and_foot_imu_for_two_seconds(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with HokuyoEmulator() as hok, MicrostrainEmulator() as ms:
        res = runner.invoke(
            app,
            [
                "record",
                "--laser",
                hok.path,
                "--foot-imu",
                ms.path,
                "--out",
                str(out),
                "--duration",
                "2",
            ],
        )
    assert res.exit_code == 0, res.output
    assert "stopped by" in res.output and "duration" in res.output
    scans = read_bag_scans(out, "/scan").scans
    foot = read_bag_imu(out, "/imu/foot").imu
    assert 50 <= len(scans) <= 90 and scans[0].n_beams == 1081 and scans[0].frame_id == "laser"
    assert 1200 <= len(foot) <= 2100 and foot.frame_id == "foot_imu"
    assert foot.mag_t is not None
    assert np.median(np.diff(foot.t_s)) == pytest.approx(1e-3, abs=5e-5)
    meta = [x for t, _, x in iter_bag(out) if t == "/freewalk/devices"]
    assert isinstance(meta[0], dict)
    devices = meta[0]["devices"]
    assert isinstance(devices, list) and len(devices) == 2


def test_unplug_closes_the_bag_with_everything_received(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with MicrostrainEmulator() as ms:
        threading.Timer(1.2, ms.unplug).start()
        result = record(RecordConfig(out=out, foot_imu=ms.path, duration_s=10.0))
    assert result.stopped_by.startswith("device lost")
    n = len(read_bag_imu(out).imu)
    assert n == result.counts["/imu/foot"] and n > 500
    assert read_bag_imu(out).meta["reader"] == "rosbags"  # closed properly: indexed MCAP


def test_record_head_isense_with_the_stub(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    gcc = shutil.which("gcc") or shutil.which("cc")
    assert gcc is not None
    lib = tmp_path / "libisense.so"
    subprocess.run(
        [
            gcc,
            "-shared",
            "-fPIC",
            "-o",
            str(lib),
            str(REPO / "tests" / "sensors" / "isense_stub.c"),
            "-lm",
        ],
        check=True,
        timeout=60,
    )
    monkeypatch.setenv("FREEWALK_ISENSE_LIB", str(lib))
    result = record(RecordConfig(out=tmp_path / "run", head_imu="isense", duration_s=0.5))
    head = read_bag_imu(tmp_path / "run", "/imu/head").imu
    assert len(head) == result.counts["/imu/head"] > 20
    assert head.quaternion is not None and head.frame_id == "head_imu"


def test_record_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for argv in (
        ["record", "--out", str(tmp_path / "a")],
        ["record", "--laser", str(tmp_path / "ttyNONE"), "--out", str(tmp_path / "b")],
    ):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("freewalk: error:") and len(err.splitlines()) == 1
    assert not (tmp_path / "b").exists()


def test_devices_says_what_answers(tmp_path: Path) -> None:
    with HokuyoEmulator() as hok, MicrostrainEmulator() as ms:
        res = runner.invoke(
            app,
            ["devices", "--port", hok.path, "--port", ms.path, "--port", str(tmp_path / "nothing")],
        )
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())
    assert "hokuyo: SOKUIKI" in text and "microstrain: 3DM-GX3-25" in text
    assert "cannot open" in text


def test_emulate_prints_the_pty_and_serves(tmp_path: Path) -> None:
    link = tmp_path / "ttyEMU"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "from freewalk.cli import main; main()",
            "emulate",
            "hokuyo",
            "--link",
            str(link),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == str(link)
        res = runner.invoke(app, ["devices", "--port", str(link)])
        assert "hokuyo" in res.output
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert proc.returncode == 0


def test_ctrl_c_closes_the_bag_cleanly(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with MicrostrainEmulator() as ms:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-c",
                "from freewalk.cli import main; main()",
                "record",
                "--foot-imu",
                ms.path,
                "--out",
                str(out),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 20
        while not (out / "run.mcap").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        stdout, _ = proc.communicate(timeout=20)
    assert proc.returncode == 130, stdout  # Ctrl-C: 128 + SIGINT, after a clean close
    assert "stop requested" in " ".join(stdout.split())
    log = read_bag_imu(out)
    assert log.meta["reader"] == "rosbags" and len(log.imu) > 300  # closed: indexed MCAP
