"""Localisation beside the per-frame loop: every scan located in the map, off the frame loop.

Localising one 1081-beam scan against the map (``freewalk.mapping.localize.Localizer``,
line-to-point ICP) takes milliseconds -- longer than a 60 Hz frame can spare.  So the
session hands scans to a worker and applies each result a fixed number of frames later
(``latency_frames``), waiting for it only if it is late (counted: ``waits``).  Because
the frame that applies each result is fixed in advance, the outputs do not depend on
timing: the same inputs give the same poses, bit for bit.

Workers (``LocalizationSchedule.worker``):

- ``"process"`` (the default): a localiser subprocess (``python -m
  freewalk.runtime.localization``) fed struct-packed scans over a pipe (no pickle), so
  the ICP runs on its own interpreter and never holds the frame loop's GIL; a reader
  thread that only waits on the pipe collects the results.
- ``"thread"``: a worker thread in this process (shares the GIL with the frame loop).
- ``"inline"`` (or ``latency_frames = 0``): in the frame, synchronously.

What a result corrects is the ``map -> odom`` transform (REP 105): the scan's pose in the
map, ``T_map_laser`` (= ``T_map_base``: the laser is mounted on the body, aligned with
it), against the odometry pose at the frame the scan was submitted, gives
``T_map_odom = T_map_base * inverse(T_odom_base)``.  A failed fix (or a worker that
died) leaves the dead reckoning in charge: ``failed`` and ``dead_reckoning_frames``
(frames more than ``fallback_after_s`` after the last accepted fix) count it.
"""

from __future__ import annotations

import os
import queue
import struct
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from typing import IO

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.geometry.se2 import se2_compose, se2_inverse
from freewalk.logsetup import get_logger
from freewalk.mapping.linemap import LineMap
from freewalk.mapping.localize import LocalizationResult, Localizer
from freewalk.runtime.child import spawn_ignoring_signals

log = get_logger(__name__)
WORKERS = ("process", "thread", "inline")


@dataclass(frozen=True)
class LocalizationSchedule:
    """How often to localise, how late the result is applied, and what to do while the
    user turns (the session decides when that is): localise from the localiser's own
    constant-velocity prediction, or skip the scan."""

    every_n_scans: int = 1  # every scan: 40 Hz with the UTM-30LX
    latency_frames: int = 2  # 33 ms at 60 Hz (a fix takes ~2-4 ms of CPU); 0 = in the frame
    worker: str = "process"
    # while turning: "odometry" (the dead reckoning, whose heading is the head's: as good
    # turning as not), "predict" (the localiser's own prediction) or "skip" the scan
    while_turning: str = "odometry"
    fallback_after_s: float = 0.5  # no accepted fix for this long: dead reckoning

    def __post_init__(self) -> None:
        if self.worker not in WORKERS:
            raise ConfigError(f"localisation worker must be one of {WORKERS}, got {self.worker!r}")


@dataclass
class _Job:
    frame: int
    scan: LaserScan
    T_prior: FloatArray | None
    T_odom_base: FloatArray
    result: tuple[bool, FloatArray] | None = None
    done: threading.Event | None = None
    late: bool = False  # not done when due (counted once)


# ---- the wire format of the localiser subprocess (struct-packed, little-endian) -----------

_MAP = struct.Struct("<II3d")  # n segments, n points, T_init
_JOB = struct.Struct("<I6dI?3d")  # id, t, angle_min, inc, range min/max, scan_time, n, prior
_RESULT = struct.Struct("<I?3d2d")  # id, ok, T_map_laser, cpu_s, wall_s


def _read_exact(stream: IO[bytes], n: int) -> bytes | None:
    buf = bytearray()
    while len(buf) < n:
        chunk = stream.read(n - len(buf))
        if not chunk:
            return None
        buf += chunk
    return bytes(buf)


def pack_map(line_map: LineMap, T_init: FloatArray) -> bytes:
    seg = np.ascontiguousarray(line_map.segments, dtype="<f8").reshape(-1, 4)
    pts = (
        np.zeros((0, 2))
        if line_map.points is None
        else np.ascontiguousarray(line_map.points, dtype="<f8").reshape(-1, 2)
    )
    T = [float(v) for v in T_init]
    return _MAP.pack(len(seg), len(pts), *T) + seg.tobytes() + pts.astype("<f8").tobytes()


def pack_job(job_id: int, scan: LaserScan, prior: FloatArray | None) -> bytes:
    r = np.ascontiguousarray(scan.ranges_m, dtype="<f8")
    p = (0.0, 0.0, 0.0) if prior is None else tuple(float(v) for v in prior)
    head = _JOB.pack(
        job_id,
        scan.t_s,
        scan.angle_min_rad,
        scan.angle_increment_rad,
        scan.range_min_m,
        scan.range_max_m,
        scan.scan_time_s,
        len(r),
        prior is not None,
        *p,
    )
    return head + r.tobytes()


def worker_main() -> int:
    """The localiser subprocess: a map, then scans from stdin; results to stdout, in order.
    It ignores SIGINT and SIGTERM (spawned so) and ends when the session closes its pipe."""
    inp, out = sys.stdin.buffer, sys.stdout.buffer
    head = _read_exact(inp, _MAP.size)
    if head is None:
        return 1
    n_seg, n_pts, *T_init = _MAP.unpack(head)
    seg = np.frombuffer(_read_exact(inp, 32 * n_seg) or b"", dtype="<f8").reshape(-1, 4)
    pts = np.frombuffer(_read_exact(inp, 16 * n_pts) or b"", dtype="<f8").reshape(-1, 2)
    localizer = Localizer(LineMap(segments=seg, points=pts if n_pts else None), T_init=T_init)
    out.write(b"R")  # ready: the session starts its frames only now
    out.flush()
    while (raw := _read_exact(inp, _JOB.size)) is not None:
        job_id, t, a0, inc, rmin, rmax, scan_time, n, has_prior, *prior = _JOB.unpack(raw)
        ranges = np.frombuffer(_read_exact(inp, 8 * n) or b"", dtype="<f8")
        scan = LaserScan(t, a0, inc, ranges.copy(), rmin, rmax, 0.0, scan_time)
        t0, c0 = time.perf_counter(), time.process_time()
        res = localizer.update(scan, np.array(prior) if has_prior else None)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        T = [float(v) for v in res.T_map_laser]
        out.write(_RESULT.pack(job_id, bool(res.ok), *T, cpu, wall))
        out.flush()
    return 0


class _ProcessWorker:
    """The localiser subprocess and the thread that waits on its results."""

    def __init__(self, localizer: Localizer) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = spawn_ignoring_signals(
            [sys.executable, "-m", "freewalk.runtime.localization"],
            stdout=subprocess.PIPE,
            env=env,
        )
        self.jobs: dict[int, _Job] = {}
        self.lock = threading.Lock()
        self.cpu_s = self.wall_s = 0.0
        self.dead = False
        self.closing = False
        assert self.proc.stdin is not None
        self.proc.stdin.write(pack_map(localizer.line_map, localizer.pose))
        self.proc.stdin.flush()
        assert self.proc.stdout is not None
        if self.proc.stdout.read(1) != b"R":  # wait for it before the first frame
            self.dead = True
            log.warning("the localisation process did not start; dead reckoning only")
        self._reader = threading.Thread(target=self._read, name="freewalk-localize-rx", daemon=True)
        self._reader.start()

    def submit(self, job_id: int, job: _Job) -> None:
        with self.lock:
            self.jobs[job_id] = job
        try:
            assert self.proc.stdin is not None
            self.proc.stdin.write(pack_job(job_id, job.scan, job.T_prior))
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            self._die()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for job_id, ok, T, cpu, wall in _results(self.proc.stdout):
            with self.lock:
                job = self.jobs.pop(job_id, None)
            self.cpu_s += cpu
            self.wall_s += wall
            if job is not None and job.done is not None:
                job.result = (ok, T)
                job.done.set()
        self._die()

    def _die(self) -> None:
        with self.lock:
            if not self.dead:
                self.dead = True
                if not self.closing:
                    log.warning("the localisation process stopped; dead reckoning from here")
            pending, self.jobs = list(self.jobs.values()), {}
        for job in pending:
            job.result = (False, np.zeros(3))
            if job.done is not None:
                job.done.set()

    def close(self) -> None:
        self.closing = True
        if self.proc.stdin is not None:
            try:
                self.proc.stdin.close()
            except OSError:
                pass
        try:
            self.proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._reader.join(timeout=5.0)


def _results(stream: IO[bytes]) -> Iterator[tuple[int, bool, FloatArray, float, float]]:
    while (raw := _read_exact(stream, _RESULT.size)) is not None:
        job_id, ok, x, y, th, cpu, wall = _RESULT.unpack(raw)
        yield job_id, ok, np.array([x, y, th]), cpu, wall


class AmortisedLocalizer:
    """Localises every n-th scan on a worker; ``collect(frame)`` returns the due corrections."""

    MAX_IN_FLIGHT = 2

    def __init__(self, localizer: Localizer, schedule: LocalizationSchedule | None = None) -> None:
        self.localizer = localizer
        self.schedule = schedule or LocalizationSchedule()
        self._pending: deque[_Job] = deque()
        self._scans = 0
        self._next_id = 0
        self.counts = {
            "submitted": 0,
            "ok": 0,
            "failed": 0,
            "waits": 0,
            "late": 0,
            "skipped_busy": 0,
            "dead_reckoning_frames": 0,
        }
        # A fix not done when due: wait for it (the run is the same on any machine: demo,
        # replay, benchmarks) or, at wall-clock pace, apply it at the first frame after it
        # is done, so the frame loop never waits (the session sets this from its sinks).
        self.wait_for_late = True
        # ... and then at most this many unfinished fixes queue up; a scan that comes while
        # they do is not localised (counted): a worker slower than the scanner falls back
        # to fewer, fresh fixes rather than an ever longer queue of stale ones.
        self.work_s = 0.0  # wall time of the fixes (this process's worker)
        self.work_cpu_s = 0.0  # CPU time of the fixes (on whichever thread ran them)
        self.wait_s = 0.0  # time the frame loop waited for a late fix
        self._last_ok_s = -np.inf
        self._jobs: queue.Queue[_Job | None] = queue.Queue()
        self._thread: threading.Thread | None = None
        self._process: _ProcessWorker | None = None
        inline = self.schedule.worker == "inline" or self.schedule.latency_frames <= 0
        if not inline and self.schedule.worker == "process":
            self._process = _ProcessWorker(localizer)
        elif not inline:
            self._thread = threading.Thread(
                target=self._work, name="freewalk-localize", daemon=True
            )
            self._thread.start()

    def _run(self, job: _Job) -> None:
        t0, c0 = time.perf_counter(), time.thread_time()
        res: LocalizationResult = self.localizer.update(job.scan, job.T_prior)
        job.result = (res.ok, res.T_map_laser)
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
        if not self.wait_for_late and self._in_flight() >= self.MAX_IN_FLIGHT:
            self.counts["skipped_busy"] += 1  # the worker is behind: keep the fixes fresh
            return
        job = _Job(
            frame,
            scan,
            None if T_map_base is None else np.array(T_map_base, dtype=float),
            np.array(T_odom_base, dtype=float),
        )
        self.counts["submitted"] += 1
        if self._process is not None:
            job.done = threading.Event()
            self._process.submit(self._next_id, job)
            self._next_id += 1
        elif self._thread is not None:
            job.done = threading.Event()
            self._jobs.put(job)
        else:
            self._run(job)
        self._pending.append(job)

    def _in_flight(self) -> int:
        return sum(1 for j in self._pending if j.done is not None and not j.done.is_set())

    def collect(self, frame: int, t_s: float | None = None) -> list[FloatArray]:
        """The new T_map_odom of every result due at this frame (failed fixes are skipped)."""
        out: list[FloatArray] = []
        while self._pending and self._pending[0].frame + self.schedule.latency_frames <= frame:
            job = self._pending[0]
            if job.done is not None and not job.done.is_set():
                if not job.late:
                    job.late = True
                    self.counts["late"] += 1
                if not self.wait_for_late:
                    break  # fixes apply in order: this one and the later ones next frame
                self.counts["waits"] += 1
                t0 = time.perf_counter()
                job.done.wait()
                self.wait_s += time.perf_counter() - t0
            self._pending.popleft()
            assert job.result is not None
            ok, T_map_laser = job.result
            if not ok:
                self.counts["failed"] += 1
                continue
            self.counts["ok"] += 1
            self._last_ok_s = job.scan.t_s
            out.append(se2_compose(T_map_laser, se2_inverse(job.T_odom_base)))
        if t_s is not None and t_s - self._last_ok_s > self.schedule.fallback_after_s:
            self.counts["dead_reckoning_frames"] += 1
        return out

    @property
    def cpu_s(self) -> float:
        """CPU time of every fix (the subprocess's or this process's worker)."""
        return self.work_cpu_s + (self._process.cpu_s if self._process is not None else 0.0)

    @property
    def wall_s(self) -> float:
        return self.work_s + (self._process.wall_s if self._process is not None else 0.0)

    @property
    def worker_pid(self) -> int | None:
        """The localisation process's pid (None: a thread or inline worker, or none alive)."""
        if self._process is None or self._process.dead:
            return None
        return int(self._process.proc.pid)

    def close(self) -> None:
        if self._thread is not None:
            self._jobs.put(None)
            self._thread.join(timeout=5.0)
            self._thread = None
        if self._process is not None:
            self._process.close()
            self.work_cpu_s += self._process.cpu_s  # keep the totals once it is gone
            self.work_s += self._process.wall_s
            code = self._process.proc.returncode
            if code not in (0, None):
                log.warning("the localisation process exited with status %s", code)
            self._process = None


if __name__ == "__main__":
    raise SystemExit(worker_main())
