"""The head mechanism (eq. 5.11-5.20) in our ENU/FLU frames."""

from __future__ import annotations

import math

import pytest

from freewalk.errors import ConfigError
from freewalk.geometry.quaternion import q_from_euler
from freewalk.locomotion.head import HeadConfig, HeadState, head_step, quat_euler

CFG = HeadConfig()
DT = 0.01
R = math.radians


def _q(roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> tuple[float, ...]:
    return tuple(q_from_euler(R(roll), R(pitch), R(yaw)).tolist())


def _run(
    s: HeadState,
    q: tuple[float, ...],
    n: int = 1,
    d_body: float = 0.0,
    foot: float | None = None,
    stance: bool = False,
    cfg: HeadConfig = CFG,
) -> tuple[HeadState, float]:
    corr = 0.0
    for _ in range(n):
        s, c = head_step(s, q, DT, d_body, foot, stance, cfg)  # type: ignore[arg-type]
        corr += c
    return s, corr


def test_euler_signs_in_enu_flu() -> None:
    r, p, y = quat_euler(_q(10, 20, 30))  # type: ignore[arg-type]
    assert (math.degrees(r), math.degrees(p), math.degrees(y)) == pytest.approx((10, 20, 30))


def test_roll_is_direct() -> None:
    s, _ = _run(HeadState(), _q())
    s, _ = _run(s, _q(roll=25.0))
    assert math.degrees(s.roll_rad) == pytest.approx(25.0)


def test_pitch_clamp_120_and_realign_5() -> None:
    s, _ = _run(HeadState(), _q())
    s, _ = _run(s, _q(pitch=30.0))
    # 120 deg/s * 10 ms = 1.2 deg through the clamp, then 5 deg/s * 10 ms = 0.05 deg realign
    assert math.degrees(s.pitch_rad) == pytest.approx(1.25)
    s, _ = _run(s, _q(pitch=30.0), 100)  # 1 s of realignment at 5 deg/s
    assert math.degrees(s.pitch_rad) == pytest.approx(6.25)
    s, _ = _run(s, _q(pitch=30.0), 600)
    assert math.degrees(s.pitch_rad) == pytest.approx(30.0)  # ... until aligned


def test_slow_pitch_is_followed() -> None:
    s, _ = _run(HeadState(), _q())
    for k in range(1, 101):  # 50 deg/s < 120 deg/s
        s, _ = _run(s, _q(pitch=0.5 * k))
    assert math.degrees(s.pitch_rad) == pytest.approx(50.0)


def test_yaw_relative_to_the_body_ccw() -> None:
    s, _ = _run(HeadState(), _q())
    for k in range(1, 21):
        s, _ = _run(s, _q(yaw=1.0 * k))  # head turns left 20 deg, body still
    assert math.degrees(s.yaw_rel_rad) == pytest.approx(20.0)
    # body and head turn together by 10 deg: the relative yaw stays
    for k in range(1, 11):
        s, _ = _run(s, _q(yaw=20.0 + k), d_body=R(1.0))
    assert math.degrees(s.yaw_rel_rad) == pytest.approx(20.0)


def test_yaw_clamp_600() -> None:
    s, _ = _run(HeadState(), _q())
    s, _ = _run(s, _q(yaw=90.0))
    assert math.degrees(s.yaw_rel_rad) == pytest.approx(6.0)  # 600 deg/s * 10 ms


def test_discrepancy_moves_into_y_and_out_of_the_body() -> None:
    cfg = HeadConfig(boresight=False)
    s, _ = _run(HeadState(), _q(yaw=0.0), cfg=cfg)
    s = s._replace(yaw_rel_rad=R(10.0))  # virtual says 10 deg, real is 30
    s, corr = _run(s, _q(yaw=30.0), foot=0.0, stance=True, cfg=cfg)
    assert math.degrees(s.yaw_rel_rad) == pytest.approx(30.0)
    # the 6-deg clamped yaw change applied, the rest of the 20 deg discrepancy moved
    assert math.degrees(corr) == pytest.approx(-(30.0 - 16.0))
    # not in stance: no correction
    s2, corr2 = _run(HeadState(), _q(), cfg=cfg)
    s2, corr2 = _run(s2, _q(yaw=1.0), foot=50.0, stance=False, cfg=cfg)
    assert corr2 == 0.0


def test_boresight_zeros_the_sensor_offset() -> None:
    s, _ = _run(HeadState(), _q(yaw=40.0))
    s, corr = _run(s, _q(yaw=40.0), 5, foot=R(-20.0), stance=True)
    assert corr == 0.0 and s.yaw_rel_rad == pytest.approx(0.0)
    s, corr = _run(s, _q(yaw=45.0), 5, foot=R(-20.0), stance=True)
    assert math.degrees(s.yaw_rel_rad) == pytest.approx(5.0)


def test_bad_config() -> None:
    with pytest.raises(ConfigError):
        HeadConfig(pitch_rate_limit_deg_s=0).validated()
    with pytest.raises(ConfigError):
        HeadConfig(pitch_realign_deg_s=-1).validated()
