"""The scripted carrier: loops and random walks inside the room, at walking speed."""

import numpy as np
import pytest

from freewalk.errors import ConfigError
from freewalk.logs.rooms import load_room
from freewalk.sim.carrier import loop_path, simulate_walk
from freewalk.sim.laser import LaserConfig


def test_court_loop_is_100_m_and_inside() -> None:
    plan = load_room("court")
    s = np.linspace(0.0, 100.0, 4001)
    xy, _th = loop_path(plan, 100.0, 1.0, s)
    assert np.sum(np.hypot(*np.diff(xy, axis=0).T)) == pytest.approx(100.0, rel=1e-3)
    assert plan.contains(xy).all()
    assert np.hypot(*(xy[0] - xy[-1])) < 1e-6  # one closed lap


@pytest.mark.parametrize(
    ("room", "kind"), [("hive", "loop"), ("office", "random"), ("l-shaped", "random")]
)
def test_walk_has_truth_and_scans_at_40_hz(room: str, kind: str) -> None:
    plan = load_room(room)
    log = simulate_walk(plan, kind, 10.0, seed=1)
    gt = log.ground_truth
    assert gt is not None and len(gt) == len(log.scans)
    assert np.allclose(np.diff(gt.t_s), 0.025)
    speed = np.hypot(*np.diff(gt.positions_xy, axis=0).T) / 0.025
    assert 1.1 < np.median(speed) < 1.5
    assert plan.contains(gt.positions_xy).all()
    assert log.scans[0].n_beams == 1081


def test_deterministic_and_skew() -> None:
    plan = load_room("square-10")
    a = simulate_walk(plan, "random", 3.0, seed=4)
    b = simulate_walk(plan, "random", 3.0, seed=4)
    assert a.scans[10] == b.scans[10]
    skew = simulate_walk(plan, "loop", 2.0, seed=4, laser_config=LaserConfig(skew=True))
    assert len(skew.scans) == len(simulate_walk(plan, "loop", 2.0, seed=4).scans)


def test_bad_arguments() -> None:
    plan = load_room("square-10")
    with pytest.raises(ConfigError):
        simulate_walk(plan, "jog", 3.0)
    with pytest.raises(ConfigError):
        simulate_walk(plan, "loop", -1.0)
    with pytest.raises(ConfigError, match="no loop fits"):
        simulate_walk(load_room("office"), "loop", 10.0)
