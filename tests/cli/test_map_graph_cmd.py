"""``freewalk map`` (graph SLAM, the default) on bags: odometry, the grid, bad input."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from freewalk.cli import main
from freewalk.geometry.quaternion import q_from_euler
from freewalk.logs.occupancy import read_map_server
from freewalk.logs.rooms import load_room
from freewalk.logs.tum import read_tum_2d
from freewalk.sim.carrier import simulate_walk

pytest.importorskip("rosbags")
pytest.importorskip("gtsam")

pytestmark = pytest.mark.slow  # long: the suite starts it first (tests/conftest.py)


def _ok(args: list[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(args)
    assert exc.value.code == 0


def _bag(tmp_path: Path, jump: bool = False, stamps: bool = True, scans: bool = True) -> Path:
    from freewalk.logs.rosbag import write_ros1_bag
    from freewalk.logs.rosbag_codec import OdomSample, TfSample

    log = simulate_walk(load_room("square-10-furnished"), "loop", 8.0, seed=2)
    assert log.ground_truth is not None
    items: list[tuple[str, object]] = [
        ("/tf_static", TfSample(0.0, "base_link", "laser", np.zeros(3), q_from_euler(0, 0, 0)))
    ]
    for k, (s, T) in enumerate(zip(log.scans, log.ground_truth.poses, strict=True)):
        x = T[0] + (3.0 if jump and k >= 100 else 0.0)
        odo = OdomSample(
            s.t_s, "odom", "base_link", np.array([x, T[1], 0.0]), q_from_euler(0, 0, T[2])
        )
        items.append(("/odom", odo))
        if scans:
            items.append(("/scan", s if stamps else replace(s, t_s=0.0)))
    return write_ros1_bag(tmp_path / "walk.bag", items)  # type: ignore[arg-type]


def test_bag_with_odometry_gives_map_grid_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = _bag(tmp_path)
    out = tmp_path / "m.json"
    main_args = ["map", str(bag), "--out", str(out), "--trajectory", str(tmp_path / "t.tum")]
    main_args += ["--grid", str(tmp_path / "g.yaml"), "--plot", str(tmp_path / "m.png")]
    _ok(main_args)
    text = capsys.readouterr().out
    assert "odometry" in text and "/odom, 0 jumps skipped" in text
    assert "point-to-line on" in text and "loop_closures" in text
    traj = read_tum_2d(tmp_path / "t.tum")
    assert len(traj) > 200 and traj.path_length_m() == pytest.approx(8.0, rel=0.15)
    img, meta = read_map_server(tmp_path / "g.yaml")
    assert img.size > 0 and meta["image"] == "g.pgm"
    assert (tmp_path / "m.png").stat().st_size > 10_000


def test_odometry_that_jumps_is_a_counted_warning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = _bag(tmp_path, jump=True)
    _ok(["map", str(bag), "--out", str(tmp_path / "m.json")])
    cap = capsys.readouterr()
    assert "odometry jumps 1 times" in cap.err
    assert "1 jumps skipped" in cap.out


@pytest.mark.parametrize(
    ("kind", "message"),
    [("no-scans", "no LaserScan topics"), ("no-stamps", "carry no usable stamps")],
)
def test_bad_bags_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str, message: str
) -> None:
    bag = _bag(tmp_path, scans=kind != "no-scans", stamps=kind != "no-stamps")
    with pytest.raises(SystemExit) as exc:
        main(["map", str(bag), "--out", str(tmp_path / "m.json")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "freewalk: error:" in err and message in err and "Traceback" not in err
