"""A bag's wheel odometry and tf_static mounting arrive with its scans."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from freewalk.core.messages import LaserScan
from freewalk.geometry.quaternion import q_from_euler
from freewalk.logs.rosbag import read_bag_scans, write_ros1_bag
from freewalk.logs.rosbag_codec import OdomSample, TfSample

pytest.importorskip("rosbags")


def _scan(t: float) -> LaserScan:
    return LaserScan(t, -np.pi / 2, np.pi / 180, np.full(181, 5.0))


def _odom(t: float, x: float, yaw: float) -> OdomSample:
    return OdomSample(t, "odom", "base_link", np.array([x, 0.0, 0.0]), q_from_euler(0, 0, yaw))


def test_odometry_and_mounting_from_a_bag(tmp_path: Path) -> None:
    mount = TfSample(0.5, "base_link", "laser", np.array([0.04, 0.0, 0.0]), q_from_euler(0, 0, 0))
    items: list[tuple[str, object]] = [("/tf_static", mount)]
    for i in range(10):
        items += [
            ("/odom", _odom(1.0 + 0.1 * i, 0.05 * i, 0.01 * i)),
            ("/scan", _scan(1.0 + 0.1 * i)),
        ]
    bag = write_ros1_bag(tmp_path / "r.bag", items)  # type: ignore[arg-type]
    log = read_bag_scans(bag)
    assert len(log.scans) == 10
    assert log.odometry is not None and len(log.odometry) == 10
    assert log.odometry.frame == "odom" and log.odometry.child_frame == "base_link"
    np.testing.assert_allclose(log.odometry.poses[-1], [0.45, 0.0, 0.09], atol=1e-9)
    assert log.T_base_laser is not None
    np.testing.assert_allclose(log.T_base_laser, [0.04, 0.0, 0.0], atol=1e-12)
    assert log.meta["odometry topic"] == "/odom"


def test_bag_without_odometry(tmp_path: Path) -> None:
    bag = write_ros1_bag(tmp_path / "s.bag", [("/scan", _scan(1.0 + 0.1 * i)) for i in range(3)])
    log = read_bag_scans(bag)
    assert log.odometry is None and log.T_base_laser is None


def test_real_benchmark_bag(shared_data: Path) -> None:
    log = read_bag_scans(shared_data / "slam-benchmark" / "mit-csail.bag")
    assert len(log.scans) == 1988 and log.odometry is not None and len(log.odometry) == 1988
    assert log.T_base_laser is not None and np.allclose(log.T_base_laser, 0.0)
