"""``freewalk demo``: a complete simulated session with no hardware.

1. Map the room from a short walk: a simulated person carries the UTM-30LX once
   round a loop (``freewalk.sim.carrier.simulate_walk``) and the separated map
   building (Ch. IV-B, ``freewalk.mapping.mapbuild``) makes the line map.  The map's
   own frame is the first scan's; it is registered to the room frame by the walk's
   known starting pose (the dissertation also starts from a known origin).
2. The session: a simulated person wearing the foot IMU, the head IMU and the laser
   walks a random virtual path in closed loop (runtime/simsource.py) while the
   whole chain -- locomotion, redirection, resets, localisation in the map -- runs on
   the synthesized signals only.  Outputs go to the run folder (runtime/outputs.py)
   and, when asked, to a pose stream.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from freewalk.apps.interrupt import (
    Interrupted,
    holding_interrupts,
    last_signal,
    run_until_interrupted,
)
from freewalk.core.pose import VirtualPose
from freewalk.errors import ConfigError
from freewalk.logs.atomic import claim_output_folder, write_text_atomic
from freewalk.logs.mapfile import read_map, write_map
from freewalk.logs.rooms import load_room, room_to_json
from freewalk.logs.runfolder import RunFolder
from freewalk.logsetup import get_logger, stage
from freewalk.mapping.linemap import LineMap
from freewalk.mapping.mapbuild import build_map_separated
from freewalk.runtime.faults import Fault, FaultInjectingSource
from freewalk.runtime.outputs import SessionRun, write_outputs
from freewalk.runtime.recorder import BagRecorderProcess
from freewalk.runtime.session import SessionSink
from freewalk.runtime.simsource import ClosedLoopConfig, ClosedLoopSource
from freewalk.runtime.spec import SessionSpec, build_session, session_controller
from freewalk.sim.carrier import simulate_walk
from freewalk.world.floorplan import FloorPlan

ProgressFn = Callable[[int, int], None]


logger = get_logger(__name__)


@dataclass(frozen=True)
class DemoConfig:
    """The demo's settings; the defaults are what ``make demo`` runs.

    room ``court`` (the dissertation's second experiment hall); mapping_length_m: the
    loop walked to map it; mapping_every: use every n-th scan of that walk (10 Hz);
    reset_buffer_m: a reset starts this close to a wall ahead (the toolkits' 0.5 m
    plus the walker's stopping distance -- a choice, so that the person keeps 0.3 m).
    """

    room: str = "court"
    controller: str = "potential-field"
    limits: str = "dissertation"
    minutes: float = 10.0
    seed: int = 0
    reset: str = "2:1"
    reset_buffer_m: float = 1.0
    mapping_length_m: float = 60.0
    mapping_every: int = 4
    display_rate_hz: float = 60.0
    localize_every_n_scans: int = 1  # every scan: 40 Hz
    latency_frames: int = 2  # chosen on training runs (benchmarks/runtime.py)
    localizer: str = "process"  # "process" | "thread" | "inline"
    walking: str = "stride"  # "stride" (continuous body) | "chv" (the literal Ch. V mapping)
    tf_every: int = 3
    walker: str = "human"
    faults: tuple[Fault, ...] = ()
    record: bool = True
    start_pose: tuple[float, float, float] | None = None  # default: walk-area centre, +x

    def __post_init__(self) -> None:
        if not self.minutes > 0:
            raise ConfigError(f"--minutes must be > 0, got {self.minutes}")
        if self.mapping_every < 1 or self.mapping_length_m <= 0:
            raise ConfigError("the mapping walk needs a positive length and mapping_every >= 1")
        if self.localize_every_n_scans < 1:
            raise ConfigError("localize_every_n_scans must be >= 1")


def build_room_map(
    plan: FloorPlan, length_m: float, every: int, seed: int, on_progress: ProgressFn | None = None
) -> LineMap:
    """The line map of the room from a simulated mapping walk, in the room frame."""
    walk = simulate_walk(plan, kind="loop", length_m=length_m, seed=seed + 1000)
    scans = walk.scans[::every]
    line_map, _ = build_map_separated(scans, on_progress=on_progress)
    assert walk.ground_truth is not None
    # Register the map (first scan's frame) to the room by the walk's known start pose.
    registered = line_map.transformed(walk.ground_truth.poses[0])
    prov = {
        **registered.provenance,
        "mapping_walk": f"loop {length_m:g} m, every {every} scans",
        "registered_by": "the mapping walk's known start pose",
    }
    return LineMap(
        segments=registered.segments,
        points=registered.points,
        frame="map",
        units="m",
        provenance=prov,
    )


def session_spec(
    cfg: DemoConfig, plan: FloorPlan, start: tuple[float, float, float]
) -> SessionSpec:
    """What a replay needs to rebuild the same session (stored in the bag and the folder).

    Localisation runs at the laser's rate (every scan, 40 Hz) in its own process,
    whatever the controller: absolute controllers steer on the pose, and the relative
    potential field's resets and the report's real path want it as much.
    """
    return SessionSpec(
        room=plan.name,
        room_plan=json.loads(room_to_json(plan)),
        controller=cfg.controller,
        limits=cfg.limits,
        reset=cfg.reset,
        reset_buffer_m=cfg.reset_buffer_m,
        seed=cfg.seed,
        minutes=cfg.minutes,
        display_rate_hz=cfg.display_rate_hz,
        start_pose=start,
        localize_every_n_scans=cfg.localize_every_n_scans,
        latency_frames=cfg.latency_frames,
        localizer=cfg.localizer,
        walking=cfg.walking,
        walker=cfg.walker,
        tf_every=cfg.tf_every,
        faults=tuple(f.to_text() for f in cfg.faults),
        map=RunFolder.MAP,
    )


def run_demo(
    cfg: DemoConfig,
    out_dir: str | Path,
    extra_sinks: list[SessionSink] | None = None,
    on_progress: ProgressFn | None = None,
    force: bool = False,
) -> dict[str, Any]:
    """Map the room, run the closed-loop session, write the run folder; returns the summary.

    ``out_dir`` must be new or empty unless ``force`` (then its recording is replaced).
    """
    run_folder = RunFolder.at(claim_output_folder(out_dir, force))
    plan = load_room(cfg.room)
    start = cfg.start_pose or (float(plan.center[0]), float(plan.center[1]), 0.0)
    if not plan.contains(start[:2])[0]:
        raise ConfigError(f"start pose ({start[0]:g}, {start[1]:g}) is outside room {plan.name}")
    # Bad names fail now, before the mapping walk.
    session_controller(cfg.controller, cfg.limits, plan, cfg.reset, cfg.reset_buffer_m)
    n_frames = int(cfg.minutes * 60.0 * cfg.display_rate_hz) + 1
    n_map = len(range(0, round(cfg.mapping_length_m / 1.3 / 0.025) + 1, cfg.mapping_every))
    total = n_map + n_frames

    def map_progress(done: int, _total: int) -> None:
        if on_progress is not None:
            on_progress(done, total)

    with stage(logger, f"mapping walk in {plan.name}") as figures:
        line_map = build_room_map(
            plan, cfg.mapping_length_m, cfg.mapping_every, cfg.seed, map_progress
        )
        figures.update({"loop m": cfg.mapping_length_m, "scans": n_map})
        figures["map segments"] = len(line_map)
    run_folder.root.mkdir(parents=True, exist_ok=True)
    if force and run_folder.bag.is_dir():
        shutil.rmtree(run_folder.bag)  # asked for: the old recording goes
    write_map(run_folder.map, line_map)
    line_map = read_map(run_folder.map)  # what a replay will read, to the last bit
    write_text_atomic(run_folder.room, room_to_json(plan) + "\n")
    spec = session_spec(cfg, plan, start)
    write_text_atomic(run_folder.spec, spec.to_json())
    duration_s = cfg.minutes * 60.0
    source = ClosedLoopSource(
        plan, start, duration_s, seed=cfg.seed, config=ClosedLoopConfig(walker=cfg.walker)
    )
    wrapped = FaultInjectingSource(source, cfg.faults, seed=cfg.seed) if cfg.faults else source
    sinks: list[SessionSink] = list(extra_sinks or [])
    if cfg.record:
        sinks.insert(
            0,
            BagRecorderProcess(
                run_folder.bag,
                spec.to_dict(),
                cfg.tf_every,
                truth=lambda: source.person.T_map_base,
            ),
        )
    session = build_session(spec, plan, line_map, sinks)

    def on_frame(pose: VirtualPose) -> None:
        if on_progress is not None and pose.frame % 60 == 0:
            on_progress(n_map + pose.frame, total)
        if pose.frame % 600 == 0:  # every 10 s of session time
            logger.debug(
                "t %.0f s: virtual (%.1f, %.1f) m, resets %d, injected %.0f deg",
                pose.t_s,
                pose.position_m[0],
                pose.position_m[1],
                session.counts["resets"],
                math.degrees(session.injected_abs_rad),
            )

    t0 = time.perf_counter()
    with stage(logger, f"session: {cfg.controller}, {cfg.minutes:g} min") as figures:
        try:
            poses, interrupted = run_until_interrupted(
                session, wrapped, duration_s, on_frame=on_frame
            )
        finally:
            with holding_interrupts():
                session.close()
        figures.update(frames=len(poses), resets=int(session.counts["resets"]))
        figures["faults injected"] = dict(getattr(wrapped, "injected", {})) or "none"
        if interrupted:
            figures["interrupted"] = True
    elapsed = time.perf_counter() - t0
    truth_t, truth_poses = source.truth()
    extra: dict[str, Any] = {
        "config": {k: v for k, v in asdict(cfg).items() if k != "faults"},
        "faults_injected": dict(getattr(wrapped, "injected", {})),
        "interrupted": interrupted,
    }
    run = SessionRun(poses, session, elapsed, truth_t, truth_poses, extra)
    with holding_interrupts(), stage(logger, f"write {run_folder.root}") as figures:
        summary = write_outputs(run_folder, run, plan, line_map, spec)
        figures["files"] = ", ".join(sorted(p.name for p in run_folder.root.iterdir()))
    if interrupted:
        raise Interrupted(f"interrupted; wrote the run so far to {run_folder.root}", last_signal())
    return summary
