"""Redirected-walking benchmark: every controller x both limits x six rooms x N random paths,
plus rooms the grid does not contain, virtual worlds with walls, several walkers, the ultrasonic
ring, and the training rooms of our controller (in-sample) beside the rest (out-of-sample).

The field's protocol (shared/reference/redirected-walking.md 3): the toolkits'
walker (turn in place at 90 deg/s, walk at 1 m/s), OpenRDW RandomTurn paths
(400 m, segments U(2, 8) m, turns U(-180, 180) deg), 2:1 resets at 0.5 m (ARC
resets with its R2FD, apf-bachmann with APF-R, lookahead with its own), the
same seeded paths for every controller.  Every run counts the frames whose
injection exceeds the limits (the per-frame limit check; it must be 0).

Sections (all in one JSON, benchmarks/results/redirection.json):

- grid: CONTROLLERS + ``lookahead-nogain`` (ours without translation gain) x
  {dissertation, imperceptible} x ROOMS x seeds 0-19;
- unseen: rooms of sizes the grid does not contain (UNSEEN_ROOMS) x the peers
  and ours x imperceptible x seeds 0-5;
- train: our controller's training rooms and seeds (benchmarks/tune_lookahead.py
  chose its parameters there): the in-sample figures, printed beside the rest;
- worlds: virtual worlds with walls (sim/virtual_worlds.py), where ARC aligns;
- multi: 2 and 4 walkers in square-10 (sim/multi.py), contacts and resets per walker;
- ring: potential-field on the ultrasonic ring (sim/ultrasonic.py) against the laser;
- step times per controller (median us, one frame).

    .venv/bin/python benchmarks/redirection.py            # everything (~1 h on a loaded machine)
    (defaults: 10 paths per cell at the imperceptible limits, 5 at the dissertation's -- the
    previous 20 did not fit the shared machine's time with 13 controllers; seeds 0-9 and 0-4
    are the first of the same paths)
    .venv/bin/python benchmarks/redirection.py --quick    # smoke run -> redirection_quick.json
    .venv/bin/python benchmarks/redirection.py \
        --from-json benchmarks/results/redirection.json --markdown
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import platform
import statistics
import sys
import time
from multiprocessing import Pool
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from freewalk.logs.rooms import load_room  # noqa: E402
from freewalk.redirect.base import Observation, RoomBoundary, UserMotion  # noqa: E402
from freewalk.redirect.limits import get_limits  # noqa: E402
from freewalk.redirect.lookahead import LookaheadConfig, LookaheadController  # noqa: E402
from freewalk.redirect.registry import CONTROLLERS, make_controller  # noqa: E402
from freewalk.sim.laser import SimulatedLaser  # noqa: E402
from freewalk.sim.multi import simulate_multi  # noqa: E402
from freewalk.sim.paths import make_path  # noqa: E402
from freewalk.sim.rdw import SimConfig, ci95, simulate_run  # noqa: E402
from freewalk.sim.srl_net import load_srl_policy  # noqa: E402
from freewalk.sim.virtual_worlds import make_virtual_world, random_walk_inside  # noqa: E402
from mdtable import md_table  # noqa: E402

ROOMS = ("square-5", "square-10", "square-20", "ballroom", "court", "l-shaped")
UNSEEN_ROOMS = ("rect-8x12", "square-15", "rect-30x12")
TRAIN_ROOMS = ("square-7", "rect-15x9", "hive", "l-shaped-furnished")
TRAIN_SEEDS = tuple(range(100, 106))
LIMITS = ("dissertation", "imperceptible")
OURS = ("lookahead", "lookahead-nogain", "lookahead-noturnpolicy")
GRID = (*CONTROLLERS, "lookahead-nogain")
PEERS = tuple(c for c in CONTROLLERS if c not in (*OURS, "none"))
SPOTLIGHT = ("none", "apf-messinger", "arc", "srl", "apf-bachmann", "lookahead", "lookahead-nogain")
TRAIN_CONTROLLERS = ("none", "apf-messinger", "arc", "srl", "lookahead")
WORLDS = ("apartment", "office", "corridors")
WORLD_ROOMS = ("square-10", "ballroom")
WORLD_CONTROLLERS = ("none", "s2c", "apf-messinger", "arc", "srl", "lookahead")
MULTI_CONTROLLERS = ("none", "potential-field", "apf-messinger", "apf-bachmann", "lookahead")
SRL_MODELS = os.environ.get(
    "FREEWALK_SRL_MODELS", str(ROOT.parent / "shared/data/rdw/openrdw-srlnet")
)
KEYS = (
    "resets",
    "resets_per_100m",
    "mean_virtual_distance_between_resets_m",
    "virtual_distance_m",
    "real_distance_m",
    "forced_resets",
    "limit_violations",
    "min_wall_distance_m",
    "mean_wall_distance_m",
    "mean_center_distance_m",
    "injected_rotation_deg",
    "peak_injected_rate_deg_s",
    "time_in_resets_s",
    "completed",
)
AGG = (
    "resets",
    "resets_per_100m",
    "mean_virtual_distance_between_resets_m",
    "forced_resets",
    "limit_violations",
    "mean_wall_distance_m",
    "mean_center_distance_m",
    "injected_rotation_deg",
    "virtual_distance_m",
)


ABLATIONS = {  # ours with one part off (rows by name; lookahead-nogain is in every grid)
    "lookahead-nogain": {"translation_gain": False},
    "lookahead-noturnpolicy": {"turn_policy": False},
}
ROWS = (*GRID, *(a for a in ABLATIONS if a not in GRID))
SECTIONS = ("grid", "unseen", "train", "worlds", "ring", "multi", "timing")


def controller(name: str, limits: str, plan: Any) -> Any:
    """A registry controller, or ours with a part off (ABLATIONS)."""
    if name in ABLATIONS:
        cfg = LookaheadConfig(**ABLATIONS[name])
        return LookaheadController(get_limits(limits), RoomBoundary.from_plan(plan), cfg)
    policy = functools.partial(load_srl_policy, SRL_MODELS) if name == "srl" else None
    return make_controller(name, limits, plan, srl_policy=policy)


def run_task(task: tuple[str, ...]) -> dict[str, Any]:
    """One run: (section, room, controller, limits, seed, beams, length, world, sensor)."""
    section, room, ctrl, lim, seed_s, beams_s, length_s, world, sensor = task
    seed, beams, length = int(seed_s), int(beams_s), float(length_s)
    cpu0 = time.process_time()
    plan = load_room(room)
    vw = make_virtual_world(world)
    path = (
        make_path("random", length, seed=seed)
        if vw is None
        else random_walk_inside(vw, length, seed)
    )
    r = simulate_run(
        plan,
        controller(ctrl, lim, plan),
        path,
        config=SimConfig(laser_beams=beams, range_sensor=sensor),
        seed=seed,
        virtual_world=vw,
    )
    m = {k: r.metrics[k] for k in KEYS}
    m.update(
        section=section,
        room=room,
        controller=ctrl,
        limits=lim,
        seed=seed,
        beams=beams,
        world=world,
        sensor=sensor,
        cpu_s=time.process_time() - cpu0,
    )
    return m


def run_multi(task: tuple[str, ...]) -> dict[str, Any]:
    """One multi-walker trial: (room, controller, walkers, trial, length)."""
    room, ctrl, n_s, trial_s, length_s = task
    n, trial, length = int(n_s), int(trial_s), float(length_s)
    cpu0 = time.process_time()
    plan = load_room(room)
    ctrls = [controller(ctrl, "imperceptible", plan) for _ in range(n)]
    paths = [make_path("random", length, seed=1000 * trial + k) for k in range(n)]
    r = simulate_multi(plan, ctrls, paths, config=SimConfig(laser_beams=271), seed=trial)
    return {
        "room": room,
        "controller": ctrl,
        "walkers": n,
        "trial": trial,
        "contacts": r.contacts,
        "min_separation_m": r.min_separation_m,
        "per_walker": [{k: m[k] for k in (*KEYS, "person_resets")} for m in r.walkers],
        "cpu_s": time.process_time() - cpu0,
    }


def aggregate(runs: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {"n": len(runs)}
    if not runs:
        return out
    for k in AGG:
        v = np.array([float(r[k]) for r in runs])
        out[k] = float(v.mean())
        out[k + "_ci95"] = ci95(v)
    out["min_wall_distance_m"] = float(min(r["min_wall_distance_m"] for r in runs))
    out["completed"] = int(sum(bool(r["completed"]) for r in runs))
    out["limit_violations_total"] = int(sum(int(r["limit_violations"]) for r in runs))
    return out


def reduction(
    ours: list[dict[str, Any]], peer: list[dict[str, Any]], n_boot: int = 2000
) -> dict[str, float]:
    """1 - ours / peer in mean resets per 100 m, with a paired bootstrap 95% interval."""
    by_seed = {r["seed"]: r["resets_per_100m"] for r in peer}
    pairs = [(r["resets_per_100m"], by_seed[r["seed"]]) for r in ours if r["seed"] in by_seed]
    if not pairs:
        return {}
    a, b = np.array(pairs).T
    if len(a) < 3:  # no interval from fewer than three paths
        return {"reduction": float(1.0 - a.mean() / max(b.mean(), 1e-12)), "n_pairs": len(a)}
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(a), size=(n_boot, len(a)))
    boot = 1.0 - a[idx].mean(axis=1) / np.maximum(b[idx].mean(axis=1), 1e-12)
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return {
        "reduction": float(1.0 - a.mean() / max(b.mean(), 1e-12)),
        "ci95_lo": float(lo),
        "ci95_hi": float(hi),
        "n_pairs": len(a),
    }


def step_times(n: int = 1500) -> dict[str, Any]:
    """Median controller step time (us) on poses along random positions (tables prebuilt)."""
    rng = np.random.default_rng(0)
    out: dict[str, Any] = {}
    for room in ("square-10", "court"):
        plan = load_room(room)
        laser = SimulatedLaser(plan, seed=0)  # 1081 beams
        lo, hi = np.array(plan.bounds[:2]) + 3.0, np.array(plan.bounds[2:]) - 3.0
        poses = [np.array([*rng.uniform(lo, hi), rng.uniform(-math.pi, math.pi)]) for _ in range(n)]
        poses = [p for p in poses if plan.contains(p[:2])[0]]
        scans = [laser.scan(0.0, p) for p in poses[:300]]
        for name in GRID:
            c = controller(name, "imperceptible", plan)
            times = []
            for i, p in enumerate(poses):
                m = UserMotion(
                    t_s=i * 0.05,
                    dt_s=0.05,
                    linear_speed_m_s=1.0,
                    angular_speed_rad_s=0.1,
                    heading_rad=float(p[2]),
                )
                o = Observation(scan=scans[i % len(scans)], T_map_base=p)
                if i == 0:
                    c.step(m, o)  # builds lookahead's tables once, not timed
                t0 = time.perf_counter_ns()
                c.step(m, o)
                times.append(time.perf_counter_ns() - t0)
            out.setdefault(name, {})[room] = statistics.median(times) / 1000.0
    return out


def select(runs: list[dict[str, Any]], **kw: Any) -> list[dict[str, Any]]:
    return [r for r in runs if all(r.get(k) == v for k, v in kw.items())]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="smoke run: 1 path of 100 m per cell, square-10"
    )
    ap.add_argument("--paths", type=int, default=10, help="paths per cell, imperceptible limits")
    ap.add_argument(
        "--paths-dissertation", type=int, default=5, help="paths per cell, dissertation limits"
    )
    ap.add_argument("--length-m", type=float, default=400.0)
    ap.add_argument("--beams", type=int, default=271, help="laser beams in the grid")
    ap.add_argument("--procs", type=int, default=2)
    ap.add_argument("--unseen-paths", type=int, default=6)
    ap.add_argument("--train-seeds", type=int, default=6, help="seeds 100, 101, ...")
    ap.add_argument("--world-paths", type=int, default=4)
    ap.add_argument("--multi-trials", type=int, default=6)
    ap.add_argument(
        "--dissertation-controllers",
        default=",".join(GRID),
        help="controllers run at the dissertation limits (comma-separated)",
    )
    ap.add_argument(
        "--imperceptible-controllers",
        default=",".join(GRID),
        help="controllers run at the imperceptible limits (comma-separated; also "
        + ", ".join(a for a in ABLATIONS if a not in GRID)
        + ")",
    )
    ap.add_argument("--rooms", default=",".join(ROOMS), help="the grid's rooms (comma-separated)")
    ap.add_argument(
        "--sections", default=",".join(SECTIONS), help="what to run (comma-separated subset)"
    )
    ap.add_argument("--multi-controllers", default=",".join(MULTI_CONTROLLERS))
    ap.add_argument("--unseen-controllers", default=",".join(SPOTLIGHT))
    ap.add_argument("--train-controllers", default=",".join(TRAIN_CONTROLLERS))
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/redirection.json"))
    ap.add_argument(
        "--from-json",
        default=None,
        help="only print the tables of a saved run (comma-separated runs on the same protocol "
        "are merged: rooms and sections from the first)",
    )
    ap.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    ap.add_argument("--save", default=None, help="with --from-json: write the merged result here")
    ap.add_argument("--from-partial", default=None, help="tables of an unfinished run's .partial")
    args = ap.parse_args()
    if args.from_partial:  # the tables of an unfinished run (what has completed so far)
        p = json.loads(Path(args.from_partial).read_text())
        res = build_result(
            p["runs"],
            p["multi_runs"],
            tuple(p["rooms"]),
            tuple(p["unseen"]),
            tuple(p["train"]),
            tuple(p["worlds"]),
            tuple(p["multi_ns"]),
        )
        report(res, markdown=args.markdown)
        return
    if args.from_json:  # the tables again, rebuilt from the saved runs (several: merged)
        names = args.from_json.split(",")
        files = [json.loads(Path(f).read_text()) for f in names]
        saved = files[0]
        if len(files) > 1:  # the first file's protocol; every file's runs
            saved["runs"] = [r for f in files for r in f["runs"]]
            saved["multi_runs"] = [r for f in files for r in f.get("multi_runs", [])]
            saved["merged_from"] = [Path(f).name for f in names]
            saved["machine_of_each"] = [f.get("machine", {}) for f in files]
        runs, mruns = saved["runs"], saved["multi_runs"]

        def ran(section: str, names: tuple[str, ...]) -> tuple[str, ...]:
            return tuple(n for n in names if select(runs, section=section, room=n))

        grid_rooms = tuple(
            r
            for r in ROOMS
            if select(runs, section="grid", room=r) or select(runs, room=r, section="ring")
        )
        saved.update(
            build_result(
                runs,
                mruns,
                grid_rooms or tuple(saved["table"]),
                ran("unseen", UNSEEN_ROOMS),
                ran("train", TRAIN_ROOMS),
                tuple(sorted({r["world"] for r in runs if r["section"] == "worlds"})) or WORLDS,
                tuple(sorted({int(r["walkers"]) for r in mruns})),
            )
        )
        if args.save:
            write_text_atomic(Path(args.save), json.dumps(saved, indent=1))
        report(saved, markdown=args.markdown)
        return
    rooms, length = tuple(args.rooms.split(",")), args.length_m
    sections = set(args.sections.split(","))
    n_paths = {"imperceptible": args.paths, "dissertation": args.paths_dissertation}
    unseen, unseen_paths = UNSEEN_ROOMS, args.unseen_paths
    train, train_seeds = TRAIN_ROOMS, TRAIN_SEEDS[: args.train_seeds]
    worlds, world_paths, world_rooms = WORLDS, args.world_paths, WORLD_ROOMS[:1]
    multi_trials, multi_ns = args.multi_trials, (2, 4)
    per_limits = {
        "imperceptible": tuple(args.imperceptible_controllers.split(",")),
        "dissertation": tuple(args.dissertation_controllers.split(",")),
    }
    multi_ctrls = tuple(args.multi_controllers.split(","))
    unseen_ctrls = tuple(args.unseen_controllers.split(","))
    train_ctrls = tuple(args.train_controllers.split(","))
    world_length = 200.0
    if args.quick:
        rooms, length = ("square-10",), 100.0
        n_paths = {"imperceptible": 1, "dissertation": 1}
        unseen, unseen_paths, train, train_seeds = (
            UNSEEN_ROOMS[:1],
            1,
            TRAIN_ROOMS[:1],
            TRAIN_SEEDS[:1],
        )
        worlds, world_paths, multi_trials, multi_ns = WORLDS[:1], 1, 1, (2,)
        world_length = 100.0
        if args.out == str(ROOT / "benchmarks/results/redirection.json"):
            args.out = str(ROOT / "benchmarks/results/redirection_quick.json")
    if "unseen" not in sections:
        unseen = ()
    if "train" not in sections:
        train = ()
    if "worlds" not in sections:
        worlds = ()
    if "multi" not in sections:
        multi_ns = ()
    grid_rooms = rooms if "grid" in sections else ()
    ring_rooms = rooms if "ring" in sections else ()
    L, B = str(length), str(args.beams)
    tasks: list[tuple[str, ...]] = [
        ("grid", room, c, lim, str(s), B, L, "open", "laser")
        for room in grid_rooms
        for lim in LIMITS
        for c in per_limits[lim]
        for s in range(n_paths[lim])
    ]
    tasks += [
        ("unseen", room, c, "imperceptible", str(s), B, L, "open", "laser")
        for room in unseen
        for c in unseen_ctrls
        for s in range(unseen_paths)
    ]
    tasks += [
        ("train", room, c, "imperceptible", str(s), B, L, "open", "laser")
        for room in train
        for c in train_ctrls
        for s in train_seeds
    ]
    WL = str(world_length)
    tasks += [
        ("worlds", room, c, "imperceptible", str(s), B, WL, w, "laser")
        for room in world_rooms
        for w in worlds
        for c in WORLD_CONTROLLERS
        for s in range(world_paths)
    ]
    tasks += [
        ("ring", room, "potential-field", lim, str(s), B, L, "open", "ultrasonic")
        for room in ring_rooms
        for lim in LIMITS
        for s in range(n_paths[lim])
    ]
    mtasks = [
        ("square-10", c, str(n), str(t), L)
        for n in multi_ns
        for c in multi_ctrls
        for t in range(multi_trials)
    ]
    t0 = time.time()
    load0 = os.getloadavg()
    with Pool(args.procs) as pool:
        mruns = list(pool.imap_unordered(run_multi, mtasks, chunksize=1))
        print(f"multi-walker trials done ({len(mruns)}) after {time.time() - t0:.0f} s", flush=True)
        runs = []
        for i, r in enumerate(pool.imap_unordered(run_task, tasks, chunksize=2)):
            runs.append(r)
            if (i + 1) % 50 == 0:
                print(f"{i + 1} / {len(tasks)} runs after {time.time() - t0:.0f} s", flush=True)
                partial = {
                    "runs": runs,
                    "multi_runs": mruns,
                    "rooms": rooms,
                    "unseen": unseen,
                    "train": train,
                    "worlds": worlds,
                    "multi_ns": multi_ns,
                }
                write_text_atomic(args.out + ".partial", json.dumps(partial))
    elapsed = time.time() - t0
    timing = step_times(100 if args.quick else 1500) if "timing" in sections else {}
    result = build_result(runs, mruns, rooms, unseen, train, worlds, multi_ns)
    result.update(
        benchmark="redirection",
        protocol={
            "walker": "toolkit (90 deg/s in place, 1 m/s within 1 deg)",
            "path": f"random turns, {length:g} m, segments U(2,8) m, turns U(-180,180)",
            "paths_per_cell": n_paths,
            "seeds": {k: list(range(v)) for k, v in n_paths.items()},
            "virtual_worlds": f"{list(worlds)} in {list(world_rooms)}, {world_paths} paths of "
            f"{world_length:g} m inside each world",
            "unseen_rooms": list(unseen),
            "unseen_seeds": list(range(unseen_paths)),
            "train_rooms": list(train),
            "train_seeds": list(train_seeds),
            "split": "lookahead's parameters were chosen on train_rooms x train_seeds only "
            "(benchmarks/tune_lookahead.py); grid and unseen are out-of-sample",
            "reset": "2:1 at 0.5 m (ARC: R2FD, apf-bachmann: APF-R, lookahead: its own)",
            "dt_s": SimConfig().dt_s,
            "grid_laser_beams": args.beams,
            "multi": f"square-10, walkers {list(multi_ns)}, {multi_trials} trials, imperceptible",
            "srl_models": SRL_MODELS,
            "ci": "95% Student t interval of the mean; reductions: paired bootstrap over paths",
        },
        machine={
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "procs": args.procs,
            "loadavg_before": load0,
            "loadavg_after": os.getloadavg(),
            "note": "shared with other helpers' jobs during the run",
        },
        elapsed_s=elapsed,
        cpu_s_all_runs=float(sum(r["cpu_s"] for r in runs) + sum(r["cpu_s"] for r in mruns)),
        step_time_median_us=timing,
        runs=runs,
        multi_runs=mruns,
    )
    write_text_atomic(args.out, json.dumps(result, indent=1))
    report(result, markdown=False)
    print(f"elapsed {elapsed:.0f} s; wrote {args.out}")


def build_result(
    runs: list[dict[str, Any]],
    mruns: list[dict[str, Any]],
    rooms: tuple[str, ...],
    unseen: tuple[str, ...],
    train: tuple[str, ...],
    worlds: tuple[str, ...],
    multi_ns: tuple[int, ...],
) -> dict[str, Any]:
    table: dict[str, Any] = {}
    targets: dict[str, Any] = {}
    for room in rooms:
        for lim in LIMITS:
            cell = {
                c: aggregate(select(runs, section="grid", room=room, limits=lim, controller=c))
                for c in ROWS
            }
            ring = select(runs, section="ring", room=room, limits=lim)
            if ring:
                cell["potential-field@ultrasonic"] = aggregate(ring)
            table.setdefault(room, {})[lim] = cell
            ran = [c for c in PEERS if cell[c].get("n", 0) > 0]
            if not ran:
                targets.setdefault(room, {})[lim] = {}
                continue
            best = min(ran, key=lambda c: cell[c]["resets_per_100m"])
            targets.setdefault(room, {})[lim] = {
                "best_peer": best,
                **reduction(
                    select(runs, section="grid", room=room, limits=lim, controller="lookahead"),
                    select(runs, section="grid", room=room, limits=lim, controller=best),
                ),
            }
    extra: dict[str, Any] = {}
    for section, rs in (("unseen", unseen), ("train", train)):
        for room in rs:
            cell = {}
            for c in {r["controller"] for r in select(runs, section=section, room=room)}:
                cell[c] = aggregate(select(runs, section=section, room=room, controller=c))
            peers = [c for c in cell if c in PEERS]
            if not peers:
                continue
            best = min(peers, key=lambda c: cell[c]["resets_per_100m"])
            extra.setdefault(section, {})[room] = {
                "cells": cell,
                "best_peer": best,
                **reduction(
                    select(runs, section=section, room=room, controller="lookahead"),
                    select(runs, section=section, room=room, controller=best),
                ),
            }
    wtable: dict[str, Any] = {}
    for room in WORLD_ROOMS:
        for w in worlds:
            for c in WORLD_CONTROLLERS:
                sel = select(runs, section="worlds", room=room, world=w, controller=c)
                if sel:
                    wtable.setdefault(room, {}).setdefault(w, {})[c] = aggregate(sel)
    mtable: dict[str, Any] = {}
    for n in multi_ns:
        for c in MULTI_CONTROLLERS:
            sel = [r for r in mruns if r["walkers"] == n and r["controller"] == c]
            if not sel:
                continue
            walkers = [w for r in sel for w in r["per_walker"]]
            agg = aggregate(walkers)
            contacts = np.array([r["contacts"] for r in sel], dtype=float)
            agg.update(
                contacts_total=int(contacts.sum()),
                contacts_per_trial=float(contacts.mean()),
                contacts_ci95=ci95(contacts),
                min_separation_m=float(min(r["min_separation_m"] for r in sel)),
                person_resets=float(np.mean([w["person_resets"] for w in walkers])),
            )
            mtable.setdefault(str(n), {})[c] = agg
        ordered = sorted(mruns, key=lambda r: r["trial"])  # pair the same trials and walkers
        sel_b = [
            dict(w)
            for r in ordered
            if r["walkers"] == n and r["controller"] == "apf-bachmann"
            for w in r["per_walker"]
        ]
        sel_o = [
            dict(w)
            for r in ordered
            if r["walkers"] == n and r["controller"] == "lookahead"
            for w in r["per_walker"]
        ]
        for i, w in enumerate(sel_b):
            w["seed"] = i
        for i, w in enumerate(sel_o):
            w["seed"] = i
        mtable[str(n)]["target_vs_apf-bachmann"] = reduction(sel_o, sel_b)
    violations = {
        c: int(sum(int(r["limit_violations"]) for r in runs if r["controller"] == c))
        for c in sorted({r["controller"] for r in runs})
    }
    for r in mruns:
        violations[r["controller"] + "@multi"] = violations.get(
            r["controller"] + "@multi", 0
        ) + int(sum(w["limit_violations"] for w in r["per_walker"]))
    return {
        "table": table,
        "targets": targets,
        "extra": extra,
        "worlds": wtable,
        "multi": mtable,
        "limit_violations_by_controller": violations,
    }


def _cell(a: dict[str, Any] | None) -> str:
    if not a or a.get("n", 0) == 0:
        return ""
    forced = f" f{a['forced_resets']:.1f}" if a["forced_resets"] >= 0.05 else ""
    return (
        f"{a['resets_per_100m']:.2f} ± {a['resets_per_100m_ci95']:.2f} / "
        f"{a['mean_virtual_distance_between_resets_m']:.1f} ± "
        f"{a['mean_virtual_distance_between_resets_m_ci95']:.1f}{forced}"
    )


def _red(t: dict[str, Any]) -> str:
    if "reduction" not in t or "best_peer" not in t:
        return ""
    return f"{_pct(t)} vs {t['best_peer']}"


def _pct(t: dict[str, Any]) -> str:
    if "ci95_lo" not in t:
        return f"{100 * t['reduction']:.0f} % (n={t.get('n_pairs', 0)}, no interval)"
    return f"{100 * t['reduction']:.0f} % [{100 * t['ci95_lo']:.0f}, {100 * t['ci95_hi']:.0f}]"


def report(res: dict[str, Any], markdown: bool) -> None:
    """Print every table (Markdown, for benchmarks/README.md, or plain)."""
    text = markdown_tables(res)
    print(text if markdown else text.replace("**", ""))


def markdown_tables(res: dict[str, Any]) -> str:
    """Every table of a result, in Markdown (benchmarks/report.py puts it in the README)."""
    table = res["table"]
    rooms = tuple(table)
    out: list[str] = []
    for lim in LIMITS:
        out.append(
            f"\n**{lim} limits** - resets per 100 m / mean virtual m between resets "
            "(mean ± 95% CI over the paths; fN = forced resets per run)\n"
        )
        names = [c for c in table[rooms[0]][lim]]
        rows = [[c, *[_cell(table[r][lim].get(c)) for r in rooms]] for c in names]
        rows = [row for row in rows if any(row[1:])]  # controllers not run: no row
        if not rows:
            out.pop()
            continue
        rows.append(
            ["**lookahead vs the best peer**", *[_red(res["targets"][r][lim]) for r in rooms]]
        )
        out.append(md_table(["controller", *rooms], rows))
    for section, title in (
        (
            "train",
            "TRAINING rooms and seeds 100-105 (in-sample: lookahead's parameters were chosen here)",
        ),
        ("unseen", "rooms the grid does not contain, seeds 0-5 (out-of-sample)"),
    ):
        ex = res["extra"].get(section, {})
        if not ex:
            continue
        out.append(f"\n**{title}**, imperceptible limits\n")
        erooms = list(ex)
        names = sorted(
            {c for r in erooms for c in ex[r]["cells"]}, key=lambda c: (c not in SPOTLIGHT, c)
        )
        rows = [[c, *[_cell(ex[r]["cells"].get(c)) for r in erooms]] for c in names]
        rows.append(["**lookahead vs the best peer**", *[_red(ex[r]) for r in erooms]])
        out.append(md_table(["controller", *erooms], rows))
    if res.get("worlds"):
        out.append("\n**virtual worlds with walls** (paths inside them), imperceptible limits\n")
        cols = [(room, w) for room in res["worlds"] for w in res["worlds"][room]]
        names = list(WORLD_CONTROLLERS)
        rows = [[c, *[_cell(res["worlds"][room][w].get(c)) for room, w in cols]] for c in names]
        out.append(md_table(["controller", *[f"{room} / {w}" for room, w in cols]], rows))
    if res.get("multi"):
        out.append(
            "\n**several walkers in square-10**, imperceptible limits: per walker, and "
            "contacts between walkers\n"
        )
        rows = []
        for n, cells in res["multi"].items():
            for c in MULTI_CONTROLLERS:
                a = cells.get(c)
                if not a:
                    continue
                rows.append(
                    [
                        n,
                        c,
                        _cell(a),
                        f"{a['person_resets']:.1f}",
                        f"{a['contacts_total']} "
                        f"({a['contacts_per_trial']:.2f} ± {a['contacts_ci95']:.2f})",
                        f"{a['min_separation_m']:.2f}",
                        str(a["limit_violations_total"]),
                    ]
                )
            t = cells.get("target_vs_apf-bachmann", {})
            if t:
                rows.append(
                    [
                        n,
                        "**lookahead vs apf-bachmann**",
                        _pct(t),
                        "",
                        "",
                        "",
                        "",
                    ]
                )
        out.append(
            md_table(
                [
                    "walkers",
                    "controller",
                    "resets per 100 m / m between resets (per walker)",
                    "person resets per walker",
                    "contacts total (per trial)",
                    "min separation m",
                    "limit violations",
                ],
                rows,
            )
        )
    ring_rows = []
    for room in rooms:
        for lim in LIMITS:
            a, b = (
                table[room][lim].get("potential-field"),
                table[room][lim].get("potential-field@ultrasonic"),
            )
            if a and b and a.get("n") and b.get("n"):
                ring_rows.append(
                    [
                        room,
                        lim,
                        _cell(a),
                        _cell(b),
                        f"{a['mean_wall_distance_m']:.2f} / {b['mean_wall_distance_m']:.2f}",
                        f"{a['min_wall_distance_m']:.2f} / {b['min_wall_distance_m']:.2f}",
                    ]
                )
    if ring_rows:
        out.append("\n**the ultrasonic ring against the laser** (potential-field, same paths)\n")
        out.append(
            md_table(
                [
                    "room",
                    "limits",
                    "laser (271 beams)",
                    "ultrasonic ring (8 sonars)",
                    "mean wall distance m (laser / ring)",
                    "min wall distance m (laser / ring)",
                ],
                ring_rows,
            )
        )
    timing = res.get("step_time_median_us", {})
    if timing:
        out.append(
            "\n**controller step, median us** (imperceptible limits; potential-field "
            "with a 1081-beam scan)\n"
        )
        out.append(
            md_table(
                ["controller", "square-10", "court"],
                [[c, f"{v['square-10']:.1f}", f"{v['court']:.1f}"] for c, v in timing.items()],
            )
        )
    viol = res.get("limit_violations_by_controller", {})
    out.append(
        "\nper-frame limit check, frames over the limits in all runs: "
        + ", ".join(f"{c} {v}" for c, v in viol.items())
    )
    return "\n".join(out)


if __name__ == "__main__":
    main()
