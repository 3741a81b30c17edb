"""Virtual worlds with walls: walks that stay inside them, placement, and ARC reading them."""

from __future__ import annotations

import numpy as np
import pytest

from freewalk.errors import ConfigError
from freewalk.logs.rooms import load_room
from freewalk.redirect.registry import make_controller
from freewalk.sim.rdw import simulate_run
from freewalk.sim.virtual_worlds import (
    VIRTUAL_WORLDS,
    make_virtual_world,
    place_world,
    random_walk_inside,
)


@pytest.mark.parametrize("name", [w for w in VIRTUAL_WORLDS if w != "open"])
def test_walks_never_cross_the_walls(name: str) -> None:
    world = make_virtual_world(name)
    assert world is not None
    p = random_walk_inside(world, 150.0, seed=4)
    assert p.length_m == pytest.approx(150.0)
    wp = p.waypoints_xy
    t = np.linspace(0.0, 1.0, 20)[:, None, None]
    pts = (wp[:-1][None] + t * (wp[1:] - wp[:-1])[None]).reshape(-1, 2)
    assert world.contains(pts).all()
    assert world.distance_to_boundary(wp).min() >= 0.3 - 1e-9


def test_open_is_no_world_and_unknown_names_are_refused() -> None:
    assert make_virtual_world("open") is None
    with pytest.raises(ConfigError, match="apartment"):
        make_virtual_world("castle")


def test_placing_a_world_moves_it_with_the_start() -> None:
    world = make_virtual_world("office")
    assert world is not None
    placed = place_world(world, np.array([5.0, 5.0, np.pi / 2]))
    assert placed.contains(np.array([[5.0, 6.0]]))[0]
    assert placed.walls[0] == pytest.approx([5.0 + 10.0, 5.0 - 2.0])


def test_arc_reads_the_virtual_walls() -> None:
    plan = load_room("square-10")
    world = make_virtual_world("apartment")
    path = random_walk_inside(world, 60.0, seed=1)
    a = simulate_run(plan, make_controller("arc", "imperceptible", plan), path, virtual_world=world)
    b = simulate_run(plan, make_controller("arc", "imperceptible", plan), path)
    assert a.metrics["limit_violations"] == 0
    assert a.metrics["injected_rotation_deg"] != pytest.approx(b.metrics["injected_rotation_deg"])
