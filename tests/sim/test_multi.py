"""Several walkers in one room: people resets, contacts, the others in the laser, the CLI job."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from freewalk.apps.simulate import SimulateRequest, simulate
from freewalk.errors import ConfigError
from freewalk.logs.rooms import load_room
from freewalk.redirect.registry import make_controller
from freewalk.sim.laser import SimulatedLaser
from freewalk.sim.multi import MultiConfig, default_starts, simulate_multi
from freewalk.sim.paths import straight
from freewalk.world.raycast import cast_rays_circles

HEAD_ON = [np.array([3.0, 5.0, 0.0]), np.array([7.0, 5.0, np.pi])]


def test_two_walkers_head_on_reset_before_they_meet() -> None:
    plan = load_room("square-10")
    ctrls = [make_controller("none", "imperceptible", plan) for _ in range(2)]
    r = simulate_multi(plan, ctrls, [straight(3.0, 3.0), straight(3.0, 3.0)], starts=HEAD_ON)
    assert r.contacts == 0
    assert all(m["person_resets"] == 1 for m in r.walkers)
    assert 0.5 < r.min_separation_m <= 1.0


def test_without_the_person_trigger_they_touch_and_it_is_counted() -> None:
    plan = load_room("square-10")
    ctrls = [make_controller("none", "imperceptible", plan) for _ in range(2)]
    r = simulate_multi(
        plan,
        ctrls,
        [straight(3.0, 3.0), straight(3.0, 3.0)],
        starts=HEAD_ON,
        multi=MultiConfig(person_trigger_m=0.0),
    )
    assert r.contacts == 1 and r.min_separation_m < 0.5


def test_the_laser_sees_the_other_people_as_cylinders() -> None:
    plan = load_room("square-10")
    laser = SimulatedLaser(plan)
    r = laser.true_ranges([5.0, 5.0, 0.0], circles=np.array([[7.0, 5.0, 0.25]]))
    assert r[540] == pytest.approx(1.75)  # straight ahead: the person's near side
    assert r[0] == pytest.approx(laser.true_ranges([5.0, 5.0, 0.0])[0])
    d = cast_rays_circles(
        np.zeros(2), np.array([[0.0, 1.0], [1.0, 0.0]]), np.array([[0.0, 3.0, 0.5]])
    )
    assert d[0] == pytest.approx(2.5) and np.isinf(d[1])


def test_default_starts_are_inside_and_apart() -> None:
    plan = load_room("square-10")
    s = default_starts(plan, 4)
    assert all(plan.contains(p[:2])[0] for p in s)
    assert min(np.hypot(*(a[:2] - b[:2])) for i, a in enumerate(s) for b in s[i + 1 :]) > 2.0


def test_each_walker_needs_its_own_controller() -> None:
    plan = load_room("square-10")
    c = make_controller("none", "imperceptible", plan)
    with pytest.raises(ConfigError, match="own controller"):
        simulate_multi(plan, [c, c], [straight(3.0), straight(3.0)])


def test_simulate_job_with_walkers_reports_contacts_per_walker() -> None:
    out = simulate(
        SimulateRequest(
            "square-10", "apf-bachmann", "imperceptible", length_m=40.0, walkers=3, beams=61
        )
    )
    s = out.report["summary"]
    assert out.report["walkers"] == 3 and s["runs"] == 3
    assert s["contacts"] == 0 and s["limit_violations"] == 0
    assert len(out.results) == 3


def test_cli_walkers_and_ring(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from typer.testing import CliRunner

    from freewalk.cli import app, main

    out = tmp_path / "m.json"
    res = CliRunner().invoke(
        app,
        [
            "simulate",
            "--room",
            "square-10",
            "--controller",
            "potential-field",
            "--walkers",
            "2",
            "--range-sensor",
            "ultrasonic",
            "--length-m",
            "30",
            "--json",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "contacts between walkers" in res.output
    rep = json.loads(out.read_text())
    assert rep["walkers"] == 2 and rep["range_sensor"] == "ultrasonic"
    assert len(rep["runs"][0]["walkers"]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--room", "square-10", "--controller", "none", "--range-sensor", "sonar"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--range-sensor" in err and "sonar" in err
