"""SRL: state scaling, network choice, gain mapping, query timing and history resets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.errors import ConfigError
from freewalk.redirect.base import Observation, RoomBoundary
from freewalk.redirect.limits import get_limits
from freewalk.redirect.registry import make_controller
from freewalk.redirect.srl import SrlController, srl_network_width, srl_state
from freewalk.sim.srl_net import load_srl_policy
from tests.redirect.helpers import motion


def _room(w: float, h: float) -> RoomBoundary:
    return RoomBoundary.from_polygon(np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=float))


def test_state_is_scaled_to_the_unit_box() -> None:
    assert srl_state(np.array([2.5, 10.0]), math.pi / 2, _room(10, 20)) == pytest.approx(
        (0.25, 0.5, 0.75)
    )
    assert srl_state(np.array([0.0, 0.0]), -math.pi, _room(10, 20))[2] == pytest.approx(0.0)


def test_network_width_is_the_nearest_to_the_mean_side() -> None:
    assert srl_network_width(_room(5, 5)) == 10
    assert srl_network_width(_room(48, 15)) == 30
    assert srl_network_width(_room(28, 41)) == 30
    assert srl_network_width(_room(60, 60)) == 50


class _Const:
    def __init__(self, a: list[float]) -> None:
        self.a = np.array(a)
        self.inputs: list[np.ndarray] = []

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.inputs.append(x.copy())
        return self.a


def test_extreme_actions_map_to_the_limits() -> None:
    room, lim = _room(10, 10), get_limits("imperceptible")
    obs = Observation(T_map_base=np.array([5.0, 5.0, 0.0]))
    hi = SrlController(lim, _Const([1, 1, 1]), room).step(motion(1.0, 0.0, 0.0), obs)
    lo = SrlController(lim, _Const([-1, -1, -1]), room).step(motion(1.0, 0.0, 0.0), obs)
    assert hi.translation_gain == pytest.approx(1.26) and lo.translation_gain == pytest.approx(0.86)
    assert hi.injected_yaw_rate_rad_s == pytest.approx(1.0 / 7.5)  # +1/R at 1 m/s
    assert lo.injected_yaw_rate_rad_s == pytest.approx(-1.0 / 7.5)
    turn = SrlController(lim, _Const([0, 1, 0]), room).step(motion(0.0, 60.0, 0.0), obs)
    assert turn.injected_yaw_rate_rad_s == pytest.approx(0.49 * math.radians(60.0))


def test_network_runs_every_third_of_a_second_on_ten_states() -> None:
    pol = _Const([0, 0, 0])
    c = SrlController(get_limits("imperceptible"), pol, _room(10, 10))
    for i in range(60):  # 3 s at 20 Hz
        c.step(motion(1.0, 0.0, 0.0), Observation(T_map_base=np.array([2.0 + 0.05 * i, 5.0, 0.0])))
    assert 9 <= len(pol.inputs) <= 10
    assert pol.inputs[0].shape == (30,)
    assert np.allclose(pol.inputs[0].reshape(10, 3), pol.inputs[0][:3])  # the start: 10 copies
    assert not np.allclose(pol.inputs[-1].reshape(10, 3), pol.inputs[-1][:3])


def test_missing_networks_name_the_option_and_the_extra(tmp_path: object) -> None:
    with pytest.raises(ConfigError, match="srl-models"):
        make_controller("srl", "imperceptible", _room(10, 10))
    with pytest.raises(ConfigError, match=r"SRLNet_10\.onnx"):
        load_srl_policy(str(tmp_path), 10)
