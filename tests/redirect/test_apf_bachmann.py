"""Multi-user APF (Bachmann et al. 2019): the force, the user term, APF-R and the limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.redirect.apf_bachmann import BachmannApfController, person_ahead
from freewalk.redirect.base import Observation, RoomBoundary
from freewalk.redirect.limits import get_limits
from tests.redirect.helpers import motion

ROOM = RoomBoundary.from_polygon(np.array([[0, 0], [10, 0], [10, 10], [0, 10]], dtype=float))


def test_force_points_away_from_the_nearest_wall_and_cancels_at_the_centre() -> None:
    c = BachmannApfController(get_limits("imperceptible"), ROOM)
    f = c.force(np.array([1.0, 5.0]), 0.0, ROOM, Observation())
    assert f[0] > 0.0 and abs(f[1]) < 1e-9
    assert np.linalg.norm(c.force(np.array([5.0, 5.0]), 0.0, ROOM, Observation())) < 1e-9


def test_an_approaching_user_pushes_and_a_departing_one_does_not() -> None:
    c = BachmannApfController(get_limits("imperceptible"), ROOM)
    xy = np.array([5.0, 5.0])
    near = Observation(others_xy=np.array([[7.0, 5.0]]), others_velocity_xy=np.array([[-1.0, 0.0]]))
    away = Observation(others_xy=np.array([[7.0, 5.0]]), others_velocity_xy=np.array([[1.0, 0.0]]))
    f_near = c.force(xy, 0.0, ROOM, near)  # both heading at each other: kappa = 1
    f_away = c.force(xy, math.pi, ROOM, away)  # both heading apart: kappa = 0
    assert f_near[0] < -1.0
    assert abs(f_away[0]) < 1e-9


def test_person_ahead_and_apf_r_reset() -> None:
    assert person_ahead(np.array([0.0, 0.0]), 0.0, np.array([[0.8, 0.1]]), 1.0) is not None
    assert person_ahead(np.array([0.0, 0.0]), 0.0, np.array([[-0.8, 0.0]]), 1.0) is None
    c = BachmannApfController(get_limits("imperceptible"), ROOM)
    obs = Observation(
        T_map_base=np.array([5.0, 5.0, 0.0]),
        others_xy=np.array([[5.7, 5.0]]),
        others_velocity_xy=np.zeros((1, 2)),
    )
    st = c.step(motion(1.0, 0.0, heading=0.0), obs)
    assert st.reset is not None and st.reset.kind == "apf-r"
    assert math.cos(st.reset.turn_rad) < 0.0


def test_rates_stay_within_the_allowance() -> None:
    lim = get_limits("imperceptible")
    c = BachmannApfController(lim, ROOM)
    st = c.step(
        motion(1.0, 0.0, heading=math.pi / 2),
        Observation(T_map_base=np.array([0.8, 5.0, math.pi / 2])),
    )
    assert abs(st.injected_yaw_rate_rad_s) == pytest.approx(lim.allowed_rate_rad_s(1.0, 0.0, -1.0))
    assert st.injected_yaw_rate_rad_s < 0.0  # wall on the left: steer right (toward F)
