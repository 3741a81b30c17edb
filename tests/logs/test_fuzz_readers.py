"""Property-based fuzzing of the file readers: a valid result or the project's error.

Each test mutates a small valid file (tests/fuzzing.py) at least 200 times and asserts,
for every variant, that the reader either returns a result holding only finite numbers
(stamps strictly increasing; laser ranges aside, where REP 117 gives inf and nan a
meaning) or raises a FreewalkError -- never another exception.  Time is bounded by the
hypothesis settings (max_examples, deadline); linearity is measured in
benchmarks/readers.py, not asserted here.
"""

from __future__ import annotations

import gzip
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from freewalk.errors import FreewalkError
from freewalk.logs.carmen import read_carmen
from freewalk.logs.imu_sensorconnect import read_sensorconnect
from freewalk.logs.imu_xio import read_xio
from freewalk.logs.mapfile import map_from_json
from freewalk.logs.rooms import room_from_json
from freewalk.logs.sources import ImuLog, LaserLog
from freewalk.logs.tum import read_tum
from tests.fuzzing import FUZZ, all_finite, mutate, mutations, strictly_increasing

# ---------------------------------------------------------------------------------- seeds


def carmen_text() -> bytes:
    beams = " ".join(f"{2.0 + 0.1 * k:.2f}" for k in range(11))
    lines = [
        "# CARMEN laser log",
        "PARAM robot_frontlaser_offset 0.1 nohost 0",
        "PARAM robot_front_laser_max 50.0 nohost 0",
        "ODOM 0 0 0 0 0 0 0.0 host 0.0",
    ]
    for i in range(4):
        pose = f"{0.1 * i:.2f} 0.0 {0.01 * i:.3f}"
        lines.append(f"FLASER 11 {beams} {pose} {pose} {i * 0.1:.3f} host {i * 0.1:.3f}")
    for i in range(4, 6):
        pose = f"{0.1 * i:.2f} 0.0 0.0"
        lines.append(
            f"ROBOTLASER1 0 -1.5708 3.14159 0.314159 50 0.01 0 11 {beams} 0 "
            f"{pose} {pose} 0 0 0.5 0.5 0 {i * 0.1:.3f} host {i * 0.1:.3f}"
        )
    return ("\n".join(lines) + "\n").encode()


def tum_text() -> bytes:
    rows = ["# timestamp x y z qx qy qz qw"]
    rows += [f"{0.1 * i:.3f} {0.2 * i:.3f} 0.5 0 0 0 0.1986693 0.9800666" for i in range(8)]
    return ("\n".join(rows) + "\n").encode()


def map_text() -> bytes:
    return (
        b'{"format":"freewalk-linemap","version":1,"frame":"map","units":"m",\n'
        b'"segments":[[0,0,4,0],[4,0,4,3],[4,3,0,3],[0,3,0,0]],\n'
        b'"points":[[1.5,0.2],[3.9,1.0]],\n"provenance":{"builder":"test","n":4}}\n'
    )


def room_text() -> bytes:
    return (
        b'{"name": "lab", "units": "m", "frame": "map",\n'
        b' "walls": [[0, 0], [8, 0], [8, 6], [0, 6]],\n'
        b' "obstacles": [[[1, 1], [2, 1], [2, 2], [1, 2]]],\n'
        b' "area": [[0.5, 0.5], [7.5, 0.5], [7.5, 5.5], [0.5, 5.5]],\n'
        b' "description": "a test room"}\n'
    )


XIO_HEADER = (
    "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),"
    "Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)"
)
SC_HEADER = (
    "Time,inertial-1.2:scaledAccelX,inertial-1.2:scaledAccelY,inertial-1.2:scaledAccelZ,"
    "inertial-1.2:scaledGyroX,inertial-1.2:scaledGyroY,inertial-1.2:scaledGyroZ,"
    "inertial-1.2:roll,inertial-1.2:pitch,inertial-1.2:yaw"
)


def xio_text() -> bytes:
    rows = [f"{i * 0.01:.3f},1.5,-2.0,0.5,0.01,0.02,1.0" for i in range(20)]
    return ("\n".join([XIO_HEADER, *rows]) + "\n").encode()


def sc_text() -> bytes:
    rows = [f"{i * 0.005:.4f},0.0,0.0,-1.0,0.01,0.02,0.03,0.01,0.02,0.5" for i in range(20)]
    return ("\n".join([SC_HEADER, *rows]) + "\n").encode()


# --------------------------------------------------------------------------------- checks


def check_laser_log(log: LaserLog) -> None:
    assert log.scans
    for s in log.scans:
        assert s.n_beams > 0
        assert all_finite(
            s.t_s, s.angle_min_rad, s.angle_increment_rad, s.range_min_m, s.range_max_m
        )
    assert strictly_increasing([s.t_s for s in log.scans])
    if log.ground_truth is not None:
        assert len(log.ground_truth) == len(log.scans)
        assert all_finite(log.ground_truth.poses, log.ground_truth.t_s)


def check_imu_log(log: ImuLog) -> None:
    imu = log.imu
    assert len(imu) >= 2
    assert all_finite(imu.t_s, imu.accel_m_s2, imu.gyro_rad_s, imu.mag_t, imu.quaternion)
    assert strictly_increasing(imu.t_s)


def write(tmp: Path, name: str, data: bytes) -> Path:
    p = tmp / name
    p.write_bytes(data)
    return p


# ---------------------------------------------------------------------------------- tests


def check_tum(path: Path) -> None:
    t, xyz, q = read_tum(path)
    assert all_finite(t, xyz, q) and strictly_increasing(t)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)


def check_room_file(path: Path) -> None:
    """The file path way in, with undecodable bytes left as they are (Latin-1 and worse)."""
    from freewalk.logs.rooms import load_room

    plan = load_room(str(path))
    assert all_finite(plan.walls, *plan.obstacles)


@dataclass(frozen=True)
class FileCase:
    """A reader fed a mutated file: its name, the valid seed, and what a result must hold."""

    name: str
    seed: Callable[[], bytes]
    check: Callable[[Path], None]
    text: bool = True  # mutate as text (lines, numbers) or as bytes (compressed streams)


FILE_CASES = {
    "carmen": FileCase("run.log", carmen_text, lambda p: check_laser_log(read_carmen(p))),
    # corrupt gzip streams: bad CRC, cut short, garbage in the deflate data
    "carmen-gz": FileCase(
        "run.log.gz",
        lambda: gzip.compress(carmen_text()),
        lambda p: check_laser_log(read_carmen(p)),
        text=False,
    ),
    "tum": FileCase("traj.tum", tum_text, check_tum),
    "room-file": FileCase("room.json", room_text, check_room_file),
    "xio": FileCase("walk.csv", xio_text, lambda p: check_imu_log(read_xio(p))),
    "sensorconnect": FileCase("walk.csv", sc_text, lambda p: check_imu_log(read_sensorconnect(p))),
    "xio-gz": FileCase(
        "walk.csv.gz",
        lambda: gzip.compress(xio_text()),
        lambda p: check_imu_log(read_xio(p)),
        text=False,
    ),
}


@pytest.mark.parametrize("kind", sorted(FILE_CASES))
@FUZZ
@given(data=st.data())
def test_fuzz_file_readers(tmp_path_factory: object, kind: str, data: st.DataObject) -> None:
    case = FILE_CASES[kind]
    m = data.draw(mutations(text=case.text))
    tmp = tmp_path_factory.mktemp(kind)  # type: ignore[attr-defined]
    path = write(tmp, case.name, mutate(case.seed(), *m, text=case.text))
    try:
        case.check(path)
    except FreewalkError:
        return


@FUZZ
@given(m=mutations())
def test_fuzz_map_json(m: tuple[int, int]) -> None:
    text = mutate(map_text(), *m).decode("utf-8", errors="replace")
    try:
        line_map = map_from_json(text, "fuzz.json")
    except FreewalkError:
        return
    seg = line_map.segments
    assert all_finite(seg, line_map.points)
    assert np.all(np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]) > 0)


@FUZZ
@given(m=mutations())
def test_fuzz_room_json(m: tuple[int, int]) -> None:
    text = mutate(room_text(), *m).decode("utf-8", errors="replace")
    try:
        plan = room_from_json(text, "fuzz.json")
    except FreewalkError:
        return
    assert all_finite(plan.walls, plan.area, *plan.obstacles, plan.segments)
    assert all_finite(plan.center)


def test_seeds_are_valid(tmp_path: Path) -> None:
    """The unmutated seeds read cleanly, so the fuzzing starts from real files."""
    check_laser_log(read_carmen(write(tmp_path, "a.log", carmen_text())))
    assert len(read_carmen(write(tmp_path, "a.log", carmen_text())).scans) == 6
    assert len(read_tum(write(tmp_path, "a.tum", tum_text()))[0]) == 8
    assert len(map_from_json(map_text().decode())) == 4
    assert len(room_from_json(room_text().decode()).obstacles) == 1
    check_imu_log(read_xio(write(tmp_path, "x.csv", xio_text())))
    check_imu_log(read_sensorconnect(write(tmp_path, "s.csv", sc_text())))
