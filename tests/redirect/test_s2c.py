"""Steer-to-center as RDWT/OpenRDW code it: thresholds, dampening, smoothing, temporary target."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.logs.rooms import load_room
from freewalk.redirect.base import Observation
from freewalk.redirect.registry import make_controller
from freewalk.redirect.s2c import S2CController

from .helpers import deg, motion

ROOM = load_room("square-20")


def ctrl() -> S2CController:
    c = make_controller("s2c", "imperceptible", ROOM)
    assert isinstance(c, S2CController)
    return c


def settle(c: S2CController, pose: list[float], v: float, w: float = 0.0, n: int = 400) -> float:
    s = None
    for _ in range(n):
        s = c.step(motion(v, w), Observation(T_map_base=np.array(pose)))
    assert s is not None
    return deg(s.injected_yaw_rate_rad_s)


def test_curvature_rate_after_smoothing() -> None:
    # Centre 90 deg left, far away: the smoothed rate reaches 360 v / (2 pi 7.5).
    assert settle(ctrl(), [10.0, 3.0, 0.0], v=1.0) == pytest.approx(180 / math.pi / 7.5, rel=1e-6)


def test_no_baseline_when_still_or_slow() -> None:
    assert settle(ctrl(), [10.0, 3.0, 0.0], v=0.0) == 0.0
    assert settle(ctrl(), [10.0, 3.0, 0.0], v=0.15) == 0.0  # below 0.2 m/s


def test_smoothing_is_gradual() -> None:
    c = ctrl()
    s = c.step(motion(1.0), Observation(T_map_base=np.array([10.0, 3.0, 0.0])))
    alpha = 1 - 0.875**3  # 0.05 s = 3 frames at 60 Hz
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(alpha * 180 / math.pi / 7.5)


def test_bearing_dampening_below_45_deg() -> None:
    rate = settle(ctrl(), [10.0, 3.0, math.radians(90 - 20)], v=1.0)  # bearing 20 deg
    assert rate == pytest.approx(180 / math.pi / 7.5 * math.sin(math.radians(90 * 20 / 45)))


def test_distance_dampening_near_the_target() -> None:
    rate = settle(ctrl(), [10.0, 9.0, 0.0], v=1.0)  # 1 m from the centre, 90 deg left
    assert rate == pytest.approx(180 / math.pi / 7.5 / 1.25, rel=1e-6)


def test_rotation_gain_with_and_against_the_turn() -> None:
    # Standing, turning left at 20 deg/s, centre on the left: 0.49 x 20 deg/s.
    assert settle(ctrl(), [10.0, 3.0, 0.0], v=0.0, w=20.0) == pytest.approx(0.49 * 20)
    assert settle(ctrl(), [10.0, 3.0, 0.0], v=0.0, w=-20.0) == pytest.approx(0.2 * 20)


def test_temporary_target_when_the_centre_is_behind() -> None:
    c = ctrl()
    pose = np.array([10.0, 3.0, -math.pi / 2 + math.radians(5)])  # centre 175 deg to the left
    c.step(motion(1.0), Observation(T_map_base=pose))
    assert c._temp is not None
    assert np.hypot(*(c._temp - pose[:2])) == pytest.approx(4.0)
    c.step(motion(1.0), Observation(T_map_base=np.array([10.0, 3.0, 0.0])))
    assert c._temp is None
