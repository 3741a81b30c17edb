"""Limits presets: the dissertation's gains and the imperceptible thresholds."""

from __future__ import annotations

import math

import pytest

from freewalk.errors import ConfigError
from freewalk.redirect.limits import DISSERTATION, IMPERCEPTIBLE, get_limits


def test_presets() -> None:
    assert DISSERTATION.curvature_radius_m == pytest.approx(4.407, abs=1e-3)  # 13 deg/m
    assert IMPERCEPTIBLE.curvature_radius_m == pytest.approx(7.5)
    assert math.degrees(DISSERTATION.walking_rate_rad_s(2.0)) == pytest.approx(26.0)  # no cap
    assert math.degrees(IMPERCEPTIBLE.walking_rate_rad_s(2.0)) == pytest.approx(15.0)
    w = math.radians(100.0)
    assert math.degrees(DISSERTATION.turning_rate_rad_s(w, 1.0)) == pytest.approx(20.0)
    assert math.degrees(IMPERCEPTIBLE.turning_rate_rad_s(w, 1.0)) == pytest.approx(30.0)
    assert math.degrees(IMPERCEPTIBLE.turning_rate_rad_s(w, -1.0)) == pytest.approx(20.0)


def test_get_limits() -> None:
    assert get_limits("imperceptible") is IMPERCEPTIBLE
    assert get_limits(DISSERTATION) is DISSERTATION
    with pytest.raises(ConfigError, match="unknown limits preset"):
        get_limits("loose")
