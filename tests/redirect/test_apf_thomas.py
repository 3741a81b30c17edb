"""Thomas & Rosenberg 2019 APF: the push gradient, its steering and translation gain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.logs.rooms import load_room
from freewalk.redirect.apf_thomas import push_gradient
from freewalk.redirect.base import Observation, RoomBoundary
from freewalk.redirect.registry import make_controller

from .helpers import deg, motion

ROOM = RoomBoundary.from_plan(load_room("square-10"))


def potential(xy: np.ndarray) -> float:
    from freewalk.world.raycast import point_segment_distances

    total = 0.0
    for seg in ROOM.segments:
        total += 1.0 / float(point_segment_distances(xy, seg[None, :])[0])
    return total


def test_gradient_matches_finite_differences() -> None:
    xy = np.array([2.0, 3.5])
    ng, dist, q = push_gradient(xy, ROOM.segments)
    h = 1e-6
    ex, ey = np.array([h, 0.0]), np.array([0.0, h])
    grad = np.array(
        [
            (potential(xy + ex) - potential(xy - ex)) / (2 * h),
            (potential(xy + ey) - potential(xy - ey)) / (2 * h),
        ]
    )
    assert ng == pytest.approx(-grad / np.linalg.norm(grad), abs=1e-6)
    assert dist == pytest.approx(2.0)
    assert q == pytest.approx([0.0, 3.5])


def test_steers_away_from_the_near_wall_at_the_full_rate() -> None:
    c = make_controller("apf-thomas", "imperceptible", ROOM)
    # Near the left wall (x = 1), facing +y: the gradient points +x, to the right.
    s = c.step(motion(1.0), Observation(T_map_base=np.array([1.0, 5.0, math.pi / 2])))
    assert deg(s.injected_yaw_rate_rad_s) == pytest.approx(-180 / math.pi / 7.5)
    assert s.translation_gain == 1.0


def test_translation_gain_against_the_gradient() -> None:
    c = make_controller("apf-thomas", "imperceptible", ROOM)
    s = c.step(motion(1.0), Observation(T_map_base=np.array([1.0, 5.0, math.pi])))
    assert s.translation_gain == pytest.approx(0.86)
