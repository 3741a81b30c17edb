"""The per-frame limit check: no frame over the limits for any controller; it does catch one."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from freewalk.logs.rooms import load_room
from freewalk.redirect.base import Observation, Steering, UserMotion
from freewalk.redirect.limits import IMPERCEPTIBLE, get_limits
from freewalk.redirect.registry import CONTROLLERS, make_controller
from freewalk.sim.multi import simulate_multi
from freewalk.sim.paths import make_path
from freewalk.sim.rdw import SimConfig, simulate_run

SRL_DIR = Path(__file__).resolve().parents[3] / "shared/data/rdw/openrdw-srlnet"


def _fake_srl(width_m: int):  # a policy that asks for the extreme gains, alternating
    state = {"k": 0}

    def policy(x: np.ndarray) -> np.ndarray:
        state["k"] += 1
        return np.array([1.0, 1.0, 1.0]) * (1 if state["k"] % 2 else -1)

    return policy


@pytest.mark.parametrize("limits", ["imperceptible", "dissertation"])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_keeps_to_the_limits_every_frame(name: str, limits: str) -> None:
    plan = load_room("l-shaped")
    ctrl = make_controller(name, limits, plan, srl_policy=_fake_srl)
    for seed in (0, 1):
        r = simulate_run(
            plan,
            ctrl,
            make_path("random", 60.0, seed=seed),
            config=SimConfig(laser_beams=61),
            seed=seed,
        )
        assert r.metrics["limit_violations"] == 0, (name, limits, seed)
        assert r.metrics["virtual_distance_m"] > 50.0


def test_multi_walker_runs_keep_to_the_limits_too() -> None:
    plan = load_room("square-10")
    for name in ("apf-bachmann", "lookahead", "potential-field", "s2c"):
        ctrls = [make_controller(name, "imperceptible", plan) for _ in range(3)]
        r = simulate_multi(
            plan,
            ctrls,
            [make_path("random", 40.0, seed=k) for k in range(3)],
            config=SimConfig(laser_beams=61),
        )
        assert sum(m["limit_violations"] for m in r.walkers) == 0, name


class _TooFast:
    """Injects 20 deg/s whatever the motion: above 15 deg/s walking and 1 deg/s standing."""

    name = "too-fast"
    needs_scan = False
    needs_pose = True
    limits = IMPERCEPTIBLE

    def reset_state(self) -> None: ...

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        return Steering(np.radians(20.0))


def test_the_check_counts_a_controller_that_exceeds_the_limits() -> None:
    plan = load_room("square-20")
    r = simulate_run(plan, _TooFast(), make_path("straight", 10.0))
    assert r.metrics["limit_violations"] >= 150  # every walking frame of 10 m at 1 m/s


def test_allowance_is_the_largest_term_with_caps() -> None:
    lim = get_limits("imperceptible")
    assert lim.allowed_rate_rad_s(1.0, 0.0, 1.0) == pytest.approx(np.radians(7.639), rel=1e-3)
    assert lim.allowed_rate_rad_s(0.0, np.radians(90.0), 1.0) == pytest.approx(np.radians(30.0))
    assert lim.allowed_rate_rad_s(0.0, np.radians(90.0), -1.0) == pytest.approx(np.radians(18.0))
    assert lim.allowed_rate_rad_s(0.0, 0.0, 1.0) == pytest.approx(np.radians(1.0))
    assert lim.clamp_rate(1.0, 1.0, 0.0) == pytest.approx(np.radians(7.639), rel=1e-3)
    assert lim.clamp_rate(-1.0, 0.0, 0.0) == pytest.approx(-np.radians(1.0))
    assert lim.violation(0.0, 1.3, 1.0, 0.0)  # translation gain above 1.26
    assert not lim.violation(np.radians(7.0), 1.26, 1.0, 0.0)


@pytest.mark.skipif(not SRL_DIR.is_dir(), reason="OpenRDW SRL networks not in ../shared")
def test_srl_with_the_real_networks_keeps_to_the_limits() -> None:
    pytest.importorskip("onnxruntime")
    from freewalk.sim.srl_net import load_srl_policy

    plan = load_room("square-10")
    ctrl = make_controller(
        "srl", "imperceptible", plan, srl_policy=functools.partial(load_srl_policy, SRL_DIR)
    )
    r = simulate_run(plan, ctrl, make_path("random", 60.0, seed=3))
    assert r.metrics["limit_violations"] == 0
    assert r.metrics["injected_rotation_deg"] > 10.0  # the network does steer
