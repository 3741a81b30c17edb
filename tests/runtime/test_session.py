"""The per-frame session: determinism, the display rate, the injected rotation, fallbacks."""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from freewalk.core.pose import VirtualPose
from freewalk.errors import ConfigError
from freewalk.logs.rooms import load_room
from freewalk.redirect.base import Steering, rotate_world_about_user
from freewalk.redirect.limits import get_limits
from freewalk.redirect.registry import make_controller
from freewalk.redirect.resets import Resetter
from freewalk.runtime.outputs import slow_frames
from freewalk.runtime.session import (
    Session,
    SessionConfig,
    compose,
    frame_time_ns,
    inverse,
    rotate_world,
)
from freewalk.runtime.simsource import ClosedLoopSource, canonical_scan
from freewalk.runtime.spec import SessionSpec, build_session, room_map

PLAN = load_room("square-10")
START = (5.0, 5.0, 0.0)


def _run(
    seconds: float, seed: int = 1, controller: str = "potential-field", rate_hz: float = 60.0
) -> tuple[Session, list[VirtualPose], ClosedLoopSource]:
    session = Session(
        make_controller(controller, room=PLAN),
        config=SessionConfig(display_rate_hz=rate_hz, start_pose=START),
    )
    source = ClosedLoopSource(PLAN, START, seconds, seed=seed)
    poses = session.run(source, seconds)
    session.close()
    return session, poses, source


@pytest.fixture(scope="module")
def run_a() -> tuple[Session, list[VirtualPose], ClosedLoopSource]:
    return _run(8.0)


def test_same_inputs_same_outputs_bit_for_bit(run_a: tuple) -> None:
    _, poses_a, _ = run_a
    _, poses_b, _ = _run(8.0)
    assert len(poses_a) == len(poses_b)
    assert all(a.to_json() == b.to_json() for a, b in zip(poses_a, poses_b, strict=True))
    _, poses_c, _ = _run(8.0, seed=2)
    assert any(a.to_json() != c.to_json() for a, c in zip(poses_a, poses_c, strict=False))


def test_frames_at_the_display_rate(run_a: tuple) -> None:
    _, poses, _ = run_a
    t = np.array([p.t_s for p in poses])
    assert len(poses) == 8 * 60 + 1
    assert np.allclose(np.diff(t), 1.0 / 60.0, atol=1e-9)
    assert [p.frame for p in poses] == list(range(len(poses)))
    _, poses90, _ = _run(2.0, rate_hz=90.0)
    assert len(poses90) == 2 * 90 + 1
    assert frame_time_ns(90, 90.0) == 1_000_000_000


def test_the_person_walks_and_the_virtual_path_follows(run_a: tuple) -> None:
    session, poses, source = run_a
    v = np.array([p.T_virtual_world_base for p in poses])
    _, truth = source.truth()
    real_len = float(np.sum(np.hypot(*np.diff(truth[:, :2], axis=0).T)))
    virt_len = float(np.sum(np.hypot(*np.diff(v[:, :2], axis=0).T)))
    assert real_len > 3.0  # the person walked
    assert virt_len == pytest.approx(real_len, rel=0.25)  # locomotion follows the steps
    assert session.injected_abs_rad > 0.0  # and the controller steered


def test_world_transform_matches_the_injected_rotation(run_a: tuple) -> None:
    _, poses, _ = run_a
    for p in poses[::37]:
        # No localiser: map = odom, so T_virtual_world_map turns by the injection (up to
        # the virtual head's lag behind the real head within a sample, < 0.5 deg).
        theta = p.T_virtual_world_map[2]
        assert math.remainder(theta + p.injected_yaw_total_rad, 2 * math.pi) == pytest.approx(
            0.0, abs=math.radians(0.5)
        )
        # And it carries the real user onto the virtual one (position, head heading).
        assert p.T_map_base is not None
        T = compose(tuple(p.T_virtual_world_map), tuple(p.T_map_base))
        assert np.allclose(T[:2], p.T_virtual_world_base[:2], atol=1e-9)
        head_yaw = p.yaw_rad + p.extras["head_yaw_rel_rad"]
        assert math.remainder(T[2] - head_yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_float_helpers_match_the_numpy_geometry() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3)
        d = float(rng.uniform(-1, 1))
        ref = rotate_world_about_user(a, b, d)
        got = rotate_world(tuple(a), tuple(b), d)
        assert np.allclose(ref[:2], got[:2], atol=1e-12)  # the same function now, via floats
        assert math.remainder(ref[2] - got[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
        ident = compose(tuple(a), inverse(tuple(a)))
        assert np.allclose(ident, 0.0, atol=1e-12)


class _Scripted:
    """A controller that injects a constant rate, and records what it was shown."""

    name = "scripted"
    needs_scan = True
    needs_pose = False

    def __init__(self, rate: float) -> None:
        self.rate = rate
        self.calls = 0
        self.limits = get_limits("dissertation")
        self.resetter = Resetter()

    def reset_state(self) -> None:
        self.calls = 0

    def step(self, motion: object, obs: object) -> Steering:
        self.calls += 1
        return Steering(self.rate)


def test_injected_total_integrates_the_rate() -> None:
    rate = math.radians(3.0)
    session = Session(_Scripted(rate), config=SessionConfig(start_pose=START))
    source = ClosedLoopSource(PLAN, START, 4.0, seed=4)
    poses = session.run(source, 4.0)
    # Scans arrive from frame 0, so the controller steers from the first frame on.
    steered = [p for p in poses if p.steering_ok]
    assert len(steered) > 200
    # ... but never beyond what the limits allow for each frame's motion: standing, the
    # dissertation's limits allow the 1 deg/s baseline only, so the loop clamps.
    tr = session.trace
    allowed = np.array(tr.allowed_rad)
    want = np.minimum(rate / 60.0, allowed)
    assert np.array(tr.world_rad) == pytest.approx(want, rel=1e-6)  # dt: ns frame stamps
    assert poses[-1].injected_yaw_total_rad == pytest.approx(want.sum(), rel=1e-9)
    assert session.counts["frames_clamped"] == int(np.sum(rate / 60.0 > allowed))
    assert session.counts["frames_clamped"] > 10
    assert session.counts["limit_violations"] == 0


def test_canonical_scan_is_float32_exact() -> None:
    from freewalk.sim.laser import SimulatedLaser

    scan = SimulatedLaser(PLAN, seed=0).scan(0.123456789123, [5.0, 5.0, 0.0])
    c = canonical_scan(scan)
    assert c.t_s == round(0.123456789123 * 1e9) / 1e9
    assert np.array_equal(
        c.ranges_m, c.ranges_m.astype(np.float32).astype(np.float64), equal_nan=True
    )
    assert canonical_scan(c) == c


def test_no_return_beams_are_far_for_every_consumer() -> None:
    """A real UTM-30LX reports no return as an error code, decoded NaN: the session hands
    every consumer +inf ("far"), so the potential field steers as with the simulator's."""
    from freewalk.sensors.emulators.hokuyo_emulator import NO_ECHO_CODE
    from freewalk.sensors.scip import ScanGeometry

    scan = canonical_scan(
        ClosedLoopSource(PLAN, START, 1.0, seed=3).laser.scan(0.0, np.array(START))
    )
    r = scan.ranges_m.copy()
    r[:300] = np.inf  # open to the right
    geo = ScanGeometry()
    codes = np.where(np.isposinf(r), NO_ECHO_CODE, geo.codes(r))  # what the emulator sends
    decoded = geo.ranges_m(codes)
    assert np.isnan(decoded[:300]).all()
    results = []
    as_inf = np.where(np.isnan(decoded), np.inf, decoded)  # the same mm, no return as +inf
    for ranges in (as_inf, decoded):
        ctrl = make_controller("potential-field")
        session = Session(ctrl, config=SessionConfig(start_pose=START))
        s = dataclasses.replace(scan, ranges_m=ranges)
        pose = session.step(0.0, [("laser", s)])
        assert session._scan is not None and not np.isnan(session._scan.ranges_m).any()
        results.append(pose.injected_yaw_rate_rad_s)
    assert results[0] == results[1] != 0.0


class _Slow(_Scripted):
    """A controller that takes 3 ms a frame, asleep (waiting) or spinning (working)."""

    def __init__(self, sleep: bool) -> None:
        super().__init__(0.0)
        self.sleep = sleep

    def step(self, motion: object, obs: object) -> Steering:
        if self.sleep:
            time.sleep(0.003)
        else:
            end = time.thread_time() + 0.003
            while time.thread_time() < end:
                pass
        return Steering(0.0)


@pytest.mark.skipif(sys.platform != "linux", reason="per-thread switch counts: Linux")
@pytest.mark.parametrize("sleep", [True, False])
def test_slow_frames_say_why_they_were_slow(sleep: bool) -> None:
    """A frame over the budget is put down to the machine (preempted), to a wait (blocked:
    a lock, the interpreter lock, I/O) or to the loop's own work, in the summary."""
    session = Session(_Slow(sleep), config=SessionConfig(start_pose=START))
    poses = session.run(ClosedLoopSource(PLAN, START, 0.5, seed=4), 0.5)
    session.close()
    assert len(session.frame_preempted) == len(session.frame_blocked) == len(poses)
    o = slow_frames(session.frame_s, session.frame_preempted, session.frame_blocked)
    slow = o["frames_over_budget"]
    assert slow["total"] == len(poses)  # every frame took >= 3 ms
    assert slow["preempted"] + slow["blocked"] + slow["own"] == slow["total"]
    if sleep:  # a sleep always gives the core away: never the loop's own work
        assert slow["own"] == 0 and slow["blocked"] > 0
    else:  # spinning never waits (preempted or not: the machine's load decides)
        assert slow["blocked"] == 0


def test_srl_runs_in_a_session_from_the_environment(
    shared_data: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every controller runs in the product's session, SRL too (its networks from
    $FREEWALK_SRL_MODELS), within the limits; without them, one clear error."""
    pytest.importorskip("onnxruntime")
    spec = SessionSpec(controller="srl", limits="imperceptible", room="square-10")
    monkeypatch.delenv("FREEWALK_SRL_MODELS", raising=False)
    with pytest.raises(ConfigError, match="FREEWALK_SRL_MODELS"):
        build_session(spec, PLAN, room_map(PLAN), [])
    monkeypatch.setenv("FREEWALK_SRL_MODELS", str(shared_data / "rdw" / "openrdw-srlnet"))
    spec = SessionSpec(controller="srl", limits="imperceptible", room="square-10", start_pose=START)
    session = build_session(spec, PLAN, room_map(PLAN), [])
    try:
        session.run(ClosedLoopSource(PLAN, START, 6.0, seed=2), 6.0)
    finally:
        session.close()
    assert session.controller.name == "srl"
    assert session.counts["limit_violations"] == 0
    assert np.count_nonzero(session.trace.world_rad) > 100  # it steered
