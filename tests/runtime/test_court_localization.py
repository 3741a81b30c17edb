"""Localisation in the running session: every scan located, the real pose within bounds.

A whole short closed-loop session in the court (the demo's room: a 28 x 41 m hall, the
painted court 3 m inside its walls), localising in the room's own plan as the closed-loop
benchmark does: every scan is localised (40 Hz, none failed, no dead reckoning after the
first fix), and the system's estimate of the real path stays within the targets (<= 0.05 m
RMS, <= 0.2 m max).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from freewalk.logs.rooms import load_room
from freewalk.mapping.line_icp import SegmentIndex, residual_at
from freewalk.runtime.outputs import SessionRun, summarize
from freewalk.runtime.simsource import ClosedLoopSource
from freewalk.runtime.spec import SessionSpec, build_session, room_map
from freewalk.sim.laser import SimulatedLaser

SECONDS = 12.0


@pytest.fixture(scope="module")
def court_session() -> dict[str, Any]:
    plan = load_room("court")
    start = (float(plan.center[0]), float(plan.center[1]), 0.0)
    spec = SessionSpec(
        controller="potential-field",
        limits="imperceptible",
        room=plan.name,
        seed=1,
        minutes=SECONDS / 60.0,
        start_pose=start,
    )
    session = build_session(spec, plan, room_map(plan), [])
    source = ClosedLoopSource(plan, start, SECONDS, seed=1)
    try:
        poses = session.run(source, SECONDS)
    finally:
        session.close()
    tt, tp = source.truth()
    return summarize(SessionRun(poses, session, 1.0, tt, tp), plan, spec)


def test_every_scan_of_a_court_session_is_localised(court_session: dict[str, Any]) -> None:
    loc = court_session["localization"]
    scans = int(SECONDS * 40) + 1
    assert loc["submitted"] == scans
    assert loc["failed"] == 0
    # the last fixes are still in flight when the session ends (2 frames = 1-2 scans)
    assert loc["ok"] >= scans - 2
    # dead reckoning only in the frames before the first fix is due
    assert loc["dead_reckoning_frames"] <= 2


def test_the_real_pose_is_known_to_centimetres(court_session: dict[str, Any]) -> None:
    assert court_session["real_distance_m"] > 10.0  # the person walked
    assert court_session["real_estimate_rmse_m"] <= 0.05
    assert court_session["real_estimate_max_error_m"] <= 0.2


def test_the_room_map_is_what_the_laser_sees() -> None:
    # a scan of the hall lies on the room map (walls and bleachers), not on the edges of
    # the walkable area (the painted court, 3 m inside the walls)
    plan = load_room("court")
    T = np.array([plan.center[0], plan.center[1], 0.3])
    points = SimulatedLaser(plan, seed=3).scan(0.0, T).points_xy()
    on_map = residual_at(points, SegmentIndex(room_map(plan).segments), T)
    assert on_map.ok and on_map.inlier_fraction > 0.95
    on_area = residual_at(points, SegmentIndex(plan.boundary_segments()), T)
    assert on_area.inlier_fraction < 0.5
