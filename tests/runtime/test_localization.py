"""The session's localisation worker: a late fix never holds a wall-clock-paced loop."""

from __future__ import annotations

import threading
import time
from typing import cast

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.logs.rooms import load_room
from freewalk.mapping.localize import LocalizationResult, Localizer
from freewalk.redirect.registry import make_controller
from freewalk.runtime.localization import AmortisedLocalizer, LocalizationSchedule
from freewalk.runtime.session import Session, SessionConfig
from freewalk.runtime.simsource import ClosedLoopSource
from freewalk.runtime.stream import RealtimePacer

PLAN = load_room("square-10")
START = (5.0, 5.0, 0.0)


class GatedLocalizer:
    """A stand-in localiser: every fix is the prior, returned only once the gate opens
    (or after ``delay_s``), so a test decides when a fix is late."""

    def __init__(self, delay_s: float = 0.0, gated: bool = False) -> None:
        self.delay_s = delay_s
        self.gate = threading.Event()
        if not gated:
            self.gate.set()

    def update(self, scan: LaserScan, prior: FloatArray | None) -> LocalizationResult:
        self.gate.wait(timeout=10.0)
        time.sleep(self.delay_s)
        T = np.zeros(3) if prior is None else np.asarray(prior, dtype=float)
        return LocalizationResult(scan.t_s, T, True, 0.0, 100, 1, 0, 1.0)


def _scan(t_s: float) -> LaserScan:
    return LaserScan(t_s, -1.0, 0.01, np.full(201, 3.0), 0.1, 30.0, 0.0, 0.025)


def _amortised(stub: GatedLocalizer) -> AmortisedLocalizer:
    schedule = LocalizationSchedule(latency_frames=2, worker="thread")
    return AmortisedLocalizer(cast(Localizer, stub), schedule)


def test_a_late_fix_is_applied_when_done_without_waiting() -> None:
    stub = GatedLocalizer(gated=True)
    loc = _amortised(stub)
    loc.wait_for_late = False
    loc.offer(0, _scan(0.0), np.array([1.0, 2.0, 0.0]), np.zeros(3))
    assert loc.collect(2) == []  # due, not done: the frame goes on
    assert loc.collect(3) == []
    assert loc.counts["late"] == 1 and loc.counts["waits"] == 0
    stub.gate.set()
    deadline = time.monotonic() + 10.0
    fixes: list[FloatArray] = []
    frame = 4
    while not fixes and time.monotonic() < deadline:
        fixes = loc.collect(frame)
        frame += 1
        time.sleep(0.01)
    assert len(fixes) == 1 and np.allclose(fixes[0], [1.0, 2.0, 0.0])
    assert loc.counts == {**loc.counts, "ok": 1, "late": 1, "waits": 0}
    loc.close()


def test_a_late_fix_is_waited_for_by_default() -> None:
    stub = GatedLocalizer(gated=True)
    loc = _amortised(stub)
    loc.offer(0, _scan(0.0), np.array([1.0, 2.0, 0.0]), np.zeros(3))
    threading.Timer(0.05, stub.gate.set).start()
    fixes = loc.collect(2)  # waits for it: the same result on any machine
    assert len(fixes) == 1 and loc.counts["waits"] == 1 and loc.counts["late"] == 1
    loc.close()


def _session(paced: bool, seconds: float) -> Session:
    loc = _amortised(GatedLocalizer(delay_s=0.06))  # slower than a frame and a scan
    sinks = [RealtimePacer()] if paced else []
    session = Session(
        make_controller("potential-field", room=PLAN),
        config=SessionConfig(start_pose=START),
        localizer=loc,
        sinks=sinks,
    )
    session.run(ClosedLoopSource(PLAN, START, seconds, seed=3), seconds)
    session.close()
    return session


def test_a_wall_clock_paced_session_never_waits_for_the_localiser() -> None:
    """The whole run: with fixes slower than the scans, a paced loop still never waits
    (the fixes land late and are counted), while the unpaced loop waits for each."""
    paced = _session(paced=True, seconds=1.5)
    assert paced.localizer is not None
    counts = paced.localizer.counts
    assert counts["waits"] == 0 and paced.localizer.wait_s == 0.0
    assert counts["late"] > 0 and counts["ok"] > 0
    # a worker slower than the scanner: the queue stays short, the scans it skips counted
    assert counts["skipped_busy"] > 0
    in_flight_at_the_end = counts["submitted"] - counts["ok"] - counts["failed"]
    assert 0 <= in_flight_at_the_end <= AmortisedLocalizer.MAX_IN_FLIGHT
    unpaced = _session(paced=False, seconds=0.5)
    assert unpaced.localizer is not None and unpaced.localizer.counts["waits"] > 0
