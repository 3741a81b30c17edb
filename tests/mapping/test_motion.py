"""The velocity prior: predictions scale with time, implausible motions are clamped."""

import numpy as np

from freewalk.mapping.motion import VelocityPrior, clamp_motion


def test_prediction_scales_with_the_time_between_scans() -> None:
    prior = VelocityPrior(time_constant_s=0.0)  # no filtering: plain constant velocity
    prior.moved(np.zeros(3), np.zeros(3), 0.0)
    prior.moved(np.zeros(3), np.array([0.13, 0.0, 0.0]), 0.1)  # 1.3 m/s forward
    np.testing.assert_allclose(prior.velocity, [1.3, 0.0, 0.0])
    np.testing.assert_allclose(prior.predict([0.13, 0.0, 0.0], 0.3), [0.39, 0.0, 0.0])
    np.testing.assert_allclose(prior.predict([0.13, 0.0, 0.0]), [0.26, 0.0, 0.0])


def test_filter_gain_follows_the_time_constant() -> None:
    prior = VelocityPrior(time_constant_s=0.5)
    prior.moved(np.zeros(3), np.zeros(3), 0.0)
    prior.moved(np.zeros(3), np.array([0.025, 0.0, 0.0]), 0.025)  # 1 m/s over 25 ms
    assert abs(prior.velocity[0] - (1 - np.exp(-0.05))) < 1e-12


def test_clamp_to_a_person() -> None:
    m = clamp_motion([3.0, 4.0, 2.0], 0.5, max_speed_m_s=3.0, max_turn_rad_s=4.0)
    np.testing.assert_allclose(m, [0.9, 1.2, 2.0])
    assert np.allclose(clamp_motion([1.0, 0.0, 9.0], 0.1), [0.3, 0.0, 0.4])
    assert np.allclose(clamp_motion([1.0, 1.0, 1.0], 0.0), 0.0)
