"""Property-based fuzzing of the bag readers (ROS 1 .bag, ROS 2 MCAP folder).

Each variant of a small valid bag (bytes flipped, spans cut or repeated, garbage
inserted; tests/fuzzing.py) is read by rosbags' indexed reader and, when that
refuses it, by freewalk's index-free linear scan: the outcome is a log holding only
finite stamps and readings in increasing time, or a FreewalkError.
"""

from __future__ import annotations

import shutil
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given

from freewalk.core.messages import ImuSample, LaserScan
from freewalk.errors import FreewalkError
from freewalk.logs.rosbag import BagWriter, read_bag_imu, read_bag_scans, write_ros1_bag
from freewalk.logs.sources import ImuLog
from tests.fuzzing import FUZZ, all_finite, mutate, mutations, strictly_increasing
from tests.logs.test_fuzz_readers import check_laser_log

pytest.importorskip("rosbags")

pytestmark = pytest.mark.slow  # long: the suite starts it first (tests/conftest.py)


def _scan(t: float) -> LaserScan:
    return LaserScan(
        t_s=t,
        angle_min_rad=-1.0,
        angle_increment_rad=0.1,
        ranges_m=np.linspace(1.0, 3.0, 21),
        range_min_m=0.1,
        range_max_m=30.0,
    )


def _imu(t: float) -> ImuSample:
    return ImuSample(
        t_s=t,
        accel_m_s2=np.array([0.1, 0.2, 9.8]),
        gyro_rad_s=np.array([0.01, 0.0, -0.02]),
        mag_t=np.array([2e-5, 0.0, -4e-5]),
    )


def _items() -> list[tuple[str, LaserScan | ImuSample]]:
    out: list[tuple[str, LaserScan | ImuSample]] = []
    for i in range(6):
        out.append(("/scan", _scan(1.0 + 0.1 * i)))
        out += [("/imu", _imu(1.0 + 0.1 * i + 0.01 * k)) for k in range(5)]
    return out


@cache
def ros1_seed(folder: Path) -> bytes:
    p = folder / "seed.bag"
    write_ros1_bag(p, _items())
    return p.read_bytes()


@cache
def ros2_seed(folder: Path) -> Path:
    p = folder / "seed_bag"
    with BagWriter(p) as w:
        for topic, item in _items():
            if isinstance(item, LaserScan):
                w.write_scan(topic, item)
            else:
                w.write_imu(topic, item)
    return p


def check_bag_imu_log(log: ImuLog) -> None:
    """As for the CSV readers, except that a vector may be all NaN: "not measured" in a bag
    (the InterSense head tracker's accel and gyro); never partly NaN, never inf."""
    imu = log.imu
    assert len(imu) >= 2 and strictly_increasing(imu.t_s) and all_finite(imu.t_s)
    for v in (imu.accel_m_s2, imu.gyro_rad_s, imu.mag_t, imu.quaternion):
        if v is None:
            continue
        nan_rows = np.all(np.isnan(v), axis=1)
        assert all_finite(v[~nan_rows])


def _read_both(path: Path) -> None:
    for read, check in ((read_bag_scans, check_laser_log), (read_bag_imu, check_bag_imu_log)):
        try:
            log = read(path)
        except FreewalkError:
            continue
        check(log)  # type: ignore[operator]


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("seeds")


@FUZZ
@given(m=mutations(text=False, most=3))
def test_fuzz_ros1_bag(
    seeds: Path, tmp_path_factory: pytest.TempPathFactory, m: tuple[int, int]
) -> None:
    tmp = tmp_path_factory.mktemp("ros1")
    path = tmp / "run.bag"
    path.write_bytes(mutate(ros1_seed(seeds), *m, text=False))
    _read_both(path)


@FUZZ
@given(m=mutations(text=False, most=3))
def test_fuzz_ros2_mcap_bag(
    seeds: Path, tmp_path_factory: pytest.TempPathFactory, m: tuple[int, int]
) -> None:
    tmp = tmp_path_factory.mktemp("ros2")
    bag = tmp / "run"
    shutil.copytree(ros2_seed(seeds), bag)
    for f in sorted(bag.glob("*.mcap")):
        f.write_bytes(mutate(f.read_bytes(), *m, text=False))
    _read_both(bag)


def test_bag_seeds_are_valid(seeds: Path, tmp_path: Path) -> None:
    p = tmp_path / "a.bag"
    p.write_bytes(ros1_seed(seeds))
    assert len(read_bag_scans(p).scans) == 6 and len(read_bag_imu(p).imu) == 30
    bag = ros2_seed(seeds)
    assert len(read_bag_scans(bag).scans) == 6 and len(read_bag_imu(bag).imu) == 30
