"""The bad inputs the project promises to survive, one by one: each gives the project's
error naming the file (and line), or is repaired with a counted warning -- never a
traceback, never a NaN."""

from __future__ import annotations

import gzip
import json
import os
from pathlib import Path

import numpy as np
import pytest

from freewalk.cli import main
from freewalk.errors import FormatError, InputError, MapError, RoomError
from freewalk.logs.atomic import claim_output_folder, write_text_atomic
from freewalk.logs.carmen import read_carmen
from freewalk.logs.imu_xio import read_xio
from freewalk.logs.mapfile import map_from_json
from freewalk.logs.rooms import load_room, room_from_json
from freewalk.logs.tum import read_tum
from tests.logs.test_fuzz_readers import XIO_HEADER, carmen_text, map_text, room_text

BEAMS = " ".join(["2.0"] * 11)


def _log(tmp: Path, *lines: str, name: str = "bad.log") -> Path:
    p = tmp / name
    p.write_text("\n".join(lines) + "\n")
    return p


def test_corrupt_gz_is_a_format_error(tmp_path: Path) -> None:
    data = bytearray(gzip.compress(carmen_text()))
    data[len(data) // 2] ^= 0xFF
    p = tmp_path / "run.log.gz"
    p.write_bytes(bytes(data))
    with pytest.raises(FormatError, match=r"run\.log\.gz: cannot read"):
        read_carmen(p)


def test_one_beam_flaser_names_its_line(tmp_path: Path) -> None:
    p = _log(tmp_path, "# log", "FLASER 1 2.0 0 0 0 0 0 0 1.0 host 1.0")
    with pytest.raises(FormatError, match=r"bad\.log:2: FLASER scan of 1 beam"):
        read_carmen(p)


@pytest.mark.parametrize("step", ["nan", "inf", "0", "1e300"])
def test_robotlaser_with_a_bad_angle_step(tmp_path: Path, step: str) -> None:
    line = (
        f"ROBOTLASER1 0 -1.5708 3.14159 {step} 50 0.01 0 11 {BEAMS} 0 "
        "0 0 0 0 0 0 0 0 0.5 0.5 0 1.0 host 1.0"
    )
    with pytest.raises(FormatError, match=r"bad\.log:1: ROBOTLASER1"):
        read_carmen(_log(tmp_path, line))


def test_nan_poses_give_no_ground_truth_and_map_says_why(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lines = [
        f"FLASER 11 {BEAMS} {'nan' if i == 2 else 0.1 * i} 0 0 0 0 0 {i * 0.1} host {i * 0.1}"
        for i in range(5)
    ]
    p = _log(tmp_path, *lines)
    log = read_carmen(p)
    assert log.ground_truth is None and "bad.log:3" in str(log.meta["ground_truth"])
    with pytest.raises(SystemExit) as exc:
        main(["map", str(p), "--out", str(tmp_path / "m.json"), "--ground-truth", "gt.tum"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "no ground truth" in err and "not finite" in err
    assert not (tmp_path / "gt.tum").exists()


def test_tum_repeated_and_decreasing_stamps_are_dropped_and_counted(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    rows = [f"{t} 0 0 0 0 0 0 1" for t in [*range(20), 19, 5, *range(20, 30)]]
    p = tmp_path / "t.tum"
    p.write_text("\n".join(rows) + "\n")
    t, _, _ = read_tum(p)
    assert len(t) == 30 and np.all(np.diff(t) > 0)
    assert "dropped 2 poses" in caplog.text and "line 21" in caplog.text
    p.write_text("\n".join(f"{t % 3} 0 0 0 0 0 0 1" for t in range(30)) + "\n")
    with pytest.raises(FormatError, match=r"t\.tum:4: 27 of 30 poses"):
        read_tum(p)


@pytest.mark.parametrize(
    "text, match",
    [
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ('{"format": ' + "9" * 5000 + "}", "5000 digits"),
        ('{"format": ' + "9" * 400 + "}", "400 digits"),
        ('{"format": NaN}', "NaN is not a JSON number"),
    ],
)
def test_hostile_json_in_maps_and_rooms(text: str, match: str) -> None:
    with pytest.raises(MapError, match=match):
        map_from_json(text, "m.json")
    with pytest.raises(RoomError, match=match):
        room_from_json(text, "r.json")


def test_map_errors_name_the_line_and_zero_length_segments_go(
    caplog: pytest.LogCaptureFixture,
) -> None:
    text = map_text().decode().replace("[4,3,0,3]", "[4,3,4,3]")
    m = map_from_json(text, "m.json")
    assert len(m) == 3 and "dropped 1 zero-length segments" in caplog.text
    bad = map_text().decode().replace("[4,0,4,3]", "[4,0,1e999,3]")
    with pytest.raises(MapError, match=r"m\.json:2: segments\[1\]"):
        map_from_json(bad, "m.json")


def test_room_in_latin1_and_obstacles_of_the_wrong_type(tmp_path: Path) -> None:
    p = tmp_path / "room.json"
    p.write_bytes(room_text().replace(b"a test room", "salle éclairée".encode("latin-1")))
    with pytest.raises(RoomError, match=r"room\.json: not UTF-8"):
        load_room(str(p))
    text = room_text().decode().replace("[[[1, 1], [2, 1], [2, 2], [1, 2]]]", "3")
    with pytest.raises(RoomError, match=r"r\.json:3: 'obstacles' must be a list"):
        room_from_json(text, "r.json")


def test_obstacles_outside_the_walls_are_refused() -> None:
    text = (
        room_text()
        .decode()
        .replace("[[1, 1], [2, 1], [2, 2], [1, 2]]", "[[9, 1], [10, 1], [10, 2], [9, 2]]")
    )
    with pytest.raises(RoomError, match=r"r\.json:3: obstacle 0 lies outside the walls"):
        room_from_json(text, "r.json")
    furnished = load_room("office")  # furniture against the walls is inside
    assert len(furnished.obstacles) > 0


def test_3000_vertex_room_is_checked_and_a_crossing_found() -> None:
    t = np.linspace(0, 2 * np.pi, 3000, endpoint=False)
    r = 10 + np.sin(7 * t)
    walls = np.c_[r * np.cos(t), r * np.sin(t)] + 20
    plan = room_from_json(json.dumps({"walls": walls.tolist()}), "big.json")
    assert len(plan.walls) == 3000
    walls[[100, 101]] = walls[[101, 100]]
    with pytest.raises(RoomError, match="intersects itself"):
        room_from_json(json.dumps({"walls": walls.tolist()}), "big.json")


def test_imu_csv_with_1e308_g_and_one_row(tmp_path: Path) -> None:
    rows = [f"{i * 0.01:.2f},0,0,0,0,0,{'1e308' if i in (3, 4) else '1'}" for i in range(50)]
    p = tmp_path / "walk.csv"
    p.write_text("\n".join([XIO_HEADER, *rows]) + "\n")
    log = read_xio(p)
    assert len(log.imu) == 48 and log.meta["counts"]["out_of_range_rows"] == 2  # type: ignore[index]
    assert np.all(np.isfinite(log.imu.accel_m_s2))
    p.write_text(XIO_HEADER + "\n0,0,0,0,0,0,1\n")
    with pytest.raises(FormatError, match=r"walk\.csv: 1 usable IMU sample"):
        read_xio(p)


def test_outputs_follow_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        p = write_text_atomic(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert p.stat().st_mode & 0o777 == 0o640


def test_non_empty_output_folder_needs_force(tmp_path: Path) -> None:
    (tmp_path / "mine.txt").write_text("precious")
    with pytest.raises(InputError, match="not empty"):
        claim_output_folder(tmp_path)
    assert claim_output_folder(tmp_path, force=True) == tmp_path
    assert claim_output_folder(tmp_path / "new") == tmp_path / "new"
    with pytest.raises(InputError, match="is a file"):
        claim_output_folder(tmp_path / "mine.txt", force=True)


def test_demo_refuses_a_non_empty_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "summary.json").write_text("{}")
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--room", "square-10", "--minutes", "0.1", "--out", str(tmp_path)])
    assert exc.value.code == 2 and "--force" in capsys.readouterr().err
    assert (tmp_path / "summary.json").read_text() == "{}"


def test_emulate_refuses_an_existing_link_target(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "ttyUSB0"
    target.write_text("a user's file")
    with pytest.raises(SystemExit) as exc:
        main(["emulate", "hokuyo", "--link", str(target)])
    assert exc.value.code == 2 and "--force" in capsys.readouterr().err
    assert target.read_text() == "a user's file"


def test_hokuyo_with_zero_ares_is_refused_at_connect() -> None:
    from freewalk.errors import DeviceError
    from freewalk.sensors.emulators.hokuyo_emulator import PP, HokuyoEmulator
    from freewalk.sensors.hokuyo import HokuyoConfig, HokuyoDriver

    for key in ("ARES", "SCAN"):
        with HokuyoEmulator() as em:
            em.pp = {**PP, key: "0"}
            d = HokuyoDriver(HokuyoConfig(port=em.path, reconnect=False))
            with pytest.raises(DeviceError, match=f"{key} 0"):
                d.open()


def test_corrupt_message_in_the_index_free_fallback(tmp_path: Path) -> None:
    """A message whose bytes do not decode: rosbags' reader fails on it, the linear scan
    drops it, counts it, and keeps the rest."""
    pytest.importorskip("rosbags")
    from rosbags.rosbag1 import Writer

    from freewalk.logs import rosbag_codec as codec
    from freewalk.logs.rosbag import _typestore, read_bag_imu
    from tests.logs.test_fuzz_bags import _imu

    ts = _typestore(True)
    p = tmp_path / "a.bag"
    with Writer(p) as w:
        conn = w.add_connection("/imu", codec.IMU_TYPE, typestore=ts)
        for k in range(10):
            imu, _ = codec.imu_to_msgs(ts, _imu(1.0 + 0.01 * k))
            data = ts.serialize_ros1(imu, codec.IMU_TYPE)
            w.write(conn, codec.stamp_ns(1.0 + 0.01 * k), data[:7] if k == 4 else data)
    log = read_bag_imu(p)
    assert log.meta["reader"] == "linear-scan"
    assert log.meta["counts"] == {"corrupt_messages": 1}
    assert len(log.imu) == 9 and np.all(np.isfinite(log.imu.accel_m_s2))
