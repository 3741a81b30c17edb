"""The ultrasonic ring: nearest echo in the cone, sequential firing, held readings, its rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.logs.rooms import load_room
from freewalk.redirect.registry import make_controller
from freewalk.sim.paths import make_path
from freewalk.sim.rdw import SimConfig, simulate_run
from freewalk.sim.ultrasonic import UltrasonicConfig, UltrasonicRing


def test_each_transducer_returns_the_nearest_echo_in_its_cone() -> None:
    ring = UltrasonicRing(load_room("square-10"), UltrasonicConfig(noise_frac=0.0))
    # Transducer 4 points at +22.5 deg; from (5, 8) facing +x its cone (7.5-37.5 deg) meets
    # the north wall 2 m up at 2 / sin(37.5 deg) = 3.29 m and the east wall 5 m on.
    assert ring.nearest_echo(np.array([5.0, 8.0, 0.0]), 4) == pytest.approx(
        2.0 / math.sin(math.radians(37.5)), rel=1e-6
    )
    # From the centre the nearest point in the cone is on its 7.5-deg edge: 5 / cos(7.5 deg).
    assert ring.nearest_echo(np.array([5.0, 5.0, 0.0]), 4) == pytest.approx(
        5.0 / math.cos(math.radians(7.5)), rel=1e-6
    )
    # Beyond the 7 m range: no echo (+inf); the laser would see 15 m.
    big = UltrasonicRing(load_room("square-20"), UltrasonicConfig(noise_frac=0.0))
    assert big.nearest_echo(np.array([10.0, 10.0, 0.0]), 4) == math.inf


def test_cycle_time_grows_with_range_and_count() -> None:
    cfg = UltrasonicConfig()
    near, far = cfg.cycle_s(np.full(8, 1.0)), cfg.cycle_s(np.full(8, np.inf))
    assert near == pytest.approx(8 * (2.0 / 343.0 + 0.06))
    assert far == pytest.approx(8 * (14.0 / 343.0 + 0.06))
    assert UltrasonicConfig(n_transducers=16).cycle_s(np.full(16, 1.0)) > near


def test_readings_are_held_between_firings() -> None:
    ring = UltrasonicRing(load_room("square-10"), UltrasonicConfig(noise_frac=0.0))
    s0 = ring.scan(0.0, [5.0, 5.0, 0.0])
    assert ring.firings == 1 and np.isfinite(s0.ranges_m).sum() <= 1
    for t in np.arange(0.05, 1.0, 0.05):
        s = ring.scan(float(t), [5.0, 5.0, 0.0])
    assert ring.firings >= 8 and math.isfinite(ring.last_cycle_s)
    assert 0.5 < ring.last_cycle_s < 0.9
    held = s.ranges_m.copy()
    moved = ring.scan(1.0, [1.0, 1.0, 0.0])  # no transducer due yet: the old readings stay
    assert np.sum(moved.ranges_m != held) <= 1
    assert s.n_beams == 8 and s.angle_increment_rad == pytest.approx(math.radians(45.0))


def test_potential_field_runs_on_the_ring() -> None:
    plan = load_room("square-10")
    ctrl = make_controller("potential-field", "imperceptible", plan)
    r = simulate_run(
        plan, ctrl, make_path("random", 80.0, seed=2), config=SimConfig(range_sensor="ultrasonic")
    )
    assert r.metrics["virtual_distance_m"] > 75.0
    assert r.metrics["resets"] >= 1 and r.metrics["limit_violations"] == 0
