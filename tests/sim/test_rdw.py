"""The simulation loop: metrics on constructed runs, resets, the laser controller, bad starts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.errors import RoomError
from freewalk.logs.rooms import load_room
from freewalk.redirect.registry import make_controller
from freewalk.sim.paths import make_path, straight
from freewalk.sim.rdw import SimConfig, ci95, simulate_run, summarize


def test_straight_walk_with_no_redirection_and_one_reset() -> None:
    # A 20 x 4 m room, start at x = 2 facing +x, 30 m straight: the walker meets the
    # 0.5 m buffer at x = 19.5 (17.5 m), turns 2:1, then walks 12.5 m back.
    plan = load_room("rect-20x4")
    r = simulate_run(
        plan,
        make_controller("none", "dissertation", plan),
        straight(30.0, 30.0),
        start=np.array([2.0, 2.0, 0.0]),
    )
    m = r.metrics
    assert m["completed"]
    assert m["resets"] == 1 and m["forced_resets"] == 0
    assert m["virtual_distance_m"] == pytest.approx(30.0, abs=0.06)
    assert m["real_distance_m"] == pytest.approx(30.0, abs=0.06)
    assert m["mean_virtual_distance_between_resets_m"] == pytest.approx(15.0, abs=0.05)
    assert m["min_wall_distance_m"] == pytest.approx(0.5, abs=0.06)
    assert m["time_in_resets_s"] == pytest.approx(2.0, abs=0.06)  # 180 deg at 90 deg/s
    assert m["injected_rotation_deg"] == 0.0
    assert m["reset_rotation_deg"] == pytest.approx(180.0, abs=1.0)
    assert r.real_xy[:, 0].max() == pytest.approx(19.5, abs=0.06)
    assert r.virtual_xy[-1] == pytest.approx([32.0, 2.0], abs=0.1)  # virtual path goes on
    assert m["virtual_max_beyond_walls_m"] == pytest.approx(12.0, abs=0.1)


def test_redirection_bends_the_real_path_toward_the_centre() -> None:
    plan = load_room("square-20")
    r = simulate_run(
        plan,
        make_controller("original", "dissertation", plan),
        straight(12.0),
        start=np.array([10.0, 3.0, 0.0]),
    )
    assert r.real_xy[-1, 1] > 6.0  # steered left, toward the centre
    assert abs(r.virtual_xy[-1, 1] - 3.0) < 0.2  # the virtual path stays straight
    assert r.metrics["injected_rotation_deg"] > 30.0
    assert r.metrics["peak_injected_rate_deg_s"] == pytest.approx(13.0, abs=0.5)


def test_potential_field_through_the_simulated_laser() -> None:
    plan = load_room("rect-40x10")
    ctrl = make_controller("potential-field", "dissertation", plan)
    r = simulate_run(
        plan,
        ctrl,
        straight(10.0),
        start=np.array([5.0, 1.5, 0.0]),
        config=SimConfig(laser_beams=271),
    )
    assert r.metrics["faults"] == {}
    assert r.real_xy[-1, 1] > 3.0  # wall on the right at 1.5 m: steered left


def test_runs_are_deterministic() -> None:
    plan = load_room("square-10")
    a = simulate_run(
        plan, make_controller("s2c", "imperceptible", plan), make_path("random", 60.0, seed=3)
    )
    b = simulate_run(
        plan, make_controller("s2c", "imperceptible", plan), make_path("random", 60.0, seed=3)
    )
    assert a.metrics == b.metrics


def test_start_outside_the_room_is_an_error() -> None:
    plan = load_room("l-shaped")
    with pytest.raises(RoomError, match="outside the walkable area"):
        simulate_run(
            plan,
            make_controller("s2c", "imperceptible", plan),
            straight(5.0),
            start=np.array([15.0, 15.0, 0.0]),
        )


def test_summary_and_interval() -> None:
    runs = [
        {
            "virtual_distance_m": v,
            "real_distance_m": v,
            "resets": k,
            "resets_per_100m": k,
            "mean_virtual_distance_between_resets_m": v / (k + 1),
            "min_wall_distance_m": w,
            "mean_wall_distance_m": 1.0,
            "injected_rotation_deg": 0.0,
            "peak_injected_rate_deg_s": 0.0,
            "time_in_resets_s": 0.0,
            "forced_resets": 0,
        }
        for v, k, w in ((100.0, 1, 0.5), (100.0, 3, 0.4))
    ]
    s = summarize(runs)
    assert s["resets"] == 2.0 and s["min_wall_distance_m"] == 0.4
    assert s["resets_ci95"] == pytest.approx(12.706 * 1.0, rel=1e-3)  # t(0.975, 1) x s / sqrt 2
    assert ci95(np.array([1.0])) == 0.0
    assert math.isfinite(s["mean_virtual_distance_between_resets_m"])


def test_furnished_rooms_keep_the_walker_out_of_the_furniture() -> None:
    for name in ("square-10-furnished", "l-shaped-furnished"):
        plan = load_room(name)
        assert plan.obstacles
        ctrl = make_controller("apf-messinger", "imperceptible", plan)
        r = simulate_run(plan, ctrl, make_path("random", 80.0, seed=2))
        assert r.metrics["forced_resets"] == 0
        assert plan.contains(r.real_xy).all()
        assert r.metrics["min_wall_distance_m"] > 0.3
