"""The dissertation's redirected-walking experiments (Ch. VI-C, Figures 73, 75, 77, 78), simulated.

``potential-field`` with the dissertation's gains, the simulated UTM-30LX (1081
beams), a walker that turns while walking (the experiments had a person), in the
ballroom (48 x 15 m) and the basketball court, on the two instructions of the
dissertation: "walk in a straight line" and "walk randomly".  The real path is
drawn in blue and the virtual path in red over the room, as in the figures, and
the script states how far the virtual path went (its extent from the start and
how far beyond the walls it reached) and whether the real path needed a reset.

The court: the walkable area of the built-in ``court`` is the 22 x 35 m court
inside a 28 x 41 m hall; the laser sees the hall's walls and bleachers, not the
painted lines, so the court is run twice: ``court`` (leaving the court lines
counts as a forced reset) and ``court-hall`` (the hall floor up to the
bleachers and walls is walkable, as the laser sees it).

The second part (``--conditions``, on by default) asks what the dissertation's
walks with no reset (Fig. 73-78) need: a factorial over the walker (``human``:
turns at up to 90 deg/s, gain 2 /s; ``human-gentle``: 30 deg/s, gain 0.5 /s;
``toolkit``: turns in place), the order of the two overrides of Fig. 72 (near
first, as the text lists them, or front first), and the limits (dissertation:
13 deg/m uncapped; imperceptible: 7.64 deg/m capped), in the ballroom and the
court hall, on the straight walk (100 m, and 70 m: the length Fig. 73 shows) and
five random walks (271 beams, as the
redirection grid), counting the runs with no reset.  A condition "gives the
dissertation's figures" when every one of its runs needs no reset.

    .venv/bin/python benchmarks/dissertation_experiments.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from freewalk.logs.rooms import load_room  # noqa: E402
from freewalk.redirect.limits import get_limits  # noqa: E402
from freewalk.redirect.potential_field import (  # noqa: E402
    PotentialFieldConfig,
    PotentialFieldController,
)
from freewalk.redirect.registry import make_controller  # noqa: E402
from freewalk.sim.paths import make_path  # noqa: E402
from freewalk.sim.rdw import SimConfig, simulate_run  # noqa: E402
from freewalk.sim.walkers import make_walker  # noqa: E402
from freewalk.viz.paths import plot_paths  # noqa: E402
from freewalk.world.floorplan import FloorPlan  # noqa: E402

OUT = ROOT / "benchmarks" / "results"


def rooms() -> dict[str, tuple[FloorPlan, np.ndarray]]:
    """Room and start pose [x, y, theta]: near one end, on the centre line, facing along it."""
    court = load_room("court")
    hall = FloorPlan(
        name="court-hall",
        walls=court.walls,
        obstacles=court.obstacles,
        description="the court's hall, walkable up to the walls and bleachers",
    )
    return {
        "ballroom": (load_room("ballroom"), np.array([5.0, 7.5, 0.0])),
        "court": (court, np.array([14.0, 8.0, math.pi / 2])),
        "court-hall": (hall, np.array([14.0, 8.0, math.pi / 2])),
    }


CONDITION_WALKERS = ("human", "human-gentle", "toolkit")
ORDERS = ("near-first", "front-first")


def conditions(seeds: int, scale: float, beams: int) -> list[dict[str, Any]]:
    """The factorial of walker x override order x limits x room x instruction."""
    out = []
    for room, (plan, start) in rooms().items():
        if room == "court":
            continue  # the laser sees the hall: court-hall is the fair reading
        for kind in ("walk-straight", "walk-straight-70", "walk-randomly"):
            for walker in CONDITION_WALKERS:
                for order in ORDERS:
                    for limits in ("dissertation", "imperceptible"):
                        resets = []
                        for seed in range(seeds if kind == "walk-randomly" else 1):
                            base = "walk-straight" if kind == "walk-straight-70" else kind
                            full = 70.0 if kind == "walk-straight-70" else make_path(base).length_m
                            vp = make_path(base, full * scale, seed=seed)
                            ctrl = PotentialFieldController(
                                get_limits(limits),
                                PotentialFieldConfig(front_first=order == "front-first"),
                            )
                            r = simulate_run(
                                plan,
                                ctrl,
                                vp,
                                walker=make_walker(walker),
                                start=start,
                                config=SimConfig(laser_beams=beams),
                                seed=seed,
                            )
                            resets.append(int(r.metrics["resets"]))
                        out.append(
                            {
                                "room": room,
                                "path": kind,
                                "walker": walker,
                                "override_order": order,
                                "limits": limits,
                                "resets": resets,
                                "runs_with_no_reset": sum(x == 0 for x in resets),
                                "runs": len(resets),
                                "gives_the_figures": all(x == 0 for x in resets),
                            }
                        )
    return out


def print_conditions(rows: list[dict[str, Any]]) -> None:
    print(
        "\n| room | instruction | walker | overrides | limits | resets per run "
        "| runs with no reset |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        mark = " **(as the figures)**" if r["gives_the_figures"] else ""
        print(
            f"| {r['room']} | {r['path']} | {r['walker']} | {r['override_order']} | "
            f"{r['limits']} | {', '.join(map(str, r['resets']))} | "
            f"{r['runs_with_no_reset']} / {r['runs']}{mark} |"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter paths, 181 beams, one seed")
    ap.add_argument("--seeds", type=int, default=5, help="random walks per room")
    ap.add_argument("--no-conditions", action="store_true", help="skip the factorial")
    ap.add_argument("--conditions-only", action="store_true", help="only the factorial")
    args = ap.parse_args()
    beams = 181 if args.quick else 1081
    seeds = 1 if args.quick else args.seeds
    scale = 0.3 if args.quick else 1.0
    t0 = time.time()
    rows: list[dict[str, Any]] = []
    for room, (plan, start) in ({} if args.conditions_only else rooms()).items():
        for kind in ("walk-straight", "walk-randomly"):
            for limits in ("dissertation", "imperceptible"):
                for seed in range(seeds if kind == "walk-randomly" else 1):
                    vp = make_path(kind, make_path(kind).length_m * scale, seed=seed)
                    for buffer in (0.5, 0.0):
                        ctrl = make_controller(
                            "potential-field", limits, plan, reset_buffer_m=buffer
                        )
                        r = simulate_run(
                            plan,
                            ctrl,
                            vp,
                            walker=make_walker("human"),
                            start=start,
                            config=SimConfig(laser_beams=beams),
                            seed=seed,
                        )
                        m = r.metrics
                        fig = None
                        if seed == 0 and buffer == 0.5:
                            tag = "_quick" if args.quick else ""
                            fig = OUT / f"dissertation_{room}_{kind}_{limits}{tag}.png"
                            plot_paths(
                                r.real_xy,
                                r.virtual_xy,
                                plan,
                                fig,
                                resets_xy=r.resets_xy,
                                title=(
                                    f"potential-field, {limits} limits, {room}, {kind}:"
                                    f" real blue, virtual red\nvirtual path "
                                    f"{m['virtual_distance_m']:.0f} m, reaches "
                                    f"{m['virtual_max_beyond_walls_m']:.0f} m beyond"
                                    f" the walls; resets {m['resets']}"
                                ),
                            )
                        rows.append(
                            {
                                "room": room,
                                "path": kind,
                                "limits": limits,
                                "seed": seed,
                                "reset_buffer_m": buffer,
                                "laser_beams": beams,
                                "start": [
                                    float(start[0]),
                                    float(start[1]),
                                    math.degrees(float(start[2])),
                                ],
                                "figure": None if fig is None else str(fig.relative_to(ROOT)),
                                **{
                                    k: m[k]
                                    for k in (
                                        "virtual_distance_m",
                                        "real_distance_m",
                                        "resets",
                                        "forced_resets",
                                        "min_wall_distance_m",
                                        "mean_wall_distance_m",
                                        "virtual_extent_m",
                                        "virtual_max_beyond_walls_m",
                                        "real_left_room",
                                        "injected_rotation_deg",
                                        "peak_injected_rate_deg_s",
                                        "completed",
                                    )
                                },
                            }
                        )
    cond = [] if args.no_conditions else conditions(seeds, scale, 91 if args.quick else 271)
    result = {
        "benchmark": "dissertation_experiments",
        "conditions": cond,
        "controller": "potential-field",
        "walker": "human (turns while walking, 1 m/s)",
        "elapsed_s": time.time() - t0,
        "machine_note": f"shared with other processes during the run; loadavg {os.getloadavg()}",
        "runs": rows,
    }
    name = "dissertation_experiments_quick.json" if args.quick else "dissertation_experiments.json"
    if args.conditions_only:  # keep the saved main table: the factorial goes to its own file
        name = name.replace("experiments", "conditions")
    write_text_atomic(OUT / name, json.dumps(result, indent=1))
    print(
        f"{'room':10s} {'path':14s} {'limits':13s} seed buf  virt_m  extent_m beyond_m "
        "resets forced min_wall_m"
    )
    for r in rows:
        print(
            f"{r['room']:10s} {r['path']:14s} {r['limits']:13s} {r['seed']:4d} "
            f"{r['reset_buffer_m']:.1f} {r['virtual_distance_m']:7.1f} "
            f"{r['virtual_extent_m']:9.1f} {r['virtual_max_beyond_walls_m']:8.1f} "
            f"{r['resets']:6d} {r['forced_resets']:6d} {r['min_wall_distance_m']:10.2f}"
        )
    if cond:
        print_conditions(cond)
    print(f"elapsed {time.time() - t0:.0f} s; wrote {OUT / name}")


if __name__ == "__main__":
    main()
