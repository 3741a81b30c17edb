"""Amortised localisation for the per-frame loop: the map fix runs beside the frames.

Localising one 1081-beam scan against the map (``freewalk.mapping.localize.Localizer``,
line-to-point ICP) takes milliseconds -- longer than a 60 Hz frame can spare.  So
the session hands every n-th scan to one worker thread and applies the result a
fixed number of frames later (``latency_frames``), waiting for it only if it is
late.  Because the frame that applies each result is fixed in advance, the outputs
do not depend on thread timing: the same inputs give the same poses, bit for bit.

What a result corrects is the ``map -> odom`` transform (REP 105): the scan's pose
in the map, ``T_map_laser`` (= ``T_map_base``: the laser is mounted on the body,
aligned with it), against the odometry pose at the frame the scan was submitted,
gives ``T_map_odom = T_map_base * inverse(T_odom_base)``.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.geometry.se2 import se2_compose, se2_inverse
from freewalk.mapping.localize import LocalizationResult, Localizer


@dataclass(frozen=True)
class LocalizationSchedule:
    """How often to localise, how late the result is applied, and what to do while the
    user turns (the session decides when that is): localise from the localiser's own
    constant-velocity prediction, which needs frequent fixes, or skip the scan."""

    every_n_scans: int = 8  # 5 Hz at 40 Hz scans (a choice: drift between fixes stays small)
    latency_frames: int = 12  # 200 ms at 60 Hz; 0 = synchronous, in the frame
    threaded: bool = True
    while_turning: str = "predict"  # "predict": the localiser's own prediction; "skip"


@dataclass
class _Job:
    frame: int
    scan: LaserScan
    T_prior: FloatArray | None
    T_odom_base: FloatArray
    result: LocalizationResult | None = None
    done: threading.Event | None = None


class AmortisedLocalizer:
    """Localises every n-th scan on a worker; ``collect(frame)`` returns the due corrections."""

    def __init__(self, localizer: Localizer, schedule: LocalizationSchedule | None = None) -> None:
        self.localizer = localizer
        self.schedule = schedule or LocalizationSchedule()
        self._pending: deque[_Job] = deque()
        self._scans = 0
        self.counts = {"submitted": 0, "ok": 0, "failed": 0, "waits": 0}
        self.work_s = 0.0  # wall time of the fixes
        self.work_cpu_s = 0.0  # CPU time of the fixes (on whichever thread ran them)
        self._jobs: queue.Queue[_Job | None] = queue.Queue()
        self._thread: threading.Thread | None = None
        if self.schedule.threaded and self.schedule.latency_frames > 0:
            self._thread = threading.Thread(
                target=self._work, name="freewalk-localize", daemon=True
            )
            self._thread.start()

    def _run(self, job: _Job) -> None:
        t0, c0 = time.perf_counter(), time.thread_time()
        job.result = self.localizer.update(job.scan, job.T_prior)
        self.work_s += time.perf_counter() - t0
        self.work_cpu_s += time.thread_time() - c0

    def _work(self) -> None:
        while (job := self._jobs.get()) is not None:
            self._run(job)
            assert job.done is not None
            job.done.set()

    def offer(
        self, frame: int, scan: LaserScan, T_map_base: FloatArray | None, T_odom_base: FloatArray
    ) -> None:
        """A new scan at this frame; every n-th one is localised from the prior T_map_base
        (None: the localiser's own constant-velocity prediction)."""
        self._scans += 1
        if (self._scans - 1) % max(1, self.schedule.every_n_scans):
            return
        job = _Job(
            frame,
            scan,
            None if T_map_base is None else np.array(T_map_base, dtype=float),
            np.array(T_odom_base, dtype=float),
        )
        self.counts["submitted"] += 1
        if self._thread is None:
            self._run(job)
        else:
            job.done = threading.Event()
            self._jobs.put(job)
        self._pending.append(job)

    def collect(self, frame: int) -> list[FloatArray]:
        """The new T_map_odom of every result due at this frame (failed fixes are skipped)."""
        out: list[FloatArray] = []
        while self._pending and self._pending[0].frame + self.schedule.latency_frames <= frame:
            job = self._pending.popleft()
            if job.done is not None and not job.done.is_set():
                self.counts["waits"] += 1
                job.done.wait()
            res = job.result
            assert res is not None
            if not res.ok:
                self.counts["failed"] += 1
                continue
            self.counts["ok"] += 1
            out.append(se2_compose(res.T_map_laser, se2_inverse(job.T_odom_base)))
        return out

    def close(self) -> None:
        if self._thread is not None:
            self._jobs.put(None)
            self._thread.join(timeout=5.0)
            self._thread = None
