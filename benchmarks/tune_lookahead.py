"""Choose the lookahead controller's parameters on TRAINING rooms and paths only.

Training set (none of it in benchmarks/redirection.py): rooms square-7, rect-15x9,
hive (20 x 14 m) and l-shaped-furnished; random 400 m paths with seeds 100-105;
the toolkit walker; imperceptible limits.  Objective: the mean over the rooms of
resets per 100 m relative to ``none`` in the same room.  Coordinate descent from
the defaults over the grid below, one pass (the machine is shared); writes
benchmarks/results/lookahead_tuning.json (every evaluation and the chosen values,
which are then LookaheadConfig's defaults).  The second pass descends on the walker-model
terms (SECOND_PASS) from the first pass's choice:

    .venv/bin/python benchmarks/tune_lookahead.py [--quick]
    .venv/bin/python benchmarks/tune_lookahead.py \
        --keys turn_policy,turn_model_table,reset_weight_expected \
        --out benchmarks/results/lookahead_tuning_model.json

The third pass (THIRD_PASS: the reset's scoring and the free walk's end rule) adds the
small training room square-6 (``--small``); the multi-walker pass (MULTI_PASS, ``--multi``)
scores 4 walkers in square-9 and in square-11 (rooms and trials the benchmark does not
contain), resets per walker relative to ``none`` on the same trials:

    .venv/bin/python benchmarks/tune_lookahead.py --procs 1 --small \
        --keys free_walk_rule,reset_exact,reset_weight_curved,reset_look_m,margin_m \
        --out benchmarks/results/lookahead_tuning_reset.json
    .venv/bin/python benchmarks/tune_lookahead.py --procs 1 --small \
        --keys reset_rule,reset_weight_place,reset_weight_straight \
        --out benchmarks/results/lookahead_tuning_reset2.json
    .venv/bin/python benchmarks/tune_lookahead.py --procs 1 --small \
        --keys weight_next,reset_weight_next --out benchmarks/results/lookahead_tuning_next.json
    .venv/bin/python benchmarks/tune_lookahead.py --procs 1 --multi \
        --keys others_as_walls,reset_weight_user,weight_user,predict_others_s \
        --out benchmarks/results/lookahead_tuning_multi.json

(each pass started from the previous passes' choices, then LookaheadConfig's defaults).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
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
from freewalk.redirect.base import RoomBoundary  # noqa: E402
from freewalk.redirect.limits import get_limits  # noqa: E402
from freewalk.redirect.lookahead import LookaheadConfig, LookaheadController  # noqa: E402
from freewalk.redirect.registry import make_controller  # noqa: E402
from freewalk.sim.multi import simulate_multi  # noqa: E402
from freewalk.sim.paths import make_path  # noqa: E402
from freewalk.sim.rdw import SimConfig, simulate_run  # noqa: E402

SECOND_PASS = ("turn_policy", "turn_model_table", "reset_weight_expected", "weight_expected")
THIRD_PASS = (
    "free_walk_rule",
    "reset_exact",
    "reset_rule",
    "reset_weight_straight",
    "reset_weight_curved",
    "reset_look_m",
    "margin_m",
    "weight_next",
    "reset_weight_next",
)
MULTI_PASS = (
    "others_as_walls",
    "reset_weight_user",
    "weight_user",
    "person_clearance_m",
    "predict_others_s",
)
TRAIN_ROOMS = ("square-7", "rect-15x9", "hive", "l-shaped-furnished")
SMALL_TRAIN_ROOM = "square-6"  # --small: a training room of the benchmark's smallest sizes
TRAIN_SEEDS = tuple(range(100, 106))
# --multi: several walkers in a training room, trials (path seeds 1000 t + k) none of the
# benchmark's (square-10, trials 0-5).
MULTI_TRAIN = (("square-9", 4), ("square-11", 4))
MULTI_TRIALS = tuple(range(100, 103))
GRID: dict[str, list[Any]] = {
    "look_m": [1.0, 3.0],
    "weight_place": [0.25, 1.0],
    "weight_value": [0.25],
    "turn_predict_s": [0.35, 0.75],
    "turn_probe_deg": [10.0, 30.0],
    "reset_look_m": [2.0, 4.0],
    "reset_weight_place": [0.5, 2.0],
    "reset_weight_straight": [0.5, 2.0],
    "horizon_m": [8.0, 16.0],
    # The walker-model terms (the second pass, SECOND_PASS):
    "turn_policy": [True, False],
    "turn_model_table": ["value", "start"],
    "reset_weight_expected": [0.0, 0.5],
    "weight_expected": [0.0, 0.5],
    # The third pass (THIRD_PASS): the free walk's end rule and the reset's exact scoring.
    "free_walk_rule": ["approach"],
    "reset_exact": [True],
    "reset_rule": ["approach"],
    "reset_weight_curved": [0.5, 1.0],
    "margin_m": [0.0, 0.2],
    "weight_next": [0.25, 0.5, 1.0],
    "reset_weight_next": [0.5, 1.0],
    # Several walkers (MULTI_PASS, --multi):
    "others_as_walls": [True],
    "reset_weight_user": [1.0, 4.0],
    "weight_user": [1.0, 8.0],
    "person_clearance_m": [0.9, 1.6],
    "predict_others_s": [2.0, 4.0],
}


def run(task: tuple[str, str, int, int, str]) -> float:
    """One training run: (kind "single" | "multi", room, walkers, seed or trial, config)."""
    kind, room, n, seed, cfg_json = task
    if kind == "multi":
        return run_multi((room, n, seed, cfg_json))
    plan = load_room(room)
    if cfg_json == "none":
        c: Any = make_controller("none", "imperceptible", plan)
    else:
        cfg = LookaheadConfig(**json.loads(cfg_json))
        c = LookaheadController(get_limits("imperceptible"), RoomBoundary.from_plan(plan), cfg)
    return float(
        simulate_run(plan, c, make_path("random", 400.0, seed=seed)).metrics["resets_per_100m"]
    )


def run_multi(task: tuple[str, int, int, str]) -> float:
    """Mean resets per 100 m per walker of one multi-walker training trial."""
    room, n, trial, cfg_json = task
    plan = load_room(room)
    lim = get_limits("imperceptible")
    if cfg_json == "none":
        ctrls: list[Any] = [make_controller("none", "imperceptible", plan) for _ in range(n)]
    else:
        cfg = LookaheadConfig(**json.loads(cfg_json))
        ctrls = [LookaheadController(lim, RoomBoundary.from_plan(plan), cfg) for _ in range(n)]
    paths = [make_path("random", 400.0, seed=1000 * trial + k) for k in range(n)]
    r = simulate_multi(plan, ctrls, paths, config=SimConfig(laser_beams=271), seed=trial)
    return float(np.mean([m["resets_per_100m"] for m in r.walkers]))


Cell = tuple[str, str, int]  # (kind, room, walkers)


def evaluate(
    pool: Any,
    params: dict[str, Any] | str,
    cells: list[tuple[Cell, tuple[int, ...]]],
    base: dict[Cell, float] | None = None,
) -> tuple[float, dict[str, float]]:
    """The objective (mean over cells of resets per 100 m / those of ``none``) and each
    cell's ratio (or, with base None, its resets per 100 m)."""
    cfg = params if isinstance(params, str) else json.dumps(params)
    tasks = [(*cell, s, cfg) for cell, seeds in cells for s in seeds]
    vals = iter(pool.map(run, tasks))
    per: dict[str, float] = {}
    for cell, seeds in cells:
        mean = float(np.mean([next(vals) for _ in seeds]))
        per[_label(cell)] = mean / base[cell] if base is not None else mean
    return float(np.mean(list(per.values()))), per


def _label(cell: Cell) -> str:
    kind, room, n = cell
    return room if kind == "single" else f"{room} x{n}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 rooms, 2 seeds, one pass")
    ap.add_argument("--procs", type=int, default=2)
    ap.add_argument("--passes", type=int, default=1)
    ap.add_argument(
        "--keys",
        default=",".join(k for k in GRID if k not in (*SECOND_PASS, *THIRD_PASS, *MULTI_PASS)),
        help="the parameters to descend on (comma-separated; the others keep their defaults)",
    )
    ap.add_argument("--out", default=None, help="default: benchmarks/results/lookahead_tuning.json")
    ap.add_argument(
        "--small", action="store_true", help=f"add the training room {SMALL_TRAIN_ROOM}"
    )
    ap.add_argument(
        "--multi",
        action="store_true",
        help="objective on several walkers: "
        + ", ".join(f"{n} in {r}" for r, n in MULTI_TRAIN)
        + f", trials {MULTI_TRIALS[0]}-{MULTI_TRIALS[-1]}",
    )
    args = ap.parse_args()
    keys = tuple(args.keys.split(","))
    rooms, seeds, passes = TRAIN_ROOMS, TRAIN_SEEDS, args.passes
    if args.small:
        rooms = (*rooms, SMALL_TRAIN_ROOM)
    if args.quick:
        rooms, seeds, passes = TRAIN_ROOMS[:2], TRAIN_SEEDS[:2], 1
    cells: list[tuple[Cell, tuple[int, ...]]] = [(("single", r, 1), seeds) for r in rooms]
    if args.multi:
        cells = [(("multi", r, n), MULTI_TRIALS) for r, n in MULTI_TRAIN]
    t0 = time.time()
    load0 = os.getloadavg()
    with Pool(args.procs) as pool:
        _, none = evaluate(pool, "none", cells)
        base = {cell: none[_label(cell)] for cell, _ in cells}
        defaults = dataclasses.asdict(LookaheadConfig())
        best = {k: defaults[k] for k in keys}
        best_score, per = evaluate(pool, best, cells, base)
        history = [{"params": dict(best), "score": best_score, "per_cell": per}]
        print(f"start {best_score:.4f} {best} {per}", flush=True)
        for _ in range(passes):
            for key in keys:
                for v in GRID[key]:
                    if v == best[key]:
                        continue
                    trial = dict(best, **{key: v})
                    score, per = evaluate(pool, trial, cells, base)
                    history.append({"params": trial, "score": score, "per_cell": per})
                    print(f"{key}={v}: {score:.4f} {per}", flush=True)
                    if score < best_score - 1e-4:
                        best, best_score = trial, score
                        print(f"  -> best {best_score:.4f}", flush=True)
    name = "lookahead_tuning_quick.json" if args.quick else "lookahead_tuning.json"
    out = Path(args.out) if args.out else ROOT / "benchmarks/results" / name
    result = {
        "benchmark": "lookahead parameter choice (training rooms only)",
        "train_cells": [
            {"kind": k, "room": r, "walkers": n, "seeds": list(ss)} for (k, r, n), ss in cells
        ],
        "limits": "imperceptible",
        "objective": "mean over the cells of resets per 100 m (per walker) / those of 'none'",
        "none_resets_per_100m": none,
        "chosen": best,
        "chosen_score": best_score,
        "evaluations": history,
        "elapsed_s": time.time() - t0,
        "machine": {
            "loadavg_before": load0,
            "loadavg_after": os.getloadavg(),
            "cpus": os.cpu_count(),
            "note": "shared with other helpers' jobs",
        },
    }
    write_text_atomic(out, json.dumps(result, indent=1))
    print(f"chosen {best} score {best_score:.4f}; wrote {out}")


if __name__ == "__main__":
    main()
