"""The closed-loop benchmark: every controller through the whole session, beside the ideal one.

Closed loop (what a user lives in): a simulated person wearing the foot IMU (200 Hz),
the head IMU (100 Hz) and the laser (40 Hz, 1081 beams) walks a random virtual path
(OpenRDW RandomTurn: segments U(2, 8) m, turns U(-180, 180) deg) by what the system
shows them, and the whole chain runs on the synthesized signals only: locomotion (the
continuous body, or the literal Ch. V mapping), localisation of every scan in its own
process, the controller, the per-frame limit, resets (2:1, 1.0 m buffer).  The map is
the room's own walls here (so the runs measure the chain, not the mapping walk); the
default demo row (court, potential-field) maps the room from its 60 m walk as
``freewalk demo`` does.

Ideal motion (the redirection benchmark's protocol, ``freewalk.sim.rdw.simulate_run``):
the same controller, limits and reset, the same walker model (``HumanWalker``) on the
same seeded virtual path, cut to the virtual distance the closed-loop run covered, with
the perfect pose, speed and turn rate.

Per run: resets per 100 m of virtual walking both ways, the real-pose error (RMS, max),
the world rotation per frame (max, p99) against the limit, the camera's yaw rate against
the true head's, the share of walking frames with no virtual motion, the virtual and true
speed p99, the added latency of the virtual walk, frame time wall and CPU (p50, p99,
max), and the machine's load average (a shared 2-core machine: wall figures include time
the process was not scheduled).

    .venv/bin/python benchmarks/runtime.py            # the full grid, 2 processes
    .venv/bin/python benchmarks/runtime.py --quick    # a smoke run (runtime_quick.json)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from freewalk.apps.demo import DemoConfig, run_demo
from freewalk.logs.atomic import write_text_atomic
from freewalk.logs.rooms import load_room
from freewalk.mapping.linemap import LineMap
from freewalk.redirect.registry import CONTROLLERS, make_controller
from freewalk.runtime.outputs import SessionRun, summarize
from freewalk.runtime.simsource import ClosedLoopConfig, ClosedLoopSource
from freewalk.runtime.spec import SessionSpec, build_session
from freewalk.sim.paths import random_turns
from freewalk.sim.rdw import SimConfig, simulate_run
from freewalk.sim.walkers import HumanWalker
from mdtable import md_table

RESULTS = Path(__file__).resolve().parent / "results"
KEYS = (
    "virtual_distance_m",
    "real_distance_m",
    "resets",
    "min_wall_distance_m",
    "limit_violations",
    "frames_clamped",
    "world_rotation_deg_per_frame_max",
    "world_rotation_deg_per_frame_p99",
    "world_rotation_over_limit_max",
    "steering_rate_deg_s_max",
    "camera_yaw_rate_deg_s_max",
    "camera_yaw_rate_deg_s_p99",
    "true_head_yaw_rate_deg_s_max",
    "true_head_yaw_rate_deg_s_p99",
    "camera_rate_over_head_plus_limit_frames",
    "controller_yaw_rate_deg_s_max",
    "walking_frames_without_virtual_motion",
    "virtual_speed_m_s_p99",
    "true_speed_m_s_p99",
    "virtual_walk_latency_s",
    "real_estimate_rmse_m",
    "real_estimate_max_error_m",
    "frame_ms_p50",
    "frame_ms_p99",
    "frame_ms_max",
    "frame_cpu_ms_p50",
    "frame_cpu_ms_p99",
    "frame_cpu_ms_max",
    "localization",
    "faults",
    "realtime_factor",
)


def _path(seed: int, length_m: float) -> Any:
    cfg = ClosedLoopConfig()
    return random_turns(
        length_m, segment_m=cfg.path_segment_m, turn_deg=cfg.path_turn_deg, seed=seed, name="random"
    )


def closed_loop(task: tuple[str, str, str, str, int, float]) -> dict[str, Any]:
    """(room, controller, limits, walking, seed, minutes) -> the session's summary figures."""
    room, controller, limits, walking, seed, minutes = task
    plan = load_room(room)
    start = (float(plan.center[0]), float(plan.center[1]), 0.0)
    spec = SessionSpec(
        controller=controller,
        limits=limits,
        room=plan.name,
        seed=seed,
        minutes=minutes,
        start_pose=start,
        walking=walking,
    )
    line_map = LineMap(segments=plan.boundary_segments())
    session = build_session(spec, plan, line_map, [])
    duration = minutes * 60.0
    source = ClosedLoopSource(plan, start, duration, seed=seed)
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    try:
        poses = session.run(source, duration)
    finally:
        session.close()
    elapsed = time.perf_counter() - t0
    tt, tp = source.truth()
    s = summarize(SessionRun(poses, session, elapsed, tt, tp), plan, spec)
    row: dict[str, Any] = {
        "room": room,
        "controller": controller,
        "limits": limits,
        "walking": walking,
        "seed": seed,
        "minutes": minutes,
        "load_average": [load0, os.getloadavg()[0]],
    }
    row.update({k: s.get(k) for k in KEYS})
    vd = float(s["virtual_distance_m"])
    row["resets_per_100m"] = 100.0 * s["resets"] / vd if vd > 0 else 0.0
    row["ideal"] = ideal(room, controller, limits, seed, vd)
    return row


def ideal(room: str, controller: str, limits: str, seed: int, length_m: float) -> dict[str, Any]:
    """The ideal-motion run on the same virtual path (cut to the closed loop's distance)."""
    plan = load_room(room)
    ctrl = make_controller(controller, limits, plan, reset_buffer_m=1.0)
    path = _path(seed, max(length_m, 5.0))
    r = simulate_run(plan, ctrl, path, walker=HumanWalker(), config=SimConfig(), seed=seed)
    m = r.metrics
    return {k: m[k] for k in ("resets", "resets_per_100m", "virtual_distance_m", "completed")}


def default_demo(minutes: float) -> dict[str, Any]:
    """``freewalk demo`` as it is shipped (court, potential-field, SLAM map, recording)."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        s = run_demo(DemoConfig(minutes=minutes), Path(tmp) / "run")
        total = time.perf_counter() - t0
    row = {"room": "court", "controller": "potential-field", "limits": "dissertation"}
    row.update({"walking": "stride", "seed": 0, "minutes": minutes, "total_wall_s": total})
    row.update({k: s.get(k) for k in KEYS})
    vd = float(s["virtual_distance_m"])
    row["resets_per_100m"] = 100.0 * s["resets"] / vd if vd > 0 else 0.0
    return row


def grid(quick: bool) -> list[tuple[str, str, str, str, int, float]]:
    if quick:
        return [
            ("square-10", "potential-field", "imperceptible", "stride", 1, 0.5),
            ("square-10", "s2c", "imperceptible", "stride", 1, 0.5),
        ]
    tasks = [
        (room, c, "imperceptible", "stride", 1, 1.5)
        for room in ("square-10", "court")
        for c in CONTROLLERS
    ]
    # the dissertation's limits and the literal Ch. V mapping, both ways
    tasks += [
        ("square-10", c, "dissertation", "stride", 1, 1.5) for c in ("potential-field", "s2c")
    ]
    tasks += [("square-10", c, "imperceptible", "chv", 1, 1.5) for c in ("potential-field", "s2c")]
    return tasks


def run(quick: bool) -> dict[str, Any]:
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    with get_context("spawn").Pool(2) as pool:
        rows = pool.map(closed_loop, grid(quick), chunksize=1)
    demo = default_demo(0.5 if quick else 3.0)
    return {
        "benchmark": "runtime (closed loop)",
        "quick": quick,
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_average_before": load_before,
            "load_average_after": os.getloadavg(),
            "note": "a shared 2-core machine (other agents' jobs ran meanwhile): wall-time "
            "figures include time this process was not scheduled; CPU figures do not",
        },
        "elapsed_s": time.perf_counter() - t0,
        "targets": {
            "limit_violations": 0,
            "walking_frames_without_virtual_motion": 0.05,
            "virtual_over_true_speed_p99": 1.5,
            "virtual_walk_latency_s": 0.3,
            "real_estimate_rmse_m": 0.05,
            "real_estimate_max_error_m": 0.2,
            "resets_per_100m_within_of_ideal": 0.15,
            "frame_ms_p99": 2.0,
        },
        "runs": rows,
        "default_demo": demo,
    }


def _f(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def markdown_tables(doc: dict[str, Any]) -> str:
    """One row per closed-loop run (and the default demo), in Markdown."""
    head = [
        "room",
        "controller",
        "limits",
        "walking",
        "resets/100 m closed / ideal",
        "real err RMS / max m",
        "world deg/frame max / p99 (over limit)",
        "camera yaw deg/s max / p99 (head)",
        "walking, no motion",
        "v p99 virt / true m/s",
        "latency s",
        "frame wall ms p50/p99/max",
        "frame CPU ms p50/p99/max",
        "fixes Hz, waits",
        "load",
    ]
    rows = []
    for r in [*doc["runs"], doc["default_demo"]]:
        ideal = r.get("ideal") or {}
        loc = r.get("localization") or {}
        rows.append(
            [
                r["room"],
                r["controller"],
                r["limits"],
                r["walking"],
                f"{_f(r['resets_per_100m'])} / {_f(ideal.get('resets_per_100m'))}",
                f"{_f(r['real_estimate_rmse_m'])} / {_f(r['real_estimate_max_error_m'])}",
                f"{_f(r['world_rotation_deg_per_frame_max'])} / "
                f"{_f(r['world_rotation_deg_per_frame_p99'])} "
                f"({r['limit_violations']} viol., {r['frames_clamped']} clamped)",
                f"{_f(r['camera_yaw_rate_deg_s_max'])} / {_f(r['camera_yaw_rate_deg_s_p99'])} "
                f"({_f(r['true_head_yaw_rate_deg_s_max'])})",
                f"{_f(100 * r['walking_frames_without_virtual_motion'])} %",
                f"{_f(r['virtual_speed_m_s_p99'])} / {_f(r['true_speed_m_s_p99'])}",
                _f(r["virtual_walk_latency_s"]),
                f"{_f(r['frame_ms_p50'])} / {_f(r['frame_ms_p99'])} / {_f(r['frame_ms_max'])}",
                f"{_f(r['frame_cpu_ms_p50'])} / {_f(r['frame_cpu_ms_p99'])} / "
                f"{_f(r['frame_cpu_ms_max'])}",
                f"{_f(loc.get('rate_hz'))}, {loc.get('waits')}",
                _f((r.get("load_average") or [None])[0], 2),
            ]
        )
    m = doc["machine"]
    return (
        md_table(head, rows)
        + f"\n\nload average before / after: {m['load_average_before']} / "
        + f"{m['load_average_after']}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short smoke run")
    args = parser.parse_args()
    doc = run(quick=args.quick)
    print(markdown_tables(doc))
    out = RESULTS / ("runtime_quick.json" if args.quick else "runtime.json")
    write_text_atomic(out, json.dumps(doc, indent=1, default=float) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
