"""``freewalk replay RUN``: rerun a recorded session from its bag through the same loop.

The bag's sensor topics (/scan, /imu/foot, /imu/head) are the inputs; its
/freewalk/session record and the run folder's map.json rebuild the very session
the demo ran (controller, limits, resets, start pose, localisation schedule).
Because the simulator wrote bag-canonical messages and the loop is deterministic,
the replay reproduces the recorded trajectories bit for bit; the truth TF
(map -> base_link_truth), when present, gives the summary's wall distances.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from freewalk.apps.interrupt import (
    Interrupted,
    holding_interrupts,
    last_signal,
    run_until_interrupted,
)
from freewalk.core.messages import ImuSample, LaserScan
from freewalk.core.pose import VirtualPose
from freewalk.errors import FormatError, InputError
from freewalk.logs.atomic import claim_output_folder
from freewalk.logs.mapfile import read_map
from freewalk.logs.rooms import room_from_json
from freewalk.logs.rosbag import iter_bag
from freewalk.logs.rosbag_codec import TfSample
from freewalk.logs.runfolder import RunFolder
from freewalk.runtime.outputs import SessionRun, write_outputs, write_summary
from freewalk.runtime.recorder import POSE_TOPIC, SESSION_TOPIC, STREAM_OF_TOPIC
from freewalk.runtime.session import SensorEvent, SessionSink
from freewalk.runtime.spec import SessionSpec, build_session
from freewalk.world.floorplan import FloorPlan

ProgressFn = Callable[[int, int], None]
HOST_CLOCK_S = 1e6  # stamps beyond this are a host clock (a live run recorded before t0)


class RecordingSource:
    """A SensorSource over recorded events (time-ordered); ignores the poses it is shown."""

    def __init__(self, events: Sequence[SensorEvent]) -> None:
        self.events = sorted(events, key=lambda e: e[1].t_s)
        self._i = 0

    @property
    def finished(self) -> bool:
        return self._i >= len(self.events)

    def observe(self, pose: VirtualPose) -> None:
        """A recording does not react."""

    def poll(self, t_s: float) -> Sequence[SensorEvent]:
        j = self._i
        while j < len(self.events) and self.events[j][1].t_s <= t_s:
            j += 1
        out = self.events[self._i : j]
        self._i = j
        return out


class SessionBag(NamedTuple):
    """What a session bag holds for a replay."""

    spec: SessionSpec
    events: list[SensorEvent]
    truth_t_s: np.ndarray
    truth_poses: np.ndarray  # (n, 3) x, y, yaw in map
    first_frame_s: float | None  # the run clock's time of the first frame (its first pose)


def read_session_bag(bag: Path) -> SessionBag:
    """The session spec, sensor events, truth and first frame time of a session bag."""
    if not bag.exists():
        raise InputError("no session bag here (expected the folder RUN/session)", path=bag)
    meta: dict[str, Any] | None = None
    events: list[SensorEvent] = []
    truth_t: list[float] = []
    truth: list[list[float]] = []
    first_frame_s: float | None = None
    for topic, t_s, item in iter_bag(bag):
        stream = STREAM_OF_TOPIC.get(topic)
        if stream is not None and isinstance(item, LaserScan | ImuSample):
            events.append((stream, item))
        elif topic == SESSION_TOPIC and isinstance(item, dict):
            meta = item
        elif topic == POSE_TOPIC and first_frame_s is None:
            first_frame_s = float(t_s)
        elif isinstance(item, TfSample) and item.child == "base_link_truth":
            w, _, _, z = (float(v) for v in item.quaternion)
            truth_t.append(item.t_s)
            truth.append(
                [
                    float(item.translation_m[0]),
                    float(item.translation_m[1]),
                    float(2.0 * np.arctan2(z, w)),
                ]
            )
    if meta is None:
        raise FormatError(f"no {SESSION_TOPIC} record: not a freewalk session bag", path=bag)
    spec = SessionSpec.from_dict(meta, source=f"{bag}: {SESSION_TOPIC}")
    return SessionBag(
        spec, events, np.array(truth_t), np.array(truth).reshape(-1, 3), first_frame_s
    )


def _interrupted_at(run: RunFolder, rate_hz: float) -> float | None:
    """The session time of the last frame of an interrupted run (None: it ran to its end)."""
    try:
        summary = json.loads(run.summary.read_text(encoding="utf-8"))
        if summary.get("interrupted") is True and int(summary["frames"]) > 0:
            return (int(summary["frames"]) - 1) / rate_hz
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass
    return None


def replay(
    run_dir: str | Path,
    out_dir: str | Path | None = None,
    sinks: list[SessionSink] | None = None,
    on_progress: ProgressFn | None = None,
    force: bool = False,
) -> dict[str, Any]:
    """Rerun RUN/session through the session loop; write RUN/replay (or out_dir).

    Returns the replay's summary with ``identical``: for each compared trajectory
    file, whether it equals the original byte for byte.
    """
    run = RunFolder.at(run_dir)
    out = RunFolder.at(
        claim_output_folder(out_dir if out_dir is not None else run.replay.root, force)
    )
    spec, events, truth_t, truth_poses, first_frame_s = read_session_bag(run.bag)
    line_map = read_map(run.file(spec.map))
    plan: FloorPlan | None = None
    if spec.room_plan is not None:
        plan = room_from_json(json.dumps(spec.room_plan), source=f"{run.bag}")
    try:
        session = build_session(spec, plan, line_map, list(sinks or []))
    except (KeyError, TypeError, ValueError, OverflowError) as exc:  # edited or corrupt
        raise FormatError(
            f"the {SESSION_TOPIC} record lacks or garbles a setting ({type(exc).__name__}: {exc})",
            path=run.bag,
        ) from None
    source = RecordingSource(events)
    # A run's time counts from its start (live runs too, since t0_unix_s); a live run
    # recorded on the host clock replays from its first event; a live run's frames start
    # once its workers run (its first pose), and it lasts its minutes.
    t0_s = 0.0
    duration_s = spec.minutes * 60.0
    if events and events[0][1].t_s > HOST_CLOCK_S:
        t0_s = events[0][1].t_s
        duration_s = events[-1][1].t_s - t0_s
    elif spec.t0_unix_s is not None and first_frame_s is not None:
        t0_s = first_frame_s
    elif events:
        duration_s = max(duration_s, events[-1][1].t_s)
    stopped_s = _interrupted_at(run, spec.display_rate_hz)
    if stopped_s is not None:  # the original was interrupted: replay as far as it went
        duration_s = stopped_s
    total = int(duration_s * spec.display_rate_hz) + 1

    def on_frame(pose: VirtualPose) -> None:
        if on_progress is not None and pose.frame % 60 == 0:
            on_progress(pose.frame, total)

    t0 = time.perf_counter()
    try:
        poses, interrupted = run_until_interrupted(
            session, source, duration_s, t0_s=t0_s, on_frame=on_frame
        )
    finally:
        with holding_interrupts():
            session.close()
    elapsed = time.perf_counter() - t0
    result = SessionRun(
        poses,
        session,
        elapsed,
        truth_t if len(truth_t) else None,
        truth_poses if len(truth_t) else None,
        {"replay_of": str(run.root), "events": len(events), "interrupted": interrupted},
    )
    with holding_interrupts():
        summary = write_outputs(
            out,
            result,
            plan,
            line_map,
            spec,
            title=f"replay of {run.root.name}",
        )
    identical = {}
    for name in RunFolder.COMPARED:
        a, b = run.file(name), out.file(name)
        identical[name] = a.exists() and b.exists() and a.read_bytes() == b.read_bytes()
    summary["identical"] = identical
    with holding_interrupts():
        write_summary(out, summary)
    if interrupted:
        raise Interrupted(f"interrupted; wrote the replay so far to {out.root}", last_signal())
    return summary
