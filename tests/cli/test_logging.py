"""-v reports each stage of map, track, simulate and demo; quiet without it; no Panda3D noise."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"


def freewalk(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", "from freewalk.cli import main; main()", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "COLUMNS": "200"},
    )


CASES = {
    "map": (
        ["map", "sim:square-10", "--length", "5", "--out", "m.json"],
        [
            "read sim:square-10: scans",
            "graph SLAM: poses",
            "against the truth: position_error_rms_m",
        ],
    ),
    "simulate": (
        ["simulate", "--room", "square-10", "--controller", "s2c", "--length-m", "30"],
        ["room and controller: room square-10", "1 random path(s): virtual m"],
    ),
}


@pytest.mark.parametrize("command", sorted(CASES))
def test_verbose_reports_every_stage(command: str, tmp_path: Path) -> None:
    args, stages = CASES[command]
    res = freewalk("-v", *args, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    info = [line for line in res.stderr.splitlines() if line.startswith("INFO")]
    for name in stages:
        assert any(name in line for line in info), (name, res.stderr)
    assert "DEBUG" not in res.stderr


def test_quiet_by_default_and_detail_at_vv(tmp_path: Path) -> None:
    args = CASES["simulate"][0]
    quiet = freewalk(*args, cwd=tmp_path)
    assert quiet.returncode == 0 and quiet.stderr.strip() == "", quiet.stderr
    detail = freewalk("-vv", *args, cwd=tmp_path)
    assert detail.returncode == 0, detail.stderr
    assert "DEBUG    path 1 (seed 0): virtual" in detail.stderr  # the per-step detail


def test_verbose_track_reports_file_rejections_and_truth(tmp_path: Path) -> None:
    if not SHARED.is_dir():
        pytest.skip("../shared/data is not beside the repository")
    f = SHARED / "imu/gait-driven/SensorConnectData_31.csv.gz"
    res = freewalk("-v", "track", str(f), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    for name in ("format sensorconnect, samples 8549", "rejected or repaired none"):
        assert name in res.stderr.replace("\n         ", " "), res.stderr
    assert "stance detector): strides" in res.stderr
    assert "against the 34 measured footprints" in res.stderr


@pytest.mark.slow
def test_demo_stages_and_a_quiet_view(tmp_path: Path) -> None:
    """demo -v reports its stages; view keeps Panda3D's chatter out unless -vv."""
    made = freewalk(
        "-v", "demo", "--minutes", "0.05", "--mapping-m", "20", "--out", "run", cwd=tmp_path
    )
    assert made.returncode == 0, made.stderr
    info = [line for line in made.stderr.splitlines() if line.startswith("INFO")]
    for name in ("mapping walk in court: loop m 20", "session: potential-field", "write run"):
        assert any(name in line for line in info), (name, made.stderr)
    pytest.importorskip("panda3d")
    res = freewalk("view", "run", "--screenshot", "v.png", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "Known pipe types" not in res.stdout + res.stderr
    assert res.stderr.strip() == "", res.stderr
    loud = freewalk("-vv", "view", "run", "--screenshot", "v2.png", cwd=tmp_path)
    assert "Known pipe types" in loud.stdout + loud.stderr
