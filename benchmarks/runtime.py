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

The map of the room-plan runs is the plan's walls and obstacles (``runtime.spec.room_map``:
what the laser sees), not the walkable area's edges: in court those are the painted court,
3 m inside the walls, on which the localiser laid the hall (before this was found: 837 of
1201 scans localised, 1.14 m RMS off, about 47 ms of CPU a scan in the escape's restarts).

Per run: resets per 100 m of virtual walking both ways, the real-pose error (RMS, max),
the world rotation per frame (max, p99) against the limit, the camera's yaw rate against
the true head's, the share of walking frames with no virtual motion, the virtual and true
speed p99, the added latency of the virtual walk, frame time wall and CPU (p50, p99,
max), and the machine's load average (a shared 2-core machine: wall figures include time
the process was not scheduled).

    .venv/bin/python benchmarks/runtime.py            # the full grid, 2 processes
    .venv/bin/python benchmarks/runtime.py --table    # print the table of runtime.json
    .venv/bin/python benchmarks/runtime.py --quick    # a smoke run (runtime_quick.json)
    # part of the grid, one session at a time, kept beside the rows runtime.json has
    .venv/bin/python benchmarks/runtime.py --rooms court --controllers potential-field,s2c \
        --procs 1 --merge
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
from freewalk.errors import ConfigError
from freewalk.logs.atomic import write_text_atomic
from freewalk.logs.rooms import load_room
from freewalk.redirect.registry import CONTROLLERS
from freewalk.runtime.outputs import SessionRun, summarize
from freewalk.runtime.simsource import ClosedLoopConfig, ClosedLoopSource
from freewalk.runtime.spec import SessionSpec, build_session, room_map, session_controller
from freewalk.runtime.stream import RealtimePacer
from freewalk.sim.paths import random_turns
from freewalk.sim.rdw import SimConfig, simulate_run
from freewalk.sim.walkers import HumanWalker

RESULTS = Path(__file__).resolve().parent / "results"
KEYS = (
    "frames",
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
    "frames_over_budget",
    "frame_ms_p99_not_preempted",
    "localization",
    "faults",
    "realtime_factor",
)


def _path(seed: int, length_m: float) -> Any:
    cfg = ClosedLoopConfig()
    return random_turns(
        length_m, segment_m=cfg.path_segment_m, turn_deg=cfg.path_turn_deg, seed=seed, name="random"
    )


Task = tuple[str, str, str, str, int, float, int]


def closed_loop(task: Task, paced: bool = False, ideal_too: bool = True) -> dict[str, Any]:
    """(room, controller, limits, walking, seed, minutes, latency_frames) -> the session's
    summary figures; ``paced``: held to the wall clock (``RealtimePacer``: the loop never
    waits for a fix, as in a live session); ``ideal_too``: with the ideal-motion run."""
    room, controller, limits, walking, seed, minutes, latency_frames = task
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
        latency_frames=latency_frames,
    )
    line_map = room_map(plan)
    head: dict[str, Any] = {
        "task": repr(task),
        "room": room,
        "controller": controller,
        "limits": limits,
        "walking": walking,
        "seed": seed,
        "minutes": minutes,
        "latency_frames": latency_frames,
    }
    try:
        session = build_session(spec, plan, line_map, [RealtimePacer()] if paced else [])
    except ConfigError as exc:  # e.g. SRL without its networks: a row saying why
        return {**head, "elapsed_s": 0.0, "skipped": str(exc)}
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
        **head,
        "elapsed_s": elapsed,
        "load_average": [load0, os.getloadavg()[0]],
    }
    row.update({k: s.get(k) for k in KEYS})
    vd = float(s["virtual_distance_m"])
    row["resets_per_100m"] = 100.0 * s["resets"] / vd if vd > 0 else 0.0
    if ideal_too:
        row["ideal"] = ideal(room, controller, limits, seed, vd)
    return row


def ideal(room: str, controller: str, limits: str, seed: int, length_m: float) -> dict[str, Any]:
    """The ideal-motion run on the same virtual path (cut to the closed loop's distance)."""
    plan = load_room(room)
    ctrl = session_controller(controller, limits, plan, "2:1", 1.0)  # the session's own
    path = _path(seed, max(length_m, 5.0))
    r = simulate_run(plan, ctrl, path, walker=HumanWalker(), config=SimConfig(), seed=seed)
    m = r.metrics
    return {k: m[k] for k in ("resets", "resets_per_100m", "virtual_distance_m", "completed")}


def default_demo(minutes: float) -> dict[str, Any]:
    """``freewalk demo`` as it is shipped (court, potential-field, SLAM map, recording)."""
    with tempfile.TemporaryDirectory() as tmp:
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        s = run_demo(DemoConfig(minutes=minutes), Path(tmp) / "run")
        total = time.perf_counter() - t0
    row = {"room": "court", "controller": "potential-field", "limits": "dissertation"}
    row.update({"walking": "stride", "seed": 0, "minutes": minutes, "total_wall_s": total})
    row["load_average"] = [load0, os.getloadavg()[0]]
    row.update({k: s.get(k) for k in KEYS})
    vd = float(s["virtual_distance_m"])
    row["resets_per_100m"] = 100.0 * s["resets"] / vd if vd > 0 else 0.0
    return row


# The localisation delay (frames from a scan to the frame that applies its fix) is chosen
# on training runs and reported on others: never on the runs it is judged by.
DELAY_CANDIDATES = (2, 4, 8)
DELAY_TRAIN = (("square-10", "potential-field", 11),)
DELAY_TEST = (("square-10", "potential-field", 13), ("court", "potential-field", 13))
DEFAULT_DELAY = 4  # SessionSpec.latency_frames


ROOMS = ("square-10", "court")


def grid(
    quick: bool,
    d: int = DEFAULT_DELAY,
    rooms: tuple[str, ...] = ROOMS,
    controllers: tuple[str, ...] | None = None,
) -> list[Task]:
    if quick:
        return [
            ("square-10", "potential-field", "imperceptible", "stride", 1, 0.5, d),
            ("square-10", "s2c", "imperceptible", "stride", 1, 0.5, d),
        ]
    # square-10 (where resets happen) the longest; the big court's runs reset rarely
    tasks: list[Task] = [
        ("square-10", c, "imperceptible", "stride", 1, 1.0, d) for c in CONTROLLERS
    ]
    tasks += [("court", c, "imperceptible", "stride", 1, 0.5, d) for c in CONTROLLERS]
    # the dissertation's limits and the literal Ch. V mapping, both ways
    tasks += [
        ("square-10", c, "dissertation", "stride", 1, 0.5, d) for c in ("potential-field", "s2c")
    ]
    tasks += [
        ("square-10", c, "imperceptible", "chv", 1, 0.5, d) for c in ("potential-field", "s2c")
    ]
    return [t for t in tasks if t[0] in rooms and (controllers is None or t[1] in controllers)]


def delay_tasks(quick: bool, rooms: tuple[str, ...] = ROOMS) -> list[Task]:
    minutes = 0.25 if quick else 0.5
    return [
        (room, c, "imperceptible", "stride", seed, minutes, k)
        for k in DELAY_CANDIDATES
        for room, c, seed in (DELAY_TRAIN + DELAY_TEST)
        if room in rooms
    ]


def choose_delay(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The delay chosen on the training runs only: the smallest whose late fixes (the frame
    loop waits for them) stay under 5 % of the fixes, then the lowest real-pose RMS; the
    same figures on the held-out runs beside them."""
    train = {(r, c, s) for r, c, s in DELAY_TRAIN}
    table = []
    for k in DELAY_CANDIDATES:
        part: dict[str, Any] = {"latency_frames": k}
        for name, keep in (("train", True), ("test", False)):
            sel = [
                r
                for r in rows
                if r["latency_frames"] == k
                and ((r["room"], r["controller"], r["seed"]) in train) == keep
            ]
            rmse = [float(r["real_estimate_rmse_m"]) for r in sel]
            mx = [float(r["real_estimate_max_error_m"]) for r in sel]
            loc = [r.get("localization") or {} for r in sel]
            waits = sum(int(x.get("waits", 0)) for x in loc)
            fixes = sum(int(x.get("submitted", 0)) for x in loc)
            part[name] = {
                "runs": len(sel),
                "rmse_m_mean": float(np.mean(rmse)) if rmse else None,
                "max_error_m_max": float(np.max(mx)) if mx else None,
                "late_fix_share": waits / fixes if fixes else None,
            }
        table.append(part)
    ok = [p for p in table if (p["train"]["late_fix_share"] or 0.0) <= 0.05]
    pool = ok or table
    best = min(pool, key=lambda p: (p["train"]["rmse_m_mean"], p["latency_frames"]))
    return {
        "candidates": table,
        "chosen_latency_frames": best["latency_frames"],
        "rule": "training runs only: late fixes <= 5 % of fixes, then the lowest RMS",
        "train": [list(t) for t in DELAY_TRAIN],
        "test": [list(t) for t in DELAY_TEST],
    }


def output_path(quick: bool) -> Path:
    return RESULTS / ("runtime_quick.json" if quick else "runtime.json")


def run(
    quick: bool,
    rooms: tuple[str, ...] = ROOMS,
    demo_too: bool = True,
    controllers: tuple[str, ...] | None = None,
    procs: int = 2,
    merge: bool = False,
) -> dict[str, Any]:
    """The sessions of ``rooms`` x ``controllers`` (None: all), ``procs`` at a time; with
    ``merge`` the rows of the last results file that this run does not measure are kept
    (each row carries its own load average and elapsed time)."""
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    # every finished session is kept in a checkpoint, so a run stopped part-way (a loaded
    # machine) resumes where it stopped: the same tasks give the same sessions
    ckpt = RESULTS / ("runtime_quick.partial.jsonl" if quick else "runtime.partial.jsonl")
    done: dict[str, dict[str, Any]] = {}
    if ckpt.exists():
        for line in ckpt.read_text().splitlines():
            row = json.loads(line)
            done[row["task"]] = row
    kept: dict[str, dict[str, Any]] = {}  # rows of the last results file (merge)
    kept_demo = None
    if merge and output_path(quick).exists():
        last = json.loads(output_path(quick).read_text())
        for row in [*last["runs"], *last["localization_delay"]["runs"]]:
            kept[row["task"]] = row
        kept_demo = last.get("default_demo")

    def sessions(tasks: list[Task], reuse_kept: bool = False) -> list[dict[str, Any]]:
        if reuse_kept:  # (merge) what the last results file has is not run again
            done.update({repr(t): kept[repr(t)] for t in tasks if repr(t) in kept})
        todo = [t for t in tasks if repr(t) not in done]
        with ckpt.open("a") as f:
            if procs > 1:
                pool = get_context("spawn").Pool(procs)
                it = pool.imap_unordered(closed_loop, todo, chunksize=1)
            else:
                pool, it = None, map(closed_loop, todo)
            try:
                for row in it:
                    done[row["task"]] = row
                    f.write(json.dumps(row, default=float) + "\n")
                    f.flush()
                    print(f"  {row['task']}: {row['elapsed_s']:.0f} s", flush=True)
            finally:
                if pool is not None:
                    pool.close()
                    pool.join()
        return [done[repr(t)] for t in tasks]

    def with_kept(rows: list[dict[str, Any]], order: list[Task]) -> list[dict[str, Any]]:
        new = {r["task"]: r for r in rows}
        return [
            new.get(repr(t)) or kept[repr(t)] for t in order if repr(t) in new or repr(t) in kept
        ]

    # first the localisation delay, on its training runs (and its held-out ones) ...
    # (with ``merge`` the delay's sessions of the last results file are reused)
    drows = with_kept(
        sessions(delay_tasks(quick, rooms), reuse_kept=merge), delay_tasks(quick, ROOMS)
    )
    delay = choose_delay(drows)
    # ... then every controller with the delay chosen there
    d = delay["chosen_latency_frames"]
    rows = with_kept(sessions(grid(quick, d, rooms, controllers)), grid(quick, d, ROOMS))
    demo = default_demo(0.5 if quick else 1.0) if demo_too else kept_demo
    if set(rooms) == set(ROOMS) and demo_too and controllers is None:
        ckpt.unlink(missing_ok=True)  # complete: the checkpoint has served
    return {
        "benchmark": "runtime (closed loop)",
        "quick": quick,
        "rooms": sorted({r["room"] for r in rows}, key=ROOMS.index),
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
        "localization_delay": {**delay, "runs": drows},
    }


def _f(v: Any, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def markdown_tables(doc: dict[str, Any]) -> str:
    """One row per closed-loop run (and the default demo), then the delay choice."""
    out: list[str] = []
    head = (
        "| room | controller | limits | walking | resets/100 m closed / ideal "
        "| real err RMS / max m | world deg/frame max / p99 (over limit) "
        "| camera yaw deg/s max / p99 (head) "
        "| walking, no motion | v p99 virt / true m/s | latency s | frame wall ms p50/p99/max "
        "| frame CPU ms p50/p99/max | fixes Hz, waits | load |"
    )
    out.append(head)
    out.append("|" + "---|" * (head.count("|") - 1))
    rows = [*doc["runs"], *([doc["default_demo"]] if doc.get("default_demo") else [])]
    for r in rows:
        if r.get("skipped"):
            out.append(
                f"| {r['room']} | {r['controller']} | {r['limits']} | {r['walking']} "
                f"| skipped: {r['skipped']} |"
            )
            continue
        ideal = r.get("ideal") or {}
        loc = r.get("localization") or {}
        out.append(
            f"| {r['room']} | {r['controller']} | {r['limits']} | {r['walking']} "
            f"| {_f(r['resets_per_100m'])} / {_f(ideal.get('resets_per_100m'))} "
            f"| {_f(r['real_estimate_rmse_m'])} / {_f(r['real_estimate_max_error_m'])} "
            f"| {_f(r['world_rotation_deg_per_frame_max'])} / "
            f"{_f(r['world_rotation_deg_per_frame_p99'])} "
            f"({r['limit_violations']} viol., {r['frames_clamped']} clamped) "
            f"| {_f(r['camera_yaw_rate_deg_s_max'])} / {_f(r['camera_yaw_rate_deg_s_p99'])} "
            f"({_f(r['true_head_yaw_rate_deg_s_max'])}) "
            f"| {_f(100 * r['walking_frames_without_virtual_motion'])} % "
            f"| {_f(r['virtual_speed_m_s_p99'])} / {_f(r['true_speed_m_s_p99'])} "
            f"| {_f(r['virtual_walk_latency_s'])} "
            f"| {_f(r['frame_ms_p50'])} / {_f(r['frame_ms_p99'])} / {_f(r['frame_ms_max'])} "
            f"| {_f(r['frame_cpu_ms_p50'])} / {_f(r['frame_cpu_ms_p99'])} / "
            f"{_f(r['frame_cpu_ms_max'])} "
            f"| {_f(loc.get('rate_hz'))}, {loc.get('waits')} "
            f"| {_f((r.get('load_average') or [None])[0], 2)} |"
        )
    d = doc["localization_delay"]
    out.append(
        f"\nlocalisation delay (chosen on training runs: {d['chosen_latency_frames']} frames)"
    )
    cols = ("delay frames", "train RMS / max m", "train late fixes", "test RMS / max m")
    out.append("| " + " | ".join(cols) + " | test late fixes |")
    out.append("|---|---|---|---|---|")
    for p in d["candidates"]:
        tr, te = p["train"], p["test"]
        out.append(
            f"| {p['latency_frames']} | {_f(tr['rmse_m_mean'])} / {_f(tr['max_error_m_max'])} "
            f"| {_f(tr['late_fix_share'])} | {_f(te['rmse_m_mean'])} / {_f(te['max_error_m_max'])} "
            f"| {_f(te['late_fix_share'])} |"
        )
    m = doc["machine"]
    out.append(
        f"load average before / after: {m['load_average_before']} / {m['load_average_after']}"
    )
    return "\n".join(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short smoke run")
    parser.add_argument("--table", action="store_true", help="print the last full run's table")
    parser.add_argument(
        "--rooms", default=",".join(ROOMS), help="comma-separated rooms (default: both)"
    )
    parser.add_argument("--no-demo", action="store_true", help="skip the default demo's row")
    parser.add_argument(
        "--controllers", default="", help="comma-separated controllers (default: all)"
    )
    parser.add_argument(
        "--procs", type=int, default=2, help="sessions at once (1: in this process; default 2)"
    )
    parser.add_argument(
        "--merge",
        action="store_true",
        help="keep the rows of the last results file that this run does not measure",
    )
    args = parser.parse_args()
    if args.table:
        print(markdown_tables(json.loads((RESULTS / "runtime.json").read_text())))
        return
    rooms = tuple(r for r in args.rooms.split(",") if r)
    bad = [r for r in rooms if r not in ROOMS]
    if bad:
        parser.error(f"--rooms: {', '.join(bad)} not among {', '.join(ROOMS)}")
    controllers = tuple(c for c in args.controllers.split(",") if c) or None
    bad = [c for c in controllers or () if c not in CONTROLLERS]
    if bad:
        parser.error(f"--controllers: {', '.join(bad)} not among {', '.join(CONTROLLERS)}")
    doc = run(
        quick=args.quick,
        rooms=rooms,
        demo_too=not args.no_demo,
        controllers=controllers,
        procs=max(1, args.procs),
        merge=args.merge,
    )
    out = output_path(args.quick)
    write_text_atomic(out, json.dumps(doc, indent=1, default=float) + "\n")
    print(f"wrote {out}")
    print(markdown_tables(doc))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
