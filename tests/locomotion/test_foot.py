"""The foot mechanism (eq. 5.1, 5.3-5.10) in our ENU/FLU frames."""

from __future__ import annotations

import math

import pytest

from freewalk.errors import ConfigError
from freewalk.locomotion.foot import DIRECTIONS, FootConfig, FootState, foot_step, swing_signs

G = 9.80665
DT = 0.005
CFG = FootConfig()


def _qz(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def _stance(s: FootState, yaw: float, n: int = 1, cfg: FootConfig = CFG) -> FootState:
    for _ in range(n):
        s = foot_step(s, _qz(yaw), (0.0, 0.0, 0.0), (0.0, 0.0, G), DT, True, cfg)
    return s


@pytest.mark.parametrize(
    ("wx", "wy", "name", "sx", "sy"),
    [
        (0.1, 2.0, "forward", 1, 0),  # FLU omega_y > 0: nose down = a forward step
        (0.1, -2.0, "backward", -1, 0),
        (2.0, 0.1, "right", 0, -1),  # omega_x > 0: right edge down = a step right (-y)
        (-2.0, 0.1, "left", 0, 1),
        (1.5, 2.0, "forward", 1, -1),  # diagonal: both axes constrained
    ],
)
def test_step_direction_signs(wx: float, wy: float, name: str, sx: int, sy: int) -> None:
    got_x, got_y, d = swing_signs(wx, wy, CFG.minor_axis_ratio)
    assert (DIRECTIONS[d], got_x, got_y) == (name, sx, sy)


def test_stance_yaw_follows_the_foot_ccw() -> None:
    s = _stance(FootState(), 0.0)
    s = _stance(s, math.radians(1.0), 1)  # within 600 deg/s * 5 ms = 3 deg
    assert math.degrees(s.body_yaw_rad) == pytest.approx(1.0)


def test_600_deg_s_clamp_carry_and_drop() -> None:
    s = _stance(FootState(), 0.0)
    s1 = _stance(s, math.radians(90.0), 1)
    assert math.degrees(s1.body_yaw_rad) == pytest.approx(600.0 * DT)  # clamped to 3 deg
    s2 = _stance(s1, math.radians(90.0), 40)  # carry: catches up
    assert math.degrees(s2.body_yaw_rad) == pytest.approx(90.0)
    drop = FootConfig(yaw_clamp="drop")
    d = _stance(_stance(FootState(), 0.0, 1, drop), math.radians(90.0), 40, drop)
    assert math.degrees(d.body_yaw_rad) == pytest.approx(3.0)  # excess dropped


def _swing(
    s: FootState,
    yaw: float,
    accels: list[tuple[float, float, float]],
    gyro: tuple[float, float, float],
    cfg: FootConfig = CFG,
) -> FootState:
    for a in accels:
        s = foot_step(s, _qz(yaw), gyro, a, DT, False, cfg)
    return s


def _pulse(ax: float, ay: float, n: int = 40) -> list[tuple[float, float, float]]:
    """Accelerate then decelerate: net move ax * (n/2 * DT)^2 along (ax, ay)."""
    h = n // 2
    return [(ax, ay, G)] * h + [(-ax, -ay, G)] * h


def test_swing_moves_forward_in_the_users_frame() -> None:
    # the foot faces ENU +y (yaw 90 deg); the body faces its initial direction (D = 0)
    s = _stance(FootState(), math.pi / 2)
    s = _swing(s, math.pi / 2, _pulse(2.0, 0.0), (0.0, 3.0, 0.0))  # body-x accel
    assert s.x_m == pytest.approx(2.0 * (20 * DT) ** 2, rel=0.05)  # forward = virtual +x
    assert abs(s.y_m) < 1e-9
    assert DIRECTIONS[s.direction] == "forward" and s.n_steps == 1


def test_gravity_does_not_leak_when_level() -> None:
    s = _stance(FootState(), 0.3)
    s = _swing(s, 0.3, [(0.0, 0.0, G)] * 40, (0.0, 3.0, 0.0))
    assert abs(s.x_m) < 1e-12 and abs(s.y_m) < 1e-12


def test_opposite_signed_drift_is_removed() -> None:
    s0 = _stance(FootState(), 0.0)
    # a backward-moving acceleration during a swing that started as a forward step
    fwd = _swing(s0, 0.0, _pulse(-2.0, 0.0), (0.0, 3.0, 0.0))
    assert fwd.x_m == 0.0
    free = _swing(s0, 0.0, _pulse(-2.0, 0.0), (0.0, 3.0, 0.0), FootConfig(constrain_signs=False))
    assert free.x_m < -0.01
    # side step to the right (omega_x > 0): a move to the left (+y) is dropped
    right = _swing(s0, 0.0, _pulse(0.0, 2.0), (3.0, 0.0, 0.0))
    assert right.y_m == 0.0 and DIRECTIONS[right.direction] == "right"
    right_ok = _swing(s0, 0.0, _pulse(0.0, -2.0), (3.0, 0.0, 0.0))
    assert right_ok.y_m < -0.01


def test_swing_is_rotated_by_the_virtual_facing() -> None:
    s = _stance(FootState(), 0.0)
    s = s._replace(body_yaw_rad=math.pi / 2)
    s = _swing(s, 0.0, _pulse(2.0, 0.0), (0.0, 3.0, 0.0))
    assert s.y_m > 0.01 and abs(s.x_m) < 1e-9


def test_direction_waits_for_a_clear_rotation() -> None:
    s = _stance(FootState(), 0.0)
    s = foot_step(s, _qz(0.0), (0.0, 0.0, 0.0), (0.0, 0.0, G), DT, False, CFG)
    assert s.direction == 0 and s.in_swing
    s = foot_step(s, _qz(0.0), (0.0, -2.0, 0.0), (0.0, 0.0, G), DT, False, CFG)
    assert DIRECTIONS[s.direction] == "backward"


def test_no_stance_yet_means_no_motion_and_gaps_integrate_nothing() -> None:
    s = _swing(FootState(), 0.0, _pulse(2.0, 0.0), (0.0, 3.0, 0.0))
    assert s.x_m == 0.0 and s.n_steps == 0
    s = _stance(FootState(), 0.0)
    s = foot_step(s, _qz(0.0), (0.0, 3.0, 0.0), (5.0, 0.0, G), 1.0, False, CFG)  # a gap
    assert s.vx == 0.0 and s.x_m == 0.0


@pytest.mark.parametrize(
    "bad",
    [
        FootConfig(yaw_clamp="x"),
        FootConfig(swing_yaw="end"),
        FootConfig(yaw_rate_limit_deg_s=0.0),
        FootConfig(max_dt_s=0),
    ],
)
def test_bad_config(bad: FootConfig) -> None:
    with pytest.raises(ConfigError):
        bad.validated()


def test_drift_learning_removes_a_constant_swing_bias() -> None:
    """Off by default; on, a constant accel bias is learned from the end-of-swing velocity."""
    bias = -0.5
    swing = [(a + bias, b, c) for a, b, c in _pulse(2.0, 0.0)]

    def walk(cfg: FootConfig, n: int = 12) -> list[float]:
        s = _stance(FootState(), 0.0, 1, cfg)
        moves = []
        for _ in range(n):
            x0 = s.x_m
            s = _swing(s, 0.0, swing, (0.0, 3.0, 0.0), cfg)
            s = _stance(s, 0.0, 5, cfg)
            moves.append(s.x_m - x0)
        return moves

    true = 2.0 * (20 * DT) ** 2
    plain = walk(FootConfig(constrain_signs=False))
    learned = walk(FootConfig(constrain_signs=False, drift_learning_rate=0.5))
    assert plain[-1] == pytest.approx(plain[0]) and abs(plain[-1] - true) > 0.3 * true
    assert abs(learned[-1] - true) < 0.05 * true
    with pytest.raises(ConfigError):
        FootConfig(drift_learning_rate=2.0).validated()


def _running_turns(cfg: FootConfig, strides: int = 12, turn_deg: float = -70.0) -> FootState:
    """Short stances (2 samples, 10 ms) and 0.3 s swings, the foot turning by turn_deg in each
    swing: running round a tight circle, as on the motion-capture walks."""
    s = _stance(FootState(), 0.0, 20, cfg)
    yaw = 0.0
    for _ in range(strides):
        n = 60
        for k in range(n):
            y = yaw + math.radians(turn_deg) * (k + 1) / n
            s = foot_step(s, _qz(y), (0.0, 3.0, 0.0), (0.0, 0.0, G), DT, False, cfg)
        yaw += math.radians(turn_deg)
        s = _stance(s, yaw, 2, cfg)
    return s


def test_running_turns_reach_the_body_without_flipping() -> None:
    """A stance of 10 ms lets through 6 deg at 600 deg/s; the rest of each 70 deg stride turn
    is carried through the next swing, always the way the foot turned, and unwrapped (a
    backlog over 180 deg used to wrap and turn the body the other way)."""
    s = _running_turns(CFG)
    true_turn = -70.0 * 12
    # each swing lets D catch up with the stance before it (70 deg take ~117 ms); the last
    # stride's turn is 6 deg in after its 10 ms stance
    assert math.degrees(s.body_yaw_rad) == pytest.approx(true_turn + 64.0, abs=0.5)
    s = _stance(s, math.radians(true_turn), 40)  # standing: the rest follows
    assert math.degrees(s.body_yaw_rad) == pytest.approx(true_turn, abs=7.0)
    assert math.degrees(s.yaw_unwrapped_rad) == pytest.approx(true_turn)
    # the literal reading loses most of every turn
    drop = _running_turns(FootConfig(yaw_clamp="drop"))
    drop = _stance(drop, math.radians(true_turn), 40, FootConfig(yaw_clamp="drop"))
    assert abs(math.degrees(drop.body_yaw_rad)) < 0.2 * abs(true_turn)


def test_body_yaw_never_turns_against_a_steady_turn() -> None:
    cfg = CFG
    s = _stance(FootState(), 0.0, 5, cfg)
    prev = s.body_yaw_rad
    yaw = 0.0
    for _ in range(10):  # 100 deg per swing, one stance sample each: a growing backlog
        for k in range(40):
            s = foot_step(
                s,
                _qz(yaw + math.radians(100.0) * (k + 1) / 40),
                (0, 3, 0),
                (0, 0, G),
                0.001,
                False,
                cfg,
            )
            assert s.body_yaw_rad >= prev - 1e-12
            prev = s.body_yaw_rad
        yaw += math.radians(100.0)
        s = foot_step(s, _qz(yaw), (0.0, 0.0, 0.0), (0.0, 0.0, G), 0.001, True, cfg)
        assert s.body_yaw_rad >= prev - 1e-12
        prev = s.body_yaw_rad
    assert s.yaw_target_rad - s.yaw_ref_rad > math.pi  # the backlog is over 180 deg, unwrapped
