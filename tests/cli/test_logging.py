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
        ["map", "sim:square-10", "--length", "8", "--out", "m.json"],
        ["read sim:square-10: scans", "line SLAM: poses", "against the truth: position error"],
    ),
    "simulate": (
        ["simulate", "--room", "square-10", "--controller", "s2c", "--length-m", "30"],
        ["room and controller: room square-10", "1 random path(s): virtual m"],
    ),
    "demo": (
        ["demo", "--minutes", "0.05", "--mapping-m", "20", "--out", "run"],
        ["mapping walk in court: loop m 20", "session: potential-field", "write run: files"],
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(CASES))
def test_verbose_reports_every_stage(command: str, tmp_path: Path) -> None:
    args, stages = CASES[command]
    runs = {}
    for level in ("", "-v", "-vv"):
        folder = tmp_path / (level or "quiet")
        folder.mkdir()
        runs[level] = freewalk(*([level] if level else []), *args, cwd=folder)
        assert runs[level].returncode == 0, runs[level].stderr
    assert runs[""].stderr.strip() == ""  # quiet by default
    info = [line for line in runs["-v"].stderr.splitlines() if line.startswith("INFO")]
    for name in stages:
        assert any(name in line for line in info), (name, runs["-v"].stderr)
    assert "DEBUG" not in runs["-v"].stderr
    assert "DEBUG" in runs["-vv"].stderr  # the per-step detail


def test_verbose_track_reports_file_rejections_and_truth(tmp_path: Path) -> None:
    if not SHARED.is_dir():
        pytest.skip("../shared/data is not beside the repository")
    f = SHARED / "imu/gait-driven/SensorConnectData_31.csv.gz"
    res = freewalk("-v", "track", str(f), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    for name in ("format sensorconnect, samples 8549", "rejected or repaired none"):
        assert name in res.stderr.replace("\n         ", " "), res.stderr
    assert "foot pipeline (zupt stance detector): strides" in res.stderr
    assert "against the 34 measured footprints" in res.stderr


def test_view_keeps_panda3d_quiet(tmp_path: Path) -> None:
    pytest.importorskip("panda3d")
    run = tmp_path / "run"
    made = freewalk("demo", "--minutes", "0.05", "--mapping-m", "20", "--out", "run", cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    res = freewalk("view", str(run), "--screenshot", "v.png", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "Known pipe types" not in res.stdout + res.stderr
    assert res.stderr.strip() == "", res.stderr
    loud = freewalk("-vv", "view", str(run), "--screenshot", "v2.png", cwd=tmp_path)
    assert "Known pipe types" in loud.stdout + loud.stderr
