"""The whole chain as the walker feels it, on short closed-loop demo runs.

Properties of the run (what the user lives in), read from the summary every run writes:
the controller sees the user's real, continuous motion; the world never turns faster
than the active limits allow for the frame's motion, resets included; the virtual body
moves while the person walks, no faster than they do.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from freewalk.apps.demo import DemoConfig, run_demo
from freewalk.logs.rooms import load_room
from freewalk.redirect.registry import make_controller
from freewalk.runtime.session import Session, SessionConfig
from freewalk.runtime.simsource import ClosedLoopSource

pytestmark = pytest.mark.slow  # long: the suite starts it first (tests/conftest.py)


def _demo(tmp: Path, controller: str, limits: str, room: str = "square-10") -> dict[str, Any]:
    cfg = DemoConfig(
        room=room,
        controller=controller,
        limits=limits,
        minutes=0.75,
        seed=1,
        record=False,
        mapping_length_m=30.0,
    )
    return run_demo(cfg, tmp / f"{controller}-{limits}")


@pytest.fixture(
    scope="module", params=[("potential-field", "dissertation"), ("s2c", "imperceptible")]
)
def summary(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Any]:
    controller, limits = request.param
    return _demo(tmp_path_factory.mktemp("chain"), controller, limits)


def test_the_controller_sees_the_real_motion(summary: dict[str, Any]) -> None:
    # the head's yaw rate, not the stepwise body yaw (which jumps by 100+ deg in a sample)
    assert (
        summary["controller_yaw_rate_deg_s_max"]
        < 1.3 * summary["true_head_yaw_rate_deg_s_max"] + 15
    )
    assert summary["controller_speed_m_s_max"] < 3.0 * summary["true_speed_m_s_p99"]


def test_every_frame_within_the_limits(summary: dict[str, Any]) -> None:
    assert summary["limit_violations"] == 0
    assert summary["world_rotation_over_limit_max"] <= 1.0 + 1e-9
    # the camera turns no faster than the head plus what may be injected (resets included)
    assert summary["camera_rate_over_head_plus_limit_frames"] <= 0.01 * summary["frames"]
    if summary["limits"] == "imperceptible":
        # outside resets (1:1 with the real turn) the caps bound the world rate: 30 deg/s
        assert summary["steering_rate_deg_s_max"] <= 30.0 + 1e-6


def test_the_virtual_body_walks_when_the_person_walks(summary: dict[str, Any]) -> None:
    assert summary["walking_frames"] > 1000
    assert summary["walking_frames_without_virtual_motion"] <= 0.05
    assert summary["virtual_speed_m_s_p99"] <= 1.5 * summary["true_speed_m_s_p99"]
    # no virtual distance made up in stops and resets (the old extrapolation walked 15-25 %
    # further than the person), and a bounded delay of the distance walked
    assert summary["virtual_distance_m"] == pytest.approx(summary["real_distance_m"], rel=0.1)
    assert summary["virtual_walk_latency_s"] <= 1.0


def test_a_reset_turns_the_world_by_exactly_the_real_turn() -> None:
    plan, start = load_room("square-10"), (5.0, 5.0, 0.0)
    session = Session(
        make_controller("potential-field", room=plan), config=SessionConfig(start_pose=start)
    )
    poses = session.run(ClosedLoopSource(plan, start, 40.0, seed=1), 40.0)
    session.close()
    tr = session.trace
    active = np.array([p.reset.active for p in poses])
    assert session.counts["resets"] >= 1
    starts = np.flatnonzero(~active[:-1] & active[1:]) + 1
    ends = np.flatnonzero(active[:-1] & ~active[1:]) + 1
    world = np.array(tr.world_rad)
    checked = 0
    for a in starts:
        b = ends[ends > a]
        if not len(b):
            continue
        b = int(b[0])
        # the frames of the reset (the frame that ends it is its last step)
        real_turn = sum(
            tr.yaw_rate_rad_s[k] * (tr.t_s[k] - tr.t_s[k - 1]) for k in range(a + 1, b + 1)
        )
        turned = world[a + 1 : b + 1].sum()
        # the reset asked for a turn (180 degrees for 2:1, less at a corner) and the world
        # turns so that the virtual heading turns a full 360 degrees with it: exactly the
        # real turn times (1 - 2 pi / |turn|); it ends in the frame the turn is made
        turn = abs(poses[a].reset.remaining_rad)
        assert turn - 1e-6 <= abs(real_turn) < turn + math.radians(3.0)
        assert turned == pytest.approx(real_turn * (1.0 - 2.0 * math.pi / turn), abs=1e-9)
        checked += 1
    assert checked >= 1
