"""Steer-to-center (dissertation Fig. 65): sin(theta), the largest candidate, the clamp, targets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.logs.rooms import load_room
from freewalk.redirect.base import Observation
from freewalk.redirect.registry import make_controller

from .helpers import deg, motion

ROOM = load_room("square-20")  # centre (10, 10)


def steer(
    pose: list[float],
    v: float = 1.0,
    w: float = 0.0,
    name: str = "original",
    limits: str = "dissertation",
) -> float:
    c = make_controller(name, limits, ROOM)
    s = c.step(motion(v, w), Observation(T_map_base=np.array(pose)))
    return deg(s.injected_yaw_rate_rad_s)


def test_centre_on_the_left_steers_left_by_sin_theta() -> None:
    # At (10, 5) facing +x the centre is 90 deg to the left: 13 x 1 x sin(90 deg).
    assert steer([10.0, 5.0, 0.0]) == pytest.approx(13.0)
    # Facing 45 deg: the centre is 45 deg to the left.
    assert steer([10.0, 5.0, math.radians(45)]) == pytest.approx(13.0 * math.sin(math.radians(45)))
    assert steer([10.0, 15.0, 0.0]) == pytest.approx(-13.0)


def test_heading_straight_away_gives_no_steering() -> None:
    assert steer([10.0, 5.0, -math.pi / 2]) == pytest.approx(0.0, abs=1e-9)


def test_multiple_targets_pick_another_when_heading_away() -> None:
    assert abs(steer([10.0, 5.0, -math.pi / 2], name="original-multi")) > 0.0


def test_baseline_and_clamp() -> None:
    assert steer([10.0, 5.0, 0.0], v=0.0) == pytest.approx(1.0)
    # 0.2 x 400 deg/s = 80 deg/s, clamped to the 30 deg/s threshold.
    assert steer([10.0, 5.0, 0.0], v=0.0, w=400.0) == pytest.approx(30.0)


def test_imperceptible_limits() -> None:
    assert steer([10.0, 5.0, 0.0], limits="imperceptible") == pytest.approx(180 / math.pi / 7.5)


def test_outside_the_room_is_a_defined_fault() -> None:
    c = make_controller("original", "dissertation", ROOM)
    s = c.step(motion(), Observation(T_map_base=np.array([25.0, 5.0, 0.0])))
    assert s.fault == "outside-room"
    assert s.reset is None
    assert math.isfinite(s.injected_yaw_rate_rad_s)


def test_wall_ahead_requests_a_reset() -> None:
    c = make_controller("original", "dissertation", ROOM)
    s = c.step(motion(), Observation(T_map_base=np.array([19.7, 10.0, 0.0])))
    assert s.reset is not None
