"""The walking-person simulator: truth consistency, signs, determinism, closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.errors import ConfigError, InputError
from freewalk.geometry.quaternion import q_angle_between, q_mul, q_normalize, q_rotate
from freewalk.sim.gait import WalkingPerson
from freewalk.sim.imu import G_M_S2
from freewalk.sim.imu_walks import SCRIPT_NAMES, SyntheticWalk, named_script, simulate_walk

DT = 1.0 / 200.0


@pytest.fixture(scope="module")
def mixed_clean() -> SyntheticWalk:
    return simulate_walk("mixed-steps", seed=3, noise=False)


def test_at_rest_accel_is_plus_g_up(mixed_clean: SyntheticWalk) -> None:
    a = mixed_clean.foot.accel_m_s2[:100]  # the script starts standing
    np.testing.assert_allclose(a, np.tile([0.0, 0.0, G_M_S2], (100, 1)), atol=1e-9)
    h = mixed_clean.head.accel_m_s2[:50]
    np.testing.assert_allclose(h[:, 2], G_M_S2, atol=1e-6)


def test_integrating_the_gyro_reproduces_the_truth(mixed_clean: SyntheticWalk) -> None:
    w = mixed_clean
    q = w.truth.foot_q[0]
    out = [q]
    for om in w.foot.gyro_rad_s[1:]:
        n = float(np.linalg.norm(om))
        dq = (
            np.r_[1.0, 0, 0, 0]
            if n < 1e-15
            else np.r_[math.cos(n * DT / 2), math.sin(n * DT / 2) * om / n]
        )
        q = q_normalize(q_mul(q, dq))
        out.append(q)
    assert float(np.max(q_angle_between(np.array(out), w.truth.foot_q))) < 1e-7


def test_stance_foot_is_still_and_reads_gravity(mixed_clean: SyntheticWalk) -> None:
    t = mixed_clean.truth
    st = t.in_stance
    runs = np.flatnonzero(np.diff(st.astype(int)) != 0)
    assert len(runs) > 20
    for a, b in zip(np.r_[0, runs + 1][::2], np.r_[runs + 1, len(st)][::2], strict=False):
        if st[a]:
            seg = t.foot_xyz_m[a:b]
            assert np.ptp(seg, axis=0).max() < 1e-9
    g_body = q_rotate(np.array([q * [1, -1, -1, -1] for q in t.foot_q[st]]), [0, 0, G_M_S2])
    np.testing.assert_allclose(mixed_clean.foot.accel_m_s2[st], g_body, atol=1e-9)
    # the first stance sample still carries the last bit of the landing rotation
    settled = st & np.r_[False, st[:-1]]
    np.testing.assert_allclose(mixed_clean.foot.gyro_rad_s[settled], 0.0, atol=1e-9)


def test_swing_accel_integrates_to_the_step(mixed_clean: SyntheticWalk) -> None:
    """World acceleration (truth q, specific force - g) integrated twice = footprint move."""
    w = mixed_clean
    R_f = q_rotate(w.truth.foot_q, w.foot.accel_m_s2) - [0.0, 0.0, G_M_S2]
    for step in w.steps:
        i0 = round(step.t_start_s / DT) - 2
        i1 = round(step.t_end_s / DT) + 3
        v = np.cumsum(0.5 * (R_f[i0 : i1 - 1] + R_f[i0 + 1 : i1]) * DT, axis=0)
        p = np.sum(v * DT, axis=0)
        true = np.subtract(step.end_xy_m, step.start_xy_m)
        assert np.linalg.norm(p[:2] - true) < 0.01 * max(1.0, np.linalg.norm(true))
        assert abs(p[2]) < 0.01


def test_gyro_sign_at_swing_start_matches_the_step(mixed_clean: SyntheticWalk) -> None:
    """FLU: forward omega_y > 0, backward < 0, right omega_x > 0, left < 0."""
    w = mixed_clean
    g = w.foot.gyro_rad_s
    labels = {s.direction for s in w.steps}
    assert {"forward", "backward", "left", "right"} <= labels
    for s in w.steps:
        i = round(s.t_start_s / DT)
        while math.hypot(g[i, 0], g[i, 1]) < 1.0:
            i += 1
        wx, wy = g[i, 0], g[i, 1]
        expect = {
            "forward": wy > 0,
            "backward": wy < 0,
            "right": wx > 0,
            "left": wx < 0,
            "in_place": wy > 0,
        }[s.direction]
        assert expect, (s, wx, wy)


def test_step_lengths_cadence_and_distance() -> None:
    w = simulate_walk("straight", seed=5)
    fwd = [s for s in w.steps if s.direction == "forward"][1:-1]
    stride = np.array([s.length_m for s in fwd])
    assert np.all((stride > 2 * 0.5) & (stride < 2 * 0.8))  # one stride = two steps
    period = np.diff([s.t_start_s for s in fwd])
    assert abs(2.0 / np.median(period) - 1.8) < 0.1  # ~1.8 steps/s
    assert abs(w.footprint_length_m() - w.body_path_length_m()) < 0.2


def test_deterministic_for_a_seed() -> None:
    a = simulate_walk("random", seed=11)
    b = simulate_walk("random", seed=11)
    c = simulate_walk("random", seed=12)
    assert np.array_equal(a.foot.accel_m_s2, b.foot.accel_m_s2)
    assert np.array_equal(a.head.quaternion, b.head.quaternion)  # type: ignore[arg-type]
    assert a.steps == b.steps
    assert len(a.foot) != len(c.foot) or not np.array_equal(a.foot.gyro_rad_s, c.foot.gyro_rad_s)


@pytest.mark.parametrize("name", SCRIPT_NAMES)
def test_named_scripts_run(name: str) -> None:
    sc = named_script(name, seed=2)
    w = simulate_walk(sc, seed=2)
    assert abs(len(w.foot) - sc.duration_s * 200) <= 1
    assert abs(len(w.head) - sc.duration_s * 100) <= 1
    assert w.foot.frame_id == "foot_imu" and w.head.frame_id == "head_imu"
    assert w.head.quaternion is not None and w.foot.mag_t is not None


def test_unknown_script_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="unknown walk script"):
        named_script("moonwalk")


def test_closed_loop_person() -> None:
    p = WalkingPerson(seed=1, foot_rate_hz=200, head_rate_hz=100, start_pose=(1.0, 2.0, 0.5))
    nf = nh = 0
    for _ in range(600):  # 10 s at 60 Hz
        st = p.advance(1 / 60, 1.0, 0.0, head_yaw_rate_rad_s=0.05)
        nf += len(st.foot)
        nh += len(st.head)
        assert all(a.t_s < b.t_s for a, b in zip(st.foot, st.foot[1:], strict=False))
    assert (nf, nh) == (2000, 1000)
    moved = np.hypot(st.T_map_base[0] - 1.0, st.T_map_base[1] - 2.0)
    assert 8.5 < moved < 10.0  # 1 m/s after a 0.3 s lag
    assert abs(st.T_map_base[2] - 0.5) < 1e-9
    assert abs(st.head_yaw_rel_body_rad - 0.5) < 1e-6  # 0.05 rad/s for 10 s
    assert len(p.steps) >= 8


def test_closed_loop_turn_in_place_and_bad_commands() -> None:
    p = WalkingPerson(seed=2)
    for _ in range(120):
        st = p.advance(1 / 60, 0.0, math.pi / 4)
    assert abs(st.T_map_base[2] - (math.pi / 2 - 0.2 * math.pi / 4)) < 0.02  # 0.2 s lag
    assert np.hypot(*st.T_map_base[:2]) < 1e-9
    assert any(s.direction == "in_place" for s in p.steps)
    with pytest.raises(InputError):
        p.advance(float("nan"), 1.0, 0.0)
    with pytest.raises(InputError):
        p.advance(0.01, float("inf"), 0.0)
    with pytest.raises(ConfigError):
        WalkingPerson(seed=0, foot_rate_hz=0.0)


def test_head_orientation_output_is_close_to_truth() -> None:
    w = simulate_walk("look-around", seed=4)
    assert w.head.quaternion is not None
    err = np.degrees(q_angle_between(w.head.quaternion, w.truth.head_q))
    assert np.sqrt(np.mean(err**2)) < 3.0
    assert np.ptp(w.truth.head_yaw_rel_body_rad) > math.radians(100)


def test_closed_loop_survives_erratic_commands() -> None:
    """Commands that change every frame (a redirection controller, resets) stay well formed."""
    rng = np.random.default_rng(7)
    p = WalkingPerson(seed=7)
    n_foot = 0
    for k in range(1200):  # 20 s at 60 Hz
        speed = float(rng.choice([0.0, 0.5, 1.4, 2.0, -0.5]))
        turn = float(rng.uniform(-3.0, 3.0)) if k % 120 < 60 else 0.0
        st = p.advance(
            float(rng.uniform(0.005, 0.03)),
            speed,
            turn,
            float(rng.uniform(-2.0, 2.0)),
            float(rng.uniform(-math.pi, math.pi)),
        )
        n_foot += len(st.foot)
        for s in st.foot + st.head:
            assert np.all(np.isfinite(s.accel_m_s2)) and np.all(np.isfinite(s.gyro_rad_s))
        assert abs(st.head_yaw_rel_body_rad) <= math.radians(80.0) + 1e-9
    assert n_foot == math.floor(p.t_s * 200 + 1e-6)
    assert len(p.steps) > 10
