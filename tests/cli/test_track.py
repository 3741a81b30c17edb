"""``freewalk track``: smoke on real recordings, outputs, and one-line errors with exit 2."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from freewalk.cli import app, main
from freewalk.logs.tum import read_tum_2d


def test_track_xio_loop_writes_tum_and_plot(shared_data: Path, tmp_path: Path) -> None:
    tum, png = tmp_path / "t.tum", tmp_path / "t.png"
    res = CliRunner().invoke(
        app,
        [
            "track",
            str(shared_data / "imu/xio-gait-tracking/short_walk.csv.gz"),
            "--loop",
            "--trajectory",
            str(tum),
            "--plot",
            str(png),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "loop_closure_pct" in res.output and "strides" in res.output
    traj = read_tum_2d(tum, frame="odom")
    assert len(traj) > 10 and traj.poses[0, :2].tolist() == [0.0, 0.0]
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_track_sensorconnect_reports_footprint_error(shared_data: Path) -> None:
    path = shared_data / "imu/gait-driven/SensorConnectData_31.csv.gz"
    res = CliRunner().invoke(app, ["track", str(path), "--format", "sensorconnect"])
    assert res.exit_code == 0, res.output
    assert "footprint_error_pct" in res.output and "strides_truth" in res.output


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["--format", "nope"], "'--format': 'nope'"),
        (["--detector", "nope"], "'--detector': 'nope'"),
        (["--estimator", "nope"], "'--estimator': 'nope'"),
        ([], "unknown IMU file format"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], text: str
) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(SystemExit) as info:
        main(["track", str(bad), *args])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("freewalk: error:") and text in err[0]


def test_missing_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["track", str(tmp_path / "none.csv")])
    assert info.value.code == 2
    assert "no such file" in capsys.readouterr().err


def test_track_reads_a_ros2_bag(tmp_path: Path) -> None:
    """A simulated walk written to an MCAP bag by BagWriter, tracked through --format rosbag."""
    pytest.importorskip("rosbags")
    from freewalk.logs.rosbag import BagWriter
    from freewalk.sim.imu_walks import simulate_walk

    walk = simulate_walk("straight", seed=3)
    bag = tmp_path / "walk"
    with BagWriter(bag) as w:
        for s in walk.foot:
            w.write_imu("/foot/imu", s)
    res = CliRunner().invoke(
        app, ["track", str(bag), "--format", "rosbag", "--imu-topic", "/foot/imu"]
    )
    assert res.exit_code == 0, res.output
    found = re.search(r"\bstrides\W+(\d+)", res.output)
    assert found is not None and int(found.group(1)) == len(walk.steps)


def test_track_pyshoe_walk_reports_the_mocap_error(shared_data: Path) -> None:
    path = shared_data / "imu/pyshoe-vicon/2017-11-22-11-52-02.mat"
    for est in ("eskf", "strapdown"):
        res = CliRunner().invoke(app, ["track", str(path), "--estimator", est])
        assert res.exit_code == 0, res.output
        assert "truth_error_armse_2d_m" in res.output and "authors_best_armse_2d_m" in res.output
        m = re.search(r"truth_error_armse_2d_m\W+([0-9.]+)", res.output)
        assert m is not None and float(m.group(1)) < 0.3  # a 16 m walk: not a wrong trajectory


def test_standing_only_walk_says_so(tmp_path: Path) -> None:
    import numpy as np
    import scipy.io

    n = 2000
    rng = np.random.default_rng(0)
    imu = np.tile([0.0, 0.0, -9.81, 0.0, 0.0, 0.0], (n, 1)) + rng.normal(0, 1e-3, (n, 6))
    p = tmp_path / "still.mat"
    scipy.io.savemat(p, {"imu": imu, "ts": (np.arange(n) * 0.005)[None], "gt": np.zeros((n, 3))})
    res = CliRunner().invoke(app, ["track", str(p)])
    assert res.exit_code == 0, res.output
    assert "no stride detected" in res.output
    m = re.search(r"truth_error_mean_m\W+([0-9.e-]+)", res.output)
    assert m is not None and float(m.group(1)) < 0.05


def test_rate_change_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    head = "Time," + ",".join(f"d:scaled{q}{a}" for q in ("Accel", "Gyro") for a in "XYZ")
    rows = [f"{i * 0.005:.4f},0,0,-1,0,0,0" for i in range(300)]
    rows += [f"{1.5 + i * 0.02:.4f},0,0,-1,0,0,0" for i in range(300)]
    bad = tmp_path / "rate.csv"
    bad.write_text("\n".join([head, *rows]) + "\n")
    with pytest.raises(SystemExit) as info:
        main(["track", str(bad)])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sample rate changes" in err[0]
