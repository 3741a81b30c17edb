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
from freewalk.sim.paths import make_path  # noqa: E402
from freewalk.sim.rdw import simulate_run  # noqa: E402

SECOND_PASS = ("turn_policy", "turn_model_table", "reset_weight_expected", "weight_expected")
TRAIN_ROOMS = ("square-7", "rect-15x9", "hive", "l-shaped-furnished")
TRAIN_SEEDS = tuple(range(100, 106))
GRID: dict[str, list[Any]] = {
    "look_m": [1.0, 3.0],
    "weight_place": [0.25, 1.0],
    "weight_value": [0.25],
    "turn_predict_s": [0.35, 0.75],
    "turn_probe_deg": [10.0, 30.0],
    "reset_look_m": [2.0, 4.0],
    "reset_weight_place": [0.5, 2.0],
    "horizon_m": [8.0, 16.0],
    # The walker-model terms (the second pass, SECOND_PASS):
    "turn_policy": [True, False],
    "turn_model_table": ["value", "start"],
    "reset_weight_expected": [0.0, 0.5],
    "weight_expected": [0.0, 0.5],
}


def run(task: tuple[str, int, str]) -> float:
    room, seed, cfg_json = task
    plan = load_room(room)
    if cfg_json == "none":
        c: Any = make_controller("none", "imperceptible", plan)
    else:
        cfg = LookaheadConfig(**json.loads(cfg_json))
        c = LookaheadController(get_limits("imperceptible"), RoomBoundary.from_plan(plan), cfg)
    return float(
        simulate_run(plan, c, make_path("random", 400.0, seed=seed)).metrics["resets_per_100m"]
    )


def evaluate(
    pool: Any,
    params: dict[str, Any],
    rooms: tuple[str, ...],
    seeds: tuple[int, ...],
    base: dict[str, float],
) -> float:
    tasks = [(r, s, json.dumps(params)) for r in rooms for s in seeds]
    vals = pool.map(run, tasks)
    per_room = [
        np.mean(vals[i * len(seeds) : (i + 1) * len(seeds)]) / base[r] for i, r in enumerate(rooms)
    ]
    return float(np.mean(per_room))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 rooms, 2 seeds, one pass")
    ap.add_argument("--procs", type=int, default=2)
    ap.add_argument("--passes", type=int, default=1)
    ap.add_argument(
        "--keys",
        default=",".join(k for k in GRID if k not in SECOND_PASS),
        help="the parameters to descend on (comma-separated; the others keep their defaults)",
    )
    ap.add_argument("--out", default=None, help="default: benchmarks/results/lookahead_tuning.json")
    args = ap.parse_args()
    keys = tuple(args.keys.split(","))
    rooms, seeds, passes = TRAIN_ROOMS, TRAIN_SEEDS, args.passes
    if args.quick:
        rooms, seeds, passes = TRAIN_ROOMS[:2], TRAIN_SEEDS[:2], 1
    t0 = time.time()
    load0 = os.getloadavg()
    with Pool(args.procs) as pool:
        none = pool.map(run, [(r, s, "none") for r in rooms for s in seeds])
        base = {
            r: float(np.mean(none[i * len(seeds) : (i + 1) * len(seeds)]))
            for i, r in enumerate(rooms)
        }
        defaults = dataclasses.asdict(LookaheadConfig())
        best = {k: defaults[k] for k in keys}
        best_score = evaluate(pool, best, rooms, seeds, base)
        history = [{"params": dict(best), "score": best_score}]
        print(f"start {best_score:.4f} {best}", flush=True)
        for _ in range(passes):
            for key in keys:
                for v in GRID[key]:
                    if v == best[key]:
                        continue
                    trial = dict(best, **{key: v})
                    score = evaluate(pool, trial, rooms, seeds, base)
                    history.append({"params": trial, "score": score})
                    print(f"{key}={v}: {score:.4f}", flush=True)
                    if score < best_score - 1e-4:
                        best, best_score = trial, score
                        print(f"  -> best {best_score:.4f}", flush=True)
    name = "lookahead_tuning_quick.json" if args.quick else "lookahead_tuning.json"
    out = Path(args.out) if args.out else ROOT / "benchmarks/results" / name
    result = {
        "benchmark": "lookahead parameter choice (training rooms only)",
        "train_rooms": list(rooms),
        "train_seeds": list(seeds),
        "limits": "imperceptible",
        "objective": "mean over rooms of resets per 100 m / resets per 100 m of 'none'",
        "none_resets_per_100m": base,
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
