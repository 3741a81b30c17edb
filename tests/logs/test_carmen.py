"""CARMEN log reader and FLASER writer: the five real logs, round trips and bad input."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from freewalk.core.messages import LaserScan
from freewalk.errors import FormatError, InputError
from freewalk.logs.carmen import flaser_angles, read_carmen, write_carmen
from freewalk.logs.sources import load_laser_log

LOGS = {
    "intel": (910, 180),
    "aces": (440, 180),
    "csail": (406, 361),
    "freiburg-079": (4791, 360),
    "infinite-corridor": (1941, 180),
}


@pytest.mark.parametrize("name", list(LOGS))
def test_real_logs_load(shared_data: Path, name: str) -> None:
    log = load_laser_log(shared_data / "carmen" / f"{name}-corrected.log.gz")
    n_scans, n_beams = LOGS[name]
    assert len(log.scans) == n_scans
    assert all(s.n_beams == n_beams for s in log.scans)
    assert log.ground_truth is not None and len(log.ground_truth) == n_scans
    assert np.all(np.diff(log.ground_truth.t_s) > 0)
    s = log.scans[0]
    assert s.angle_min_rad == pytest.approx(-np.pi / 2)
    assert s.angle_max_rad == pytest.approx(np.pi / 2, abs=np.deg2rad(1.01))
    # no-return readings became +inf, and the points are finite
    assert np.all(np.isfinite(s.points_xy()))
    assert any(np.isposinf(sc.ranges_m).any() for sc in log.scans[:50])


def test_freiburg_laser_offset(shared_data: Path) -> None:
    log = read_carmen(shared_data / "carmen" / "freiburg-079-corrected.log.gz")
    assert log.meta["laser_offset_m"] == pytest.approx(-0.04)
    gt = log.ground_truth
    assert gt is not None
    # the first corrected robot pose is ~(0.0012, -0.0011, 2.85e-5); the laser is 4 cm behind
    assert gt.poses[0, 0] == pytest.approx(0.00123601 - 0.04, abs=1e-6)


def test_flaser_angles() -> None:
    assert flaser_angles(361) == pytest.approx((-np.pi / 2, np.deg2rad(0.5)))
    assert flaser_angles(180) == pytest.approx((-np.pi / 2, np.deg2rad(1.0)))


def _scan(t: float, ranges: list[float]) -> LaserScan:
    a0, da = flaser_angles(len(ranges))
    return LaserScan(
        t_s=t,
        angle_min_rad=a0,
        angle_increment_rad=da,
        ranges_m=np.asarray(ranges, dtype=float),
        range_min_m=0.0,
        range_max_m=50.0,
        scan_time_s=0.0,
    )


def test_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    scans = [_scan(float(i), list(np.round(rng.uniform(0.5, 20, 181), 3))) for i in range(5)]
    scans[1].ranges_m[3] = np.inf
    scans[2].ranges_m[4] = np.nan
    poses = rng.normal(size=(5, 3))
    poses[:, 2] = np.clip(poses[:, 2], -3, 3)
    path = tmp_path / "out.log"
    write_carmen(path, scans, poses)
    back = read_carmen(path)
    assert len(back.scans) == 5
    for a, b in zip(scans, back.scans, strict=True):
        assert np.array_equal(a.ranges_m, b.ranges_m, equal_nan=True)
        assert a.t_s == b.t_s and a.angle_increment_rad == b.angle_increment_rad
    assert back.ground_truth is not None
    assert np.allclose(back.ground_truth.poses, poses, atol=1e-7)
    # gzip is read transparently
    gz = tmp_path / "out.log.gz"
    gz.write_bytes(gzip.compress(path.read_bytes()))
    assert len(read_carmen(gz).scans) == 5


def test_robotlaser1(tmp_path: Path) -> None:
    ranges = " ".join(["2.0"] * 5)
    line = (
        f"ROBOTLASER1 0 -1.5708 3.1416 0.7854 80.0 0.01 0 5 {ranges} 0 "
        f"1.0 2.0 0.5 0.9 2.0 0.5 0 0 0 0 0 12.5 host 12.5\n"
    )
    p = tmp_path / "r.log"
    p.write_text(line)
    log = read_carmen(p)
    assert log.scans[0].n_beams == 5 and log.scans[0].t_s == 12.5
    assert log.ground_truth is not None
    assert np.allclose(log.ground_truth.poses[0], [1.0, 2.0, 0.5])


@pytest.mark.parametrize(
    "body, match",
    [
        ("FLASER 3 1 2 0 0 0 0 0 0 1 h 1\n", ":1: FLASER says 3 beams"),
        ("FLASER 2 1 2 0 0 0 0 0 0 1 h 1 extra\n", ":1: FLASER says 2 beams"),
        ("PARAM x 1\nFLASER 3 1 2 abc 0 0 0 0 0 0 1 h 1\n", ":2: FLASER: not a number"),
        ("FLASER three 1 2 3 0 0 0 0 0 0 1 h 1\n", ":1: FLASER: the beam count"),
        ("ODOM 0 0 0 0 0 0 1 h 1\n", "no FLASER"),
        ("", "no FLASER"),
    ],
)
def test_bad_input_names_file_and_line(tmp_path: Path, body: str, match: str) -> None:
    p = tmp_path / "bad.log"
    p.write_text(body)
    with pytest.raises(FormatError, match=match):
        read_carmen(p)


def test_nan_and_inf_ranges(tmp_path: Path) -> None:
    p = tmp_path / "n.log"
    p.write_text("FLASER 4 nan inf 50 1.5 0 0 0 0 0 0 1 h 1\n")
    s = read_carmen(p).scans[0]
    assert np.isnan(s.ranges_m[0]) and np.isposinf(s.ranges_m[1])
    assert np.isposinf(s.ranges_m[2]) and s.ranges_m[3] == 1.5
    assert len(s.points_xy()) == 1


def test_truncated_gzip_and_missing(tmp_path: Path, shared_data: Path) -> None:
    data = (shared_data / "carmen" / "aces-corrected.log.gz").read_bytes()
    p = tmp_path / "cut.log.gz"
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(FormatError, match=r"cut\.log\.gz"):
        read_carmen(p)
    with pytest.raises(InputError, match="no such file"):
        read_carmen(tmp_path / "none.log")
