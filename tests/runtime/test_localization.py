"""The session's localisation worker: a late fix never holds a wall-clock-paced loop."""

from __future__ import annotations

import os
import threading
import time
from typing import cast

import numpy as np
import pytest

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.logs.rooms import load_room
from freewalk.mapping.localize import LocalizationResult, Localizer
from freewalk.redirect.registry import make_controller
from freewalk.runtime.localization import AmortisedLocalizer, LocalizationSchedule
from freewalk.runtime.session import Session, SessionConfig
from freewalk.runtime.simsource import ClosedLoopSource
from freewalk.runtime.spec import room_map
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


class _Affinity:
    """A sink that reads, every frame, the CPUs the loop and the localiser may run on."""

    def __init__(self) -> None:
        self.loc: AmortisedLocalizer | None = None
        self.seen: list[tuple[frozenset[int], frozenset[int]]] = []

    def on_events(self, events: object) -> None:
        pass

    def on_frame(self, pose: object) -> None:
        assert self.loc is not None and self.loc.worker_pid is not None
        loop = frozenset(os.sched_getaffinity(0))
        self.seen.append((loop, frozenset(os.sched_getaffinity(self.loc.worker_pid))))

    def close(self) -> None:
        pass


@pytest.mark.skipif(
    not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 2,
    reason="needs CPU affinity and two CPUs",
)
@pytest.mark.parametrize("paced", [True, False])
def test_a_paced_loop_keeps_a_cpu_of_its_own(paced: bool) -> None:
    """At wall-clock pace the localisation process never runs on the frame loop's CPU
    (the kernel would wake it there, and the frame would wait for the core); the loop
    gets its CPUs back after the run; an unpaced run is left to the kernel."""
    before = os.sched_getaffinity(0)
    probe = _Affinity()
    sinks: list[object] = [probe, RealtimePacer()] if paced else [probe]
    loc = AmortisedLocalizer(Localizer(room_map(PLAN), T_init=START), LocalizationSchedule())
    probe.loc = loc
    session = Session(
        make_controller("potential-field", room=PLAN),
        config=SessionConfig(start_pose=START),
        localizer=loc,
        sinks=sinks,  # type: ignore[arg-type]
    )
    try:
        session.run(ClosedLoopSource(PLAN, START, 0.5, seed=3), 0.5)
        assert os.sched_getaffinity(0) == before  # given back
        if paced:
            assert session.cpu_split is not None
            assert all(len(a) == 1 and not (a & b) for a, b in probe.seen)
            assert all(a | b == before for a, b in probe.seen)
        else:
            assert session.cpu_split is None
            assert all(a == before for a, _ in probe.seen)
    finally:
        session.close()
