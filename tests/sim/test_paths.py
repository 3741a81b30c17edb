"""Virtual paths: lengths, segment and turn distributions, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from freewalk.errors import ConfigError
from freewalk.sim.paths import PATHS, make_path, random_turns, straight


def test_random_turns_protocol() -> None:
    p = random_turns(400.0, seed=7)
    assert p.length_m == pytest.approx(400.0)
    d = np.diff(p.waypoints_xy, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    assert np.all(seg[:-1] >= 2.0) and np.all(seg <= 8.0)
    assert np.allclose(p.waypoints_xy[0], 0.0)
    assert d[0, 1] == pytest.approx(0.0)  # first segment along +x
    headings = np.arctan2(d[:, 1], d[:, 0])
    turns = np.angle(np.exp(1j * np.diff(headings)))
    assert np.abs(turns).max() > np.radians(150)  # U(-180, 180) reaches far
    assert np.allclose(random_turns(400.0, seed=7).waypoints_xy, p.waypoints_xy)
    assert not np.allclose(random_turns(400.0, seed=8).waypoints_xy[:5], p.waypoints_xy[:5])


def test_straight_and_named_paths() -> None:
    s = straight(1000.0)
    assert s.length_m == pytest.approx(1000.0)
    assert np.allclose(s.waypoints_xy[:, 1], 0.0)
    for kind in PATHS:
        assert make_path(kind, seed=1).length_m > 50.0
    assert make_path("walk-randomly", 120.0).length_m == pytest.approx(120.0)


@pytest.mark.parametrize("bad", [0.0, -5.0])
def test_bad_lengths(bad: float) -> None:
    with pytest.raises(ConfigError):
        make_path("random", bad)
    with pytest.raises(ConfigError):
        make_path("straight", bad)


def test_unknown_path() -> None:
    with pytest.raises(ConfigError, match="unknown path"):
        make_path("zigzag")
