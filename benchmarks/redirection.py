"""Redirected-walking benchmark: every controller x both limits x six rooms x N random paths.

The field's protocol (shared/reference/redirected-walking.md 3): the toolkits'
walker (turn in place at 90 deg/s, walk at 1 m/s), OpenRDW RandomTurn paths
(400 m, segments U(2, 8) m, turns U(-180, 180) deg), 2:1 resets at 0.5 m, the
same seeded paths for every controller.  Prints resets per 100 m and mean
virtual distance between resets with 95% intervals, and the controllers' step
times; writes benchmarks/results/redirection.json.

The laser controller (potential-field) sees the room through the simulated
UTM-30LX; the grid uses ``--beams`` beams (default 271, one per degree, for time)
and a subset of paths is ALSO run with the real 1081 beams (``--full-beam-paths``).

    .venv/bin/python benchmarks/redirection.py            # the full grid (~10 min, 2 procs)
    .venv/bin/python benchmarks/redirection.py --quick    # smoke run
"""

from __future__ import annotations

import argparse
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
from freewalk.redirect.base import Observation, UserMotion  # noqa: E402
from freewalk.redirect.registry import CONTROLLERS, make_controller  # noqa: E402
from freewalk.sim.laser import SimulatedLaser  # noqa: E402
from freewalk.sim.paths import make_path  # noqa: E402
from freewalk.sim.rdw import SimConfig, ci95, simulate_run  # noqa: E402

ROOMS = ("square-5", "square-10", "square-20", "ballroom", "court", "l-shaped")
LIMITS = ("dissertation", "imperceptible")
KEYS = (
    "resets",
    "resets_per_100m",
    "mean_virtual_distance_between_resets_m",
    "virtual_distance_m",
    "real_distance_m",
    "forced_resets",
    "min_wall_distance_m",
    "mean_wall_distance_m",
    "mean_center_distance_m",
    "injected_rotation_deg",
    "peak_injected_rate_deg_s",
    "time_in_resets_s",
    "completed",
)


def run_task(task: tuple[str, str, str, int, int, float]) -> dict[str, Any]:
    """One run: (room, controller, limits, seed, beams, length_m) -> metrics."""
    room, ctrl, lim, seed, beams, length = task
    cpu0 = time.process_time()
    plan = load_room(room)
    c = make_controller(ctrl, lim, plan)
    r = simulate_run(
        plan,
        c,
        make_path("random", length, seed=seed),
        config=SimConfig(laser_beams=beams),
        seed=seed,
    )
    m = {k: r.metrics[k] for k in KEYS}
    m.update(
        room=room,
        controller=ctrl,
        limits=lim,
        seed=seed,
        beams=beams,
        cpu_s=time.process_time() - cpu0,
    )
    return m


def aggregate(runs: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {"n": len(runs)}
    for k in (
        "resets",
        "resets_per_100m",
        "mean_virtual_distance_between_resets_m",
        "forced_resets",
        "mean_wall_distance_m",
        "mean_center_distance_m",
        "injected_rotation_deg",
        "virtual_distance_m",
    ):
        v = np.array([float(r[k]) for r in runs])
        out[k] = float(v.mean())
        out[k + "_ci95"] = ci95(v)
    out["min_wall_distance_m"] = float(min(r["min_wall_distance_m"] for r in runs))
    out["completed"] = int(sum(bool(r["completed"]) for r in runs))
    return out


def step_times(n: int = 1500) -> dict[str, Any]:
    """Median controller step time (us) on observations recorded along a walk."""
    rng = np.random.default_rng(0)
    out: dict[str, Any] = {}
    for room in ("square-10", "court"):
        plan = load_room(room)
        laser = SimulatedLaser(plan, seed=0)  # 1081 beams
        lo, hi = np.array(plan.bounds[:2]) + 3.0, np.array(plan.bounds[2:]) - 3.0
        poses = [np.array([*rng.uniform(lo, hi), rng.uniform(-math.pi, math.pi)]) for _ in range(n)]
        poses = [p for p in poses if plan.contains(p[:2])[0]]
        scans = [laser.scan(0.0, p) for p in poses[:300]]
        for name in CONTROLLERS:
            c = make_controller(name, "imperceptible", plan)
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
                t0 = time.perf_counter_ns()
                c.step(m, o)
                times.append(time.perf_counter_ns() - t0)
            out.setdefault(name, {})[room] = statistics.median(times) / 1000.0
    return out


def fmt(mean: float, ci: float, digits: int = 1) -> str:
    return f"{mean:.{digits}f} ± {ci:.{digits}f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: 2 paths of 100 m, 3 rooms")
    ap.add_argument("--paths", type=int, default=20)
    ap.add_argument("--length-m", type=float, default=400.0)
    ap.add_argument("--beams", type=int, default=271, help="laser beams in the grid")
    ap.add_argument(
        "--full-beam-paths",
        type=int,
        default=3,
        help="paths per room/limits ALSO run with 1081 beams",
    )
    ap.add_argument("--procs", type=int, default=2)
    ap.add_argument("--rooms", default=",".join(ROOMS), help="comma-separated rooms")
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/redirection.json"))
    ap.add_argument("--from-json", default=None, help="only print the tables of a saved run")
    ap.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    args = ap.parse_args()
    if args.from_json:
        saved = json.loads(Path(args.from_json).read_text())
        saved_rooms = tuple(saved["table"])
        if args.markdown:
            print_markdown(saved["table"], saved_rooms, saved["step_time_median_us"])
        else:
            print_tables(
                saved["table"],
                saved_rooms,
                saved["step_time_median_us"],
                saved["elapsed_s"],
                args.from_json,
                saved["runs"],
            )
        return
    rooms: tuple[str, ...] = tuple(args.rooms.split(","))
    paths, length, full = args.paths, args.length_m, args.full_beam_paths
    if args.quick:
        rooms, paths, length, full = ("square-10", "ballroom", "l-shaped"), 2, 100.0, 1
        if args.out == str(ROOT / "benchmarks/results/redirection.json"):
            args.out = str(ROOT / "benchmarks/results/redirection_quick.json")
    tasks = [
        (room, c, lim, seed, args.beams, length)
        for room in rooms
        for lim in LIMITS
        for c in CONTROLLERS
        for seed in range(paths)
    ]
    tasks += [
        (room, "potential-field", lim, seed, 1081, length)
        for room in rooms
        for lim in LIMITS
        for seed in range(full)
    ]
    t0 = time.time()
    load0 = os.getloadavg()
    with Pool(args.procs) as pool:
        runs = list(pool.imap_unordered(run_task, tasks, chunksize=4))
    elapsed = time.time() - t0
    timing = step_times(300 if args.quick else 1500)

    table: dict[str, Any] = {}
    for room in rooms:
        for lim in LIMITS:
            for c in CONTROLLERS:
                sel = [
                    r
                    for r in runs
                    if r["beams"] == args.beams
                    and (r["room"], r["limits"], r["controller"]) == (room, lim, c)
                ]
                table.setdefault(room, {}).setdefault(lim, {})[c] = aggregate(sel)
            full_sel = [
                r
                for r in runs
                if (r["room"], r["limits"], r["controller"]) == (room, lim, "potential-field")
                and r["beams"] == 1081
            ]
            if full_sel:
                same = [
                    r
                    for r in runs
                    if (r["room"], r["limits"], r["controller"]) == (room, lim, "potential-field")
                    and r["beams"] == args.beams
                    and r["seed"] < full
                ]
                table[room][lim]["potential-field@1081"] = aggregate(full_sel)
                table[room][lim][f"potential-field@{args.beams}(same paths)"] = aggregate(same)
    ranking: dict[str, dict[str, list[str]]] = {}
    for room in rooms:
        for lim in LIMITS:
            cell = table[room][lim]
            order = sorted(CONTROLLERS, key=lambda c: float(cell[c]["resets_per_100m"]))
            ranking.setdefault(room, {})[lim] = order
    load1 = os.getloadavg()
    result = {
        "benchmark": "redirection",
        "protocol": {
            "walker": "toolkit (90 deg/s in place, 1 m/s within 1 deg)",
            "path": f"random turns, {length:g} m, segments U(2,8) m, turns U(-180,180)",
            "paths_per_cell": paths,
            "seeds": list(range(paths)),
            "reset": "2:1 at 0.5 m",
            "dt_s": SimConfig().dt_s,
            "grid_laser_beams": args.beams,
            "full_beam_paths": full,
            "ci": "95% Student t interval of the mean",
        },
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "procs": args.procs,
            "loadavg_before": load0,
            "loadavg_after": load1,
            "note": "shared with other processes (other helpers' jobs) during the run",
        },
        "elapsed_s": elapsed,
        "cpu_s_all_runs": float(sum(r["cpu_s"] for r in runs)),
        "cpu_note": "elapsed on an idle 2-core machine would be about cpu_s_all_runs / 2",
        "table": table,
        "ranking_by_resets_per_100m": ranking,
        "step_time_median_us": timing,
        "runs": runs,
    }
    write_text_atomic(args.out, json.dumps(result, indent=1))
    print_tables(table, rooms, timing, elapsed, args.out, runs)


def print_tables(
    table: dict[str, Any],
    rooms: tuple[str, ...],
    timing: dict[str, Any],
    elapsed: float,
    out: str,
    runs: list[dict[str, Any]] | None = None,
) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console(width=160)
    for lim in LIMITS:
        t = Table(
            title=f"resets per 100 m | mean virtual m between resets ({lim} limits, mean ± 95% CI)"
        )
        t.add_column("controller")
        for room in rooms:
            t.add_column(room, justify="right")
        names = [*CONTROLLERS, *[k for k in table[rooms[0]][lim] if "@" in k]]
        for c in names:
            cells = []
            for room in rooms:
                a = table[room][lim].get(c)
                if a is None:
                    cells.append("")
                    continue
                forced = f" f{a['forced_resets']:.0f}" if a["forced_resets"] >= 0.5 else ""
                between = fmt(
                    a["mean_virtual_distance_between_resets_m"],
                    a["mean_virtual_distance_between_resets_m_ci95"],
                )
                per100 = fmt(a["resets_per_100m"], a["resets_per_100m_ci95"], 2)
                cells.append(f"{per100} | {between}{forced}")
            t.add_row(c, *cells)
        con.print(t)
    tt = Table(
        title="controller step, median us (imperceptible limits; potential-field with a "
        "1081-beam scan)"
    )
    tt.add_column("controller")
    tt.add_column("square-10", justify="right")
    tt.add_column("court", justify="right")
    for c, v in timing.items():
        tt.add_row(c, f"{v['square-10']:.1f}", f"{v['court']:.1f}")
    con.print(tt)
    con.print(
        f"elapsed {elapsed:.0f} s; wrote {out}  (f = forced resets: wall contact "
        "without a controller reset)"
    )
    cpu = sum(float(r.get("cpu_s", 0.0)) for r in runs) if runs else 0.0
    if cpu:
        con.print(f"CPU time of all runs {cpu:.0f} s (about {cpu / 2:.0f} s on 2 idle cores)")


def print_markdown(table: dict[str, Any], rooms: tuple[str, ...], timing: dict[str, Any]) -> None:
    """The same tables as Markdown (for the README)."""
    for lim in LIMITS:
        print(
            f"\n**{lim} limits** - resets per 100 m / mean virtual m between resets "
            "(mean ± 95% CI over the paths; f = forced resets per run)\n"
        )
        print("| controller | " + " | ".join(rooms) + " |")
        print("|---|" + "---|" * len(rooms))
        names = [*CONTROLLERS, *[k for k in table[rooms[0]][lim] if "@" in k]]
        for c in names:
            cells = []
            for room in rooms:
                a = table[room][lim].get(c)
                if a is None:
                    cells.append("")
                    continue
                forced = f" f{a['forced_resets']:.1f}" if a["forced_resets"] >= 0.05 else ""
                cells.append(
                    f"{a['resets_per_100m']:.2f} ± {a['resets_per_100m_ci95']:.2f} / "
                    f"{a['mean_virtual_distance_between_resets_m']:.1f} ± "
                    f"{a['mean_virtual_distance_between_resets_m_ci95']:.1f}{forced}"
                )
            print(f"| {c} | " + " | ".join(cells) + " |")
    print("\n| controller | step median us, square-10 | court |\n|---|---|---|")
    for c, v in timing.items():
        print(f"| {c} | {v['square-10']:.1f} | {v['court']:.1f} |")


if __name__ == "__main__":
    main()
