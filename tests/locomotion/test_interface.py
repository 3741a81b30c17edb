"""The combined interface on synthetic walks: distance, turns, step signs, head, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freewalk.core.messages import ImuSample, ImuSeries
from freewalk.errors import InputError
from freewalk.geometry.angles import wrap_angle
from freewalk.locomotion.interface import (
    LocomotionConfig,
    LocomotionFrame,
    LocomotionInterface,
    run_locomotion,
)
from freewalk.sim.imu_walks import SyntheticWalk, simulate_walk


def _frames(w: SyntheticWalk, head: bool = True) -> list[LocomotionFrame]:
    t = np.arange(0.0, w.foot.t_s[-1] + 1e-9, 1.0 / 60.0)
    return run_locomotion(w.foot, w.head if head else None, t)


def _distance(frames: list[LocomotionFrame]) -> float:
    """The literal Ch. V mechanism's distance (the foot-driven positions)."""
    xy = np.array([f.step_position_xy_m for f in frames])
    return float(np.hypot(*np.diff(xy, axis=0).T).sum())


def _smooth_distance(frames: list[LocomotionFrame]) -> float:
    return sum(math.hypot(*f.delta_world_xy_m) for f in frames)


@pytest.mark.parametrize(
    ("name", "head", "rel"),
    [("straight", True, 0.03), ("turns90", True, 0.04), ("turns90", False, 0.1)],
)
def test_the_smooth_body_walks_the_body_path_continuously(
    name: str, head: bool, rel: float
) -> None:
    w = simulate_walk(name, seed=8)
    fr = _frames(w, head=head)
    assert _smooth_distance(fr) == pytest.approx(w.body_path_length_m(), rel=rel)
    # while the true body walks (after the first stride), the virtual one moves every frame
    t = np.array([f.t_s for f in fr])
    bx = np.interp(t, w.foot.t_s, w.truth.body_pose[:, 0])
    by = np.interp(t, w.foot.t_s, w.truth.body_pose[:, 1])
    true_v = np.r_[0.0, np.hypot(np.diff(bx), np.diff(by))] * 60.0
    virt_v = np.array([math.hypot(*f.delta_world_xy_m) for f in fr]) * 60.0
    walking = true_v > 0.5
    start = int(np.argmax(walking)) + 120  # the first stride (2 s) starts from rest
    still = (virt_v[start:] < 0.05) & walking[start:]
    assert still.mean() < 0.05
    if head:  # without a head the track turns with the foot's swinging yaw: faster wiggles
        assert np.percentile(virt_v, 99) <= 1.5 * np.percentile(true_v, 99)
    # it ends where the literal mechanism ends (stops within a stride)
    end_gap = np.hypot(*np.subtract(fr[-1].position_xy_m, fr[-1].step_position_xy_m))
    assert end_gap < 0.5


def _step_directions(frames: list[LocomotionFrame]) -> list[str]:
    by_step: dict[int, str] = {}
    for f in frames:
        if f.n_steps:
            by_step[f.n_steps] = f.step_direction
    return [by_step[k] for k in sorted(by_step)]


@pytest.fixture(scope="module")
def mixed() -> tuple[SyntheticWalk, list[LocomotionFrame]]:
    w = simulate_walk("mixed-steps", seed=21)
    return w, _frames(w)


@pytest.mark.parametrize("name", ["straight", "turns90"])
def test_virtual_distance_within_3_percent(name: str) -> None:
    w = simulate_walk(name, seed=8)
    fr = _frames(w)
    assert _distance(fr) == pytest.approx(w.footprint_length_m(), rel=0.03)
    assert _distance(fr) == pytest.approx(w.body_path_length_m(), rel=0.03)


def test_every_step_is_signed_correctly(mixed: tuple[SyntheticWalk, list[LocomotionFrame]]) -> None:
    w, fr = mixed
    got = _step_directions(fr)
    want = [s.direction for s in w.steps]
    assert len(got) == len(want)
    for g, s in zip(got, w.steps, strict=True):
        if s.direction != "in_place":
            assert g == s.direction, s
    assert {"forward", "backward", "left", "right"} <= set(got)


def test_backward_and_side_moves_go_the_right_way(
    mixed: tuple[SyntheticWalk, list[LocomotionFrame]],
) -> None:
    w, fr = mixed
    t = np.array([f.t_s for f in fr])
    pos = np.array([f.position_xy_m for f in fr])
    for t0, t1, label in w.truth.segments:
        if label in ("backward", "left", "right"):
            i0, i1 = np.searchsorted(t, [t0, t1 + 1.5])
            d = pos[i1 - 1] - pos[i0]
            expect = {"backward": (-1, 0), "left": (0, 1), "right": (0, -1)}[label]
            assert np.dot(d, expect) > 1.0, (label, d)


def test_body_yaw_after_90_degree_turns() -> None:
    for name in ("turns90", "turn-in-place"):
        w = simulate_walk(name, seed=9)
        fr = _frames(w)
        t = np.array([f.t_s for f in fr])
        yaw_v = np.unwrap([f.body_yaw_rad for f in fr])
        yaw_t = np.unwrap(w.truth.body_pose[:, 2])
        for t0, t1, label in w.truth.segments:
            if label != "turn":
                continue
            a, b = np.searchsorted(t, [t0 - 0.5, t1 + 1.5])
            ta, tb = np.searchsorted(w.truth.t_foot_s, [t[a], t[b]])
            dv = yaw_v[b] - yaw_v[a]
            dt_ = yaw_t[tb] - yaw_t[ta]
            assert abs(math.degrees(dt_)) == pytest.approx(90.0, abs=2.0)
            assert abs(math.degrees(dv - dt_)) <= 3.0, (name, t0)


def test_head_yaw_relative_to_body_tracks_the_truth() -> None:
    w = simulate_walk("look-around", seed=10)
    fr = _frames(w)
    t = np.array([f.t_s for f in fr])
    y = np.array([f.head_yaw_rel_body_rad for f in fr])
    truth = np.interp(t, w.truth.t_head_s, w.truth.head_yaw_rel_body_rad)
    err = np.degrees(wrap_angle(y - truth))[60:]
    assert np.sqrt(np.mean(err**2)) < 3.0
    assert np.ptp(np.degrees(y)) > 100.0
    pitch = np.degrees([f.head_pitch_rad for f in fr])
    assert np.max(np.abs(pitch)) < 5.0


def test_streaming_equals_batch() -> None:
    w = simulate_walk("random", seed=12)
    t = np.arange(0.0, w.foot.t_s[-1], 1.0 / 90.0)
    batch = run_locomotion(w.foot, w.head, t)
    loco = LocomotionInterface()
    i = j = 0
    nf, nh = len(w.foot), len(w.head)
    for k, tk in enumerate(t):
        # samples in arrival (time) order, as a live source delivers them
        while True:
            tf = w.foot.t_s[i] if i < nf else math.inf
            th = w.head.t_s[j] if j < nh else math.inf
            if min(tf, th) > tk:
                break
            if tf <= th:
                loco.feed_foot(w.foot.sample(i))
                i += 1
            else:
                loco.feed_head(w.head.sample(j))
                j += 1
        if k % 37 == 0 or k == len(t) - 1:
            assert loco.frame(tk) == batch[k]
        else:
            loco.frame(tk)


def test_without_the_head_the_body_still_walks() -> None:
    w = simulate_walk("turns90", seed=13)
    fr = _frames(w, head=False)
    assert _distance(fr) == pytest.approx(w.footprint_length_m(), rel=0.03)
    assert all(f.head_yaw_rel_body_rad == 0.0 for f in fr)


def test_head_without_its_own_orientation_uses_the_filter() -> None:
    w = simulate_walk("look-around", seed=14)
    head = ImuSeries(
        w.head.t_s, w.head.accel_m_s2, w.head.gyro_rad_s, w.head.mag_t, None, "head_imu"
    )
    fr = run_locomotion(w.foot, head, np.arange(0, w.foot.t_s[-1], 1 / 60))
    y = np.array([f.head_yaw_rel_body_rad for f in fr])
    truth = np.interp([f.t_s for f in fr], w.truth.t_head_s, w.truth.head_yaw_rel_body_rad)
    assert np.sqrt(np.mean(np.degrees(wrap_angle(y - truth))[60:] ** 2)) < 5.0


def _sample(
    t: float,
    a: tuple[float, float, float] = (0.0, 0.0, 9.81),
    g: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> ImuSample:
    return ImuSample(t, np.array(a), np.array(g))


def test_bad_samples_are_dropped_and_counted() -> None:
    loco = LocomotionInterface()
    for k in range(20):
        loco.feed_foot(_sample(0.005 * k))
    loco.feed_foot(_sample(float("nan")))
    loco.feed_foot(_sample(0.1, a=(float("nan"), 0.0, 9.81)))
    loco.feed_foot(_sample(0.05))  # back in time
    loco.feed_head(
        ImuSample(0.02, np.zeros(3), np.zeros(3), quaternion=np.array([np.nan, 0.0, 0.0, 0.0]))
    )
    f = loco.frame(0.2)
    assert loco.counts["foot_dropped"] == 3 and loco.counts["head_dropped"] == 1
    assert f.delta_world_xy_m == (0.0, 0.0) and f.in_stance
    assert all(math.isfinite(v) for v in (f.body_yaw_rad, f.head_pitch_rad))


def test_repeated_timestamps_do_not_move_the_body() -> None:
    loco = LocomotionInterface()
    for k in range(40):
        loco.feed_foot(_sample(0.005 * (k // 2)))  # every time twice
    assert loco.frame(0.1).delta_world_xy_m == (0.0, 0.0)


def test_bad_frame_times() -> None:
    w = simulate_walk("straight", seed=1)
    with pytest.raises(InputError, match="frame times"):
        run_locomotion(w.foot, None, [0.0, 1.0, 0.5])
    with pytest.raises(InputError):
        run_locomotion(w.foot, None, [0.0, float("nan")])


def test_config_is_validated() -> None:
    from freewalk.errors import ConfigError
    from freewalk.locomotion.foot import FootConfig

    with pytest.raises(ConfigError):
        LocomotionInterface(LocomotionConfig(foot=FootConfig(yaw_clamp="nope")))


def _stream(foot: ImuSeries, head: ImuSeries | None, t: np.ndarray) -> list[LocomotionFrame]:
    """Feed in arrival order (NaN times first), as run_locomotion does."""
    loco = LocomotionInterface()
    tf = [x if math.isfinite(x) else -math.inf for x in foot.t_s]
    th = [] if head is None else [x if math.isfinite(x) else -math.inf for x in head.t_s]
    i = j = 0
    out = []
    for tk in t:
        while True:
            a = tf[i] if i < len(tf) else math.inf
            b = th[j] if j < len(th) else math.inf
            if min(a, b) > tk:
                break
            if a <= b:
                loco.feed_foot(foot.sample(i))
                i += 1
            else:
                assert head is not None
                loco.feed_head(head.sample(j))
                j += 1
        out.append(loco.frame(tk))
    return out


def test_streaming_equals_batch_on_corrupt_input() -> None:
    w = simulate_walk("turns90", seed=15)
    t_s = w.foot.t_s.copy()
    acc = w.foot.accel_m_s2.copy()
    t_s[500] = np.nan  # a NaN time
    t_s[900] = t_s[899]  # a repeat
    t_s[1300] = t_s[1200]  # back in time
    acc[1700] = np.nan  # a NaN reading
    acc[2100:2110] = 1e3  # saturated junk
    foot = ImuSeries(t_s, acc, w.foot.gyro_rad_s, w.foot.mag_t, None, "foot_imu")
    head = ImuSeries(
        w.head.t_s, w.head.accel_m_s2, w.head.gyro_rad_s, w.head.mag_t, None, "head_imu"
    )  # no device orientation: the head filter
    t = np.arange(0.0, 15.0, 1.0 / 60.0)
    assert _stream(foot, head, t) == run_locomotion(foot, head, t)


def test_foot_mounting_yaw() -> None:
    """A sensor strapped with x to the heel: steps read backward unless the mount is given."""
    w = simulate_walk("straight", seed=16)
    rev = np.diag([-1.0, -1.0, 1.0])  # 180 deg about z
    foot = ImuSeries(
        w.foot.t_s,
        w.foot.accel_m_s2 @ rev,
        w.foot.gyro_rad_s @ rev,
        w.foot.mag_t @ rev if w.foot.mag_t is not None else None,
        None,
        "foot_imu",
    )
    t = np.arange(0.0, w.foot.t_s[-1], 1 / 60)
    plain = run_locomotion(foot, None, t)
    fixed = run_locomotion(foot, None, t, LocomotionConfig(foot_mount_yaw_deg=180.0))
    assert set(_step_directions(plain)) == {"backward"}
    assert set(_step_directions(fixed)) == {"forward"}
    assert _distance(fixed) == pytest.approx(w.footprint_length_m(), rel=0.03)
    loco = LocomotionInterface(LocomotionConfig(foot_mount_yaw_deg=180.0))
    i = 0
    for k, tk in enumerate(t[:600]):
        while foot.t_s[i] <= tk:
            loco.feed_foot(foot.sample(i))
            i += 1
        assert loco.frame(tk) == fixed[k]


def test_a_turn_in_place_carries_the_smooth_body_nowhere() -> None:
    w = simulate_walk("turn-in-place", seed=8)
    fr = _frames(w)
    t = np.array([f.t_s for f in fr])
    pos = np.array([f.position_xy_m for f in fr])
    turns = [(t0, t1) for t0, t1, label in w.truth.segments if label == "turn"]
    assert turns
    for t0, t1 in turns:
        i0, i1 = np.searchsorted(t, [t0 + 0.5, t1])  # after the stop before it has settled
        moved = float(np.hypot(*np.diff(pos[i0:i1], axis=0).T).sum())
        assert moved < 0.15, (t0, moved)
    assert _smooth_distance(fr) == pytest.approx(w.body_path_length_m(), rel=0.1)


def test_an_orientation_only_head_leaves_the_smooth_body_to_the_foot() -> None:
    """A head without accelerometer (NaN acceleration): no start from the head's velocity,
    the foot alone; the walk is as long."""
    w = simulate_walk("straight", seed=8)
    head = w.head
    nan_head = ImuSeries(
        head.t_s, np.full_like(head.accel_m_s2, np.nan), head.gyro_rad_s, None, head.quaternion
    )
    t = np.arange(0.0, w.foot.t_s[-1] + 1e-9, 1.0 / 60.0)
    fr = run_locomotion(w.foot, nan_head, t)
    assert _smooth_distance(fr) == pytest.approx(w.body_path_length_m(), rel=0.03)
