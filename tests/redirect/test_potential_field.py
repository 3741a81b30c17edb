"""The dissertation's potential-field controller: eq. 6.2-6.5, Fig. 70 and 72, bad scans."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.core.messages import LaserScan
from freewalk.redirect.base import Controller, Observation, Steering
from freewalk.redirect.registry import make_controller

from .helpers import deg, motion, scan_from


def step(
    scan: LaserScan,
    v: float = 1.0,
    w: float = 0.0,
    limits: str = "dissertation",
    ctrl: Controller | None = None,
) -> tuple[Steering, Controller]:
    c = ctrl or make_controller("potential-field", limits)
    return c.step(motion(v, w), Observation(scan=scan)), c


def test_target_is_the_sum_of_range_vectors_and_coefficient_is_sin_half_theta() -> None:
    # F = 20 (front) + 20 (left) -> theta = 45 deg (eq. 6.2-6.3); rate 13 |v| sin(22.5 deg).
    s, _ = step(scan_from([0.0, 90.0], [20.0, 20.0]))
    assert deg(s.target_rad) == pytest.approx(45.0, abs=1e-9)
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(13.0 * math.sin(math.radians(22.5)))


def test_sign_target_right_steers_right() -> None:
    s, _ = step(scan_from([0.0, -90.0], [20.0, 20.0]))
    assert s.injected_yaw_rate_rad_s < 0
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(-13.0 * math.sin(math.radians(22.5)))


def test_target_behind_gives_the_full_coefficient() -> None:
    # theta near 180 deg -> sin(theta/2) near 1 (Fig. 70), unlike the original's sin(theta) = 0.
    s, _ = step(scan_from([0.0, 134.0, -134.0], [12.0, 25.0, 24.0]), v=0.0)
    assert abs(s.target_rad) > math.radians(150)
    assert abs(deg(s.injected_yaw_rate_rad_s)) > 0.95


def test_the_largest_candidate_wins() -> None:
    scan = scan_from([0.0, 90.0], [20.0, 20.0])
    k = math.sin(math.radians(22.5))
    assert deg(step(scan, v=0.0)[0].injected_yaw_rate_rad_s) == pytest.approx(1.0 * k)  # baseline
    assert deg(step(scan, v=0.5)[0].injected_yaw_rate_rad_s) == pytest.approx(6.5 * k)  # 13|v|
    s = step(scan, v=0.5, w=100.0)[0]  # 0.2 |omega| = 20 deg/s (eq. 6.5)
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(20.0 * k)


def test_imperceptible_limits_use_7_5_m_and_caps() -> None:
    scan = scan_from([0.0, 90.0], [20.0, 20.0])
    k = math.sin(math.radians(22.5))
    s = step(scan, v=1.0, limits="imperceptible")[0]
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(180 / math.pi / 7.5 * k)
    s = step(scan, v=3.0, limits="imperceptible")[0]  # 22.9 deg/s capped at 15
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(15.0 * k)
    s = step(scan, v=0.0, w=200.0, limits="imperceptible")[0]  # 0.49 x 200 capped at 30
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(30.0 * k)


def test_near_override_turns_away_from_the_nearest_range() -> None:
    # Nearest return 3 m on the right (< 4.0 m): target straight left (+90 deg).
    s, _ = step(scan_from([0.0, -90.0, 90.0], [20.0, 3.0, 5.0]))
    assert deg(s.target_rad) == pytest.approx(90.0, abs=1e-6)
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(13.0 * math.sin(math.radians(45)))


def test_front_override_latches_until_the_front_is_open() -> None:
    # Front 8 m (< 10) and a nearly symmetric field (|theta| < 5 deg): coefficient +-1.
    s, c = step(scan_from([0.0, 60.0, -60.0], [8.0, 20.0, 19.9]))
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(13.0)
    # Still closed in front, theta now -30 deg: the latch holds (+1).
    s, _ = step(scan_from([0.0, -60.0], [9.0, 20.0]), ctrl=c)
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(13.0)
    # Open again (front 12 m >= 10): back to the plain rule, to the right.
    s, _ = step(scan_from([0.0, -60.0], [12.0, 20.0]), ctrl=c)
    assert s.injected_yaw_rate_rad_s < 0


def test_no_return_counts_as_max_range() -> None:
    inf_scan = scan_from([0.0, 90.0], [np.inf, 20.0])
    max_scan = scan_from([0.0, 90.0], [30.0, 20.0])
    a = step(inf_scan)[0].injected_yaw_rate_rad_s
    b = step(max_scan)[0].injected_yaw_rate_rad_s
    assert a == pytest.approx(b)


@pytest.mark.parametrize(
    ("value", "fault"), [(np.inf, "scan-no-returns"), (np.nan, "scan-invalid")]
)
def test_bad_scans_give_the_baseline_and_a_fault(value: float, fault: str) -> None:
    r = np.full(1081, value)
    scan = LaserScan(
        t_s=0.0,
        angle_min_rad=math.radians(-135),
        angle_increment_rad=math.radians(0.25),
        ranges_m=r,
    )
    s, _ = step(scan, v=1.0, w=50.0)
    assert s.fault == fault
    assert abs(deg(s.injected_yaw_rate_rad_s)) == pytest.approx(1.0)


def test_missing_scan_is_a_fault() -> None:
    c = make_controller("potential-field")
    s = c.step(motion(), Observation())
    assert s.fault == "no-scan"
    assert abs(deg(s.injected_yaw_rate_rad_s)) == pytest.approx(1.0)


def test_wall_just_ahead_requests_a_reset() -> None:
    s, _ = step(scan_from([0.0, 10.0, 90.0], [0.4, 0.45, 5.0]))
    assert s.reset is not None
    assert abs(s.reset.turn_rad) == pytest.approx(math.pi)
