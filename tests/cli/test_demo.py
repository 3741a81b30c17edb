"""CLI smoke tests: demo, replay, view, stream; bad input exits 2 with one line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from freewalk.cli import app
from freewalk.logs.mapfile import read_map
from freewalk.logs.rosbag import iter_bag
from freewalk.logs.tum import read_tum

pytestmark = pytest.mark.slow  # long: the suite starts it first (tests/conftest.py)

runner = CliRunner()
SUMMARY_KEYS = (
    "virtual_distance_m",
    "real_distance_m",
    "resets",
    "min_wall_distance_m",
    "injected_rotation_deg",
    "frame_ms_p50",
    "frame_ms_p99",
    "faults",
)


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("cli") / "run"
    result = runner.invoke(
        app,
        [
            "demo",
            "--room",
            "square-8",
            "--minutes",
            "0.3",
            "--mapping-m",
            "20",
            "--seed",
            "2",
            "--out",
            str(out),
            "--fault",
            "laser-unplug@5+2",
        ],
    )
    assert result.exit_code == 0, result.output
    return out, result.output


def test_demo_writes_every_run_file(demo_run: tuple[Path, str]) -> None:
    out, output = demo_run
    for name in (
        "session/metadata.yaml",
        "map.json",
        "trajectory_real.tum",
        "trajectory_virtual.tum",
        "trajectory_truth.tum",
        "paths.png",
        "summary.json",
        "virtual_poses.jsonl",
    ):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    for key in SUMMARY_KEYS:
        assert key in summary, key
    assert summary["faults"]["laser_outage"] == 1
    assert summary["frames"] == int(0.3 * 60 * 60) + 1
    t, xyz, _ = read_tum(out / "trajectory_virtual.tum")
    assert len(t) == summary["frames"] and xyz.shape == (len(t), 3)
    assert len(read_map(out / "map.json")) > 0
    topics = {topic for topic, _, _ in iter_bag(out / "session")}
    assert {"/scan", "/imu/foot", "/imu/head", "/tf", "/freewalk/session"} <= topics
    assert (out / "paths.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "virtual_distance_m" in output and "min_wall_distance_m" in output


def test_replay_command_reports_identical(demo_run: tuple[Path, str]) -> None:
    out, _ = demo_run
    result = runner.invoke(app, ["replay", str(out)])
    assert result.exit_code == 0, result.output
    assert "identical" in result.output and "NO" not in result.output


def test_view_command_screenshot(demo_run: tuple[Path, str], tmp_path: Path) -> None:
    out, _ = demo_run
    shot = tmp_path / "view.png"
    result = runner.invoke(app, ["view", str(out), "--screenshot", str(shot), "--size", "320x240"])
    assert result.exit_code == 0, result.output
    assert shot.read_bytes()[:4] == b"\x89PNG"


def test_stream_command_replays_to_a_websocket(demo_run: tuple[Path, str], tmp_path: Path) -> None:
    out, _ = demo_run
    result = runner.invoke(
        app,
        [
            "stream",
            str(out),
            "--websocket",
            "127.0.0.1:0",
            "--osc",
            "127.0.0.1:9",
            "--fast",
            "--out",
            str(tmp_path / "s"),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "osc_sent" in result.output or "osc_dropped" in result.output


@pytest.mark.parametrize(
    "args",
    [
        ["demo", "--room", "no-such-room"],
        ["demo", "--controller", "nope", "--minutes", "0.1"],
        ["demo", "--fault", "laser@1"],
        ["demo", "--walking", "hop", "--minutes", "0.1"],
        ["replay", "/nonexistent/run"],
    ],
)
def test_bad_input_exits_2_with_one_line(args: list[str], tmp_path: Path) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            "from freewalk.cli import main; main()",
            *args,
            *(["--out", str(tmp_path / "x")] if args[0] == "demo" else []),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("freewalk: error:"), proc.stderr


def test_demo_with_pose_stream_and_live_page_keeps_both_counts(tmp_path: Path) -> None:
    """The pose stream, the live page and the recorder each report under their own key."""
    out = tmp_path / "run"
    result = runner.invoke(
        app,
        [
            "demo",
            "--room",
            "square-8",
            "--minutes",
            "0.05",
            "--mapping-m",
            "10",
            "--out",
            str(out),
            "--websocket",
            "127.0.0.1:0",
            "--web",
            "127.0.0.1:0",
        ],
    )
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    frames = summary["frames"]
    assert summary["stream"]["websocket_connections"] == 0  # no client: nothing to send
    assert "websocket_sent" in summary["stream"] and "web_updates_queued" not in summary["stream"]
    assert 0 < summary["web"]["web_updates_queued"] <= frames
    assert "websocket_sent" not in summary["web"]
    assert summary["recorder"] == {"recorder_lost": 0}


def test_walking_option_picks_the_literal_chv_mapping(
    demo_run: tuple[Path, str], tmp_path: Path
) -> None:
    """--walking chv: the literal Ch. V body (still between swings), recorded in the run's
    spec and summary; the default run walks the continuous body."""
    out = tmp_path / "chv"
    args = ["demo", "--room", "square-8", "--minutes", "0.3", "--mapping-m", "20"]
    result = runner.invoke(app, [*args, "--seed", "2", "--walking", "chv", "--out", str(out)])
    assert result.exit_code == 0, result.output
    chv = json.loads((out / "summary.json").read_text())
    stride = json.loads((demo_run[0] / "summary.json").read_text())
    assert json.loads((out / "session.json").read_text())["walking"] == "chv"
    assert (chv["walking"], stride["walking"]) == ("chv", "stride")
    # the literal mapping stands still most of the time the person walks
    assert chv["walking_frames_without_virtual_motion"] > 0.4
    assert stride["walking_frames_without_virtual_motion"] < 0.1
