"""ROS bags: round trips (ROS 2 MCAP and ROS 1), the real demo bag, a SIGKILLed recording."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from freewalk.core.messages import ImuSample, LaserScan
from freewalk.errors import FormatError, InputError
from freewalk.logs.rosbag import (
    BagWriter,
    iter_bag,
    read_bag_imu,
    read_bag_scans,
    write_ros1_bag,
)
from freewalk.logs.rosbag_codec import PoseSample, TfSample
from freewalk.logs.sources import load_imu_log, load_laser_log

REPO = Path(__file__).resolve().parents[2]


def _ns(t_s: float) -> float:
    """Bags store stamps in integer nanoseconds: a round trip is exact to the nanosecond."""
    return round(t_s * 1e9) / 1e9


def _scans(n: int, seed: int = 0) -> list[LaserScan]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        r = rng.uniform(0.1, 30.0, 1081).astype(np.float32).astype(np.float64)
        r[::97] = np.inf  # no return
        r[5] = np.nan  # invalid
        out.append(
            LaserScan(
                t_s=_ns(1.5 + i * 0.025),
                angle_min_rad=float(np.float32(-2.356194)),
                angle_increment_rad=float(np.float32(np.deg2rad(0.25))),
                ranges_m=r,
                range_min_m=float(np.float32(0.1)),
                range_max_m=30.0,
                time_increment_s=float(np.float32(1 / 57600)),
                scan_time_s=float(np.float32(0.025)),
                frame_id="laser",
            )
        )
    return out


def _imus(n: int, seed: int = 1, mag: bool = True, quat: bool = False) -> list[ImuSample]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        q = rng.normal(size=4)
        out.append(
            ImuSample(
                t_s=_ns(2.0 + i * 0.001),
                accel_m_s2=rng.normal(size=3),
                gyro_rad_s=rng.normal(size=3),
                mag_t=rng.normal(size=3) * 1e-5 if mag else None,
                quaternion=q / np.linalg.norm(q) if quat else None,
                frame_id="foot_imu",
            )
        )
    return out


def test_ros2_round_trip(tmp_path: Path) -> None:
    scans, foot, head = _scans(20), _imus(200), _imus(50, seed=2, mag=False, quat=True)
    bag = tmp_path / "run"
    with BagWriter(bag) as w:
        for s in scans:
            w.write_scan("/scan", s)
        for m in foot:
            w.write_imu("/imu/foot", m)
        for m in head:
            w.write_imu("/imu/head", m, frame_id="foot_imu")
        w.write_tf(3.0, "map", "base_link", [1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0])
        w.write_pose("/pose", 3.0, [1.0, 2.0, 0.5], [1.0, 0.0, 0.0, 0.0])
        w.write_json("/run/meta", 0.0, {"room": "hive", "seed": 3})
    assert read_bag_scans(bag).scans == scans
    assert list(read_bag_imu(bag, "/imu/foot").imu) == foot
    assert list(read_bag_imu(bag, "/imu/head").imu) == head
    items = list(iter_bag(bag))
    tfs = [x for _, _, x in items if isinstance(x, TfSample)]
    assert len(tfs) == 1 and (tfs[0].parent, tfs[0].child) == ("map", "base_link")
    np.testing.assert_array_equal(tfs[0].quaternion, [0, 0, 0, 1])
    poses = [x for _, _, x in items if isinstance(x, PoseSample)]
    np.testing.assert_array_equal(poses[0].position_m, [1, 2, 0.5])
    assert {"room": "hive", "seed": 3} in [x for _, _, x in items]
    times = [t for _, t, _ in items]
    assert len(items) == 20 + 200 + 50 + 3
    assert times == sorted(times)  # log time order (= the stamps here)


def test_sources_layer_takes_bags_and_topics(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    with BagWriter(bag) as w:
        for s in _scans(3):
            w.write_scan("/scan", s)
            w.write_scan("/scan2", s)
        for m in _imus(5):
            w.write_imu("/imu/foot", m)
    assert len(load_laser_log(bag, topic="/scan2").scans) == 3
    assert len(load_laser_log(bag / "run_0.mcap", topic="/scan").scans) == 3  # a split file
    assert len(load_imu_log(bag).imu) == 5
    with pytest.raises(FormatError, match="several LaserScan topics"):
        load_laser_log(bag)
    with pytest.raises(FormatError, match="/nope"):
        load_laser_log(bag, topic="/nope")
    with pytest.raises(InputError, match="exists already"):
        BagWriter(bag)


def test_ros1_round_trip(tmp_path: Path) -> None:
    scans, imus = _scans(10), _imus(30)
    bag = write_ros1_bag(
        tmp_path / "a.bag", [("/scan", s) for s in scans] + [("/imu", s) for s in imus]
    )
    assert read_bag_scans(bag).scans == scans
    assert list(read_bag_imu(bag).imu) == imus
    assert load_laser_log(bag).meta["reader"] == "rosbags"


def test_real_demo_bag_with_malformed_index(shared_data: Path) -> None:
    log = load_laser_log(shared_data / "rosbag" / "scan_tools-demo.bag")
    assert log.meta["reader"] == "linear-scan"  # rosbags' indexed reader rejects it
    assert log.meta["bad_index_records"] == 2 and log.meta["truncated"] is False
    assert "rosbag reindex" in str(log.meta["index_error"])
    assert len(log.scans) == 360  # every scan in both chunks
    s = log.scans[0]
    assert s.n_beams == 681
    assert 230 < np.rad2deg(s.angle_max_rad - s.angle_min_rad) < 245
    assert np.all(np.diff([x.t_s for x in log.scans]) > 0)
    assert np.nanmedian(np.diff([x.t_s for x in log.scans])) == pytest.approx(0.1, abs=0.02)


@pytest.mark.parametrize("content", [b"", b"#ROSBAG V2.0\n", b"garbage that is no bag" * 10])
def test_broken_ros1_bag_is_one_clear_error(tmp_path: Path, content: bytes) -> None:
    p = tmp_path / "bad.bag"
    p.write_bytes(content)
    with pytest.raises(FormatError, match=r"not a ROS 1 bag|rosbag reindex"):
        read_bag_scans(p)


def test_missing_bag(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such"):
        read_bag_scans(tmp_path / "nope.bag")


_WRITER = """
import sys, time, numpy as np
from freewalk.logs.rosbag import BagWriter
from freewalk.core.messages import ImuSample
w = BagWriter(sys.argv[1], flush_interval_s=0.1)
i = 0
while True:
    w.write_imu('/imu/foot', ImuSample(t_s=i * 0.001, accel_m_s2=np.full(3, float(i)),
                                       gyro_rad_s=np.zeros(3)))
    i += 1
    if i % 100 == 0:
        print(i, flush=True)
        time.sleep(0.02)
"""


def test_sigkilled_recording_is_readable_to_the_last_flush(tmp_path: Path) -> None:
    bag = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-c", _WRITER, str(bag)],
        stdout=subprocess.PIPE,
        env={**os.environ, "PYTHONPATH": str(REPO / "src")},
        text=True,
    )
    assert proc.stdout is not None
    written = 0
    deadline = time.monotonic() + 20
    while written < 1500 and time.monotonic() < deadline:
        written = int(proc.stdout.readline() or 0)
    time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    assert written >= 1500
    # rosbags itself reads the killed folder as it is (the closed files of the split bag)
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        assert sum(1 for _ in reader.messages()) > 0
    log = load_imu_log(bag)
    assert log.meta["reader"] == "rosbags"
    n = len(log.imu)
    assert n >= written - 300  # all but the last split interval (0.1 s) survived
    # every recovered sample is intact and in order
    np.testing.assert_array_equal(log.imu.accel_m_s2[:, 0], np.arange(n, dtype=float))


def test_ros2_sqlite3_bag_is_read(tmp_path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from freewalk.logs import rosbag_codec as codec

    ts = get_typestore(Stores.ROS2_HUMBLE)
    scans, imus = _scans(4), _imus(6)
    with Writer(tmp_path / "sq", version=8, storage_plugin=StoragePlugin.SQLITE3) as w:
        c_scan = w.add_connection("/base_scan", codec.SCAN_TYPE, typestore=ts)
        c_imu = w.add_connection("/imu/data", codec.IMU_TYPE, typestore=ts)
        for s in scans:
            w.write(
                c_scan,
                codec.stamp_ns(s.t_s),
                ts.serialize_cdr(codec.scan_to_msg(ts, s), codec.SCAN_TYPE),
            )
        for m in imus:
            imu, _ = codec.imu_to_msgs(ts, m)
            w.write(c_imu, codec.stamp_ns(m.t_s), ts.serialize_cdr(imu, codec.IMU_TYPE))
    assert load_laser_log(tmp_path / "sq").scans == scans
    got = list(load_imu_log(tmp_path / "sq", topic="/imu/data").imu)
    assert [g.t_s for g in got] == [m.t_s for m in imus] and got[0].mag_t is None
    np.testing.assert_array_equal(got[3].accel_m_s2, imus[3].accel_m_s2)


def test_truncated_ros1_bag_gives_what_is_complete(tmp_path: Path) -> None:
    bag = write_ros1_bag(tmp_path / "a.bag", [("/scan", s) for s in _scans(40)])
    cut = tmp_path / "cut.bag"
    cut.write_bytes(bag.read_bytes()[: int(bag.stat().st_size * 0.7)])
    log = read_bag_scans(cut)
    assert log.meta["reader"] == "linear-scan"
    assert log.meta["truncated"] is True
    # all 40 scans sit in one uncompressed chunk: the complete records before the cut survive
    assert 20 <= len(log.scans) < 40
    assert log.scans == _scans(40)[: len(log.scans)]
