"""Resets: the 0.5 m trigger, the three strategies' turns, and the 360-degree world rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.errors import ConfigError
from freewalk.logs.rooms import load_room
from freewalk.redirect.base import RoomBoundary
from freewalk.redirect.resets import ResetConfig, ResetExecution, Resetter, turn_away_request

ROOM = RoomBoundary.from_plan(load_room("square-10"))


def check(kind: str, xy: list[float], heading_deg: float, gradient_deg: float | None = None):  # type: ignore[no-untyped-def]
    r = Resetter(ResetConfig(kind=kind))
    g = None if gradient_deg is None else math.radians(gradient_deg)
    return r.check_pose(np.array(xy), math.radians(heading_deg), ROOM, gradient_rad=g)


def test_trigger_only_within_the_buffer_and_heading_in() -> None:
    assert check("2:1", [9.6, 5.0], 0.0) is not None  # 0.4 m from x = 10, facing it
    assert check("2:1", [9.4, 5.0], 0.0) is None  # 0.6 m away
    assert check("2:1", [9.6, 5.0], 180.0) is None  # walking away
    assert check("2:1", [9.6, 5.0], 95.0) is None  # along / away


def test_two_one_turn_is_half_a_turn_toward_the_open_side() -> None:
    req = check("2:1", [9.6, 5.0], 20.0)  # heading into the wall, a bit left
    assert req is not None and req.kind == "2:1"
    assert req.turn_rad == pytest.approx(math.pi)  # the normal (180 deg) lies to the left
    req = check("2:1", [9.6, 5.0], -20.0)
    assert req is not None and req.turn_rad == pytest.approx(-math.pi)


def test_reset_to_center_faces_the_centre() -> None:
    req = check("reset-to-center", [9.6, 2.0], 0.0)
    assert req is not None
    to_centre = math.atan2(5.0 - 2.0, 5.0 - 9.6)
    assert req.turn_rad == pytest.approx(to_centre)


def test_reset_to_gradient_faces_the_gradient_or_the_normal() -> None:
    req = check("reset-to-gradient", [9.6, 5.0], 0.0, gradient_deg=150.0)
    assert req is not None and math.degrees(req.turn_rad) == pytest.approx(150.0)
    req = check("reset-to-gradient", [9.6, 5.0], 10.0, gradient_deg=10.0)  # into the wall
    assert req is not None and math.degrees(req.turn_rad) == pytest.approx(170.0)


def test_execution_turns_the_virtual_heading_a_full_circle() -> None:
    for req_turn in (math.pi, -math.pi, math.radians(100)):
        from freewalk.redirect.base import ResetRequest

        ex = ResetExecution(ResetRequest("x", req_turn))
        real = virtual = injected = 0.0
        while not ex.done:
            d = ex.turn_command_rad(math.radians(4.5))
            inj = ex.step(d)
            real += d
            virtual += d - inj
            injected += inj
        assert real == pytest.approx(req_turn)
        assert virtual == pytest.approx(math.copysign(2 * math.pi, req_turn))
        if abs(req_turn) == pytest.approx(math.pi):
            assert injected == pytest.approx(-req_turn)  # 2:1: as much world as real turn


def test_forced_reset_faces_away_from_the_wall() -> None:
    req = turn_away_request(np.array([9.9, 5.0]), 0.0, ROOM)
    assert abs(req.turn_rad) == pytest.approx(math.pi)


def test_unknown_reset_kind() -> None:
    with pytest.raises(ConfigError, match="unknown reset"):
        ResetConfig(kind="teleport")


def test_corner_rule_faces_out_of_the_corner() -> None:
    # Near the top-left corner of square-10, heading up (78 deg) into the top wall: a plain
    # 180 deg turn would face 258 deg, into the left wall 0.52 m away -> face away from both.
    req = check("2:1", [0.52, 9.6], 78.0)
    assert req is not None and req.reason == "corner"
    assert math.degrees(math.radians(78.0) + req.turn_rad) == pytest.approx(-45.0, abs=1.0)
    # Away from corners the 2:1 turn is the plain half turn.
    req = check("2:1", [5.0, 9.6], 80.0)
    assert req is not None and req.reason != "corner"
    assert abs(req.turn_rad) == pytest.approx(math.pi)


def test_corner_rule_from_a_scan() -> None:
    from tests.redirect.helpers import scan_from

    # A wall 0.45 m ahead and one 0.6 m on the left: face back-right, away from both.
    req = Resetter().check_scan(scan_from([0.0, 90.0], [0.45, 0.6]))
    assert req is not None and req.reason == "corner"
    assert math.degrees(req.turn_rad) == pytest.approx(-135.0)
