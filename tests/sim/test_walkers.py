"""Walkers: the toolkits' turn-then-walk rule and the human-like walker."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.errors import ConfigError
from freewalk.sim.walkers import HumanWalker, ToolkitWalker, make_walker, place_path


def test_toolkit_walker_turns_in_place_then_walks() -> None:
    w = ToolkitWalker()
    v, om = w.command(np.array([0.0, 0.0, 0.0]), np.array([0.0, 5.0]), 0.05)
    assert v == 0.0 and math.degrees(om) == pytest.approx(90.0)
    v, om = w.command(np.array([0.0, 0.0, math.radians(89.5)]), np.array([0.0, 5.0]), 0.05)
    assert v == pytest.approx(1.0)
    assert math.degrees(om) == pytest.approx(0.5 / 0.05)  # corrects the residual bearing
    v, _ = w.command(np.array([0.0, 4.99, math.pi / 2]), np.array([0.0, 5.0]), 0.05)
    assert v == pytest.approx(0.2)  # never overshoots the waypoint


def test_human_walker_turns_while_walking() -> None:
    w = HumanWalker()
    v, om = w.command(np.array([0.0, 0.0, 0.0]), np.array([5.0, 2.0]), 0.05)
    assert 0.5 < v < 1.0 and om > 0.0
    v, om = w.command(np.array([0.0, 0.0, 0.0]), np.array([-5.0, 0.1]), 0.05)
    assert v == 0.0 and math.degrees(om) == pytest.approx(90.0)


def test_walkers_follow_a_square() -> None:
    for walker in (ToolkitWalker(), HumanWalker()):
        wps = np.array([[5.0, 0.0], [5.0, 5.0], [0.0, 5.0], [0.0, 0.0]])
        pose = np.zeros(3)
        i, steps = 0, 0
        while i < len(wps) and steps < 2000:
            v, om = walker.command(pose, wps[i], 0.05)
            pose[2] += om * 0.05
            pose[:2] += v * 0.05 * np.array([math.cos(pose[2]), math.sin(pose[2])])
            if walker.reached(pose, wps[i]):
                i += 1
            steps += 1
        assert i == len(wps), walker.name


def test_place_path_and_names() -> None:
    p = place_path(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([2.0, 3.0, math.pi / 2]))
    assert p == pytest.approx(np.array([[2.0, 3.0], [2.0, 4.0]]))
    assert make_walker("human").name == "human"
    with pytest.raises(ConfigError):
        make_walker("robot")
