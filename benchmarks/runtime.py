"""The integrated runtime's targets, measured.

1. ``make demo`` itself: the default demo (court, potential-field, 10 simulated
   minutes, recording on) -- total wall time, the session's real-time factor, and the
   per-frame work (locomotion + redirection + amortised localisation) p50/p99 at
   60 Hz frames with a 200 Hz foot IMU, 100 Hz head IMU and 40 Hz 1081-beam laser.
   Per-frame work is given as wall time and as the loop thread's CPU time: on a
   shared, loaded machine the wall figure includes time the process was not
   scheduled at all.
2. The same per-frame figures for an absolute controller (s2c), which steers on the
   pose from the amortised localisation in the map.
3. Safety: sessions over several rooms and seeds (potential-field, plus s2c as the
   peer) -- the closest the simulated person came to a wall (the simulator's
   truth), resets, and whether anyone left the walkable area.

``python benchmarks/runtime.py [--quick]`` prints a table and writes
``benchmarks/results/runtime.json`` (``runtime-quick.json`` for --quick).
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

from freewalk.apps.demo import DemoConfig, run_demo
from freewalk.logs.atomic import write_text_atomic

RESULTS = Path(__file__).resolve().parent / "results" / "runtime.json"
KEYS = (
    "virtual_distance_m",
    "real_distance_m",
    "resets",
    "min_wall_distance_m",
    "left_walk_area",
    "injected_rotation_deg",
    "frame_ms_p50",
    "frame_ms_p99",
    "frame_cpu_ms_p50",
    "frame_cpu_ms_p99",
    "localization_cpu_ms_per_frame",
    "frame_amortised_cpu_ms_p99",
    "real_estimate_rmse_m",
    "realtime_factor",
    "elapsed_s",
    "faults",
    "localization",
)


def _session(args: tuple[str, str, int, float, bool]) -> dict[str, Any]:
    room, controller, seed, minutes, record = args
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        summary = run_demo(
            DemoConfig(room=room, controller=controller, seed=seed, minutes=minutes, record=record),
            Path(tmp) / "run",
        )
        total = time.perf_counter() - t0
    row = {
        "room": room,
        "controller": controller,
        "seed": seed,
        "minutes": minutes,
        "record": record,
        "total_wall_s": total,
    }
    row.update({k: summary.get(k) for k in KEYS})
    return row


def run(quick: bool = False) -> dict[str, Any]:
    """Measure everything; returns the JSON document."""
    minutes = 1.0 if quick else 10.0
    load_before = os.getloadavg()
    demo = _session(("court", "potential-field", 0, minutes, True))
    absolute = _session(("court", "s2c", 0, 0.5 if quick else 2.0, False))
    if quick:
        sweep = [("square-10", "potential-field", 1, 0.5, False)]
    else:
        sweep = [
            (room, "potential-field", seed, 3.0, False)
            for room in ("court", "ballroom", "hive", "square-10")
            for seed in (1, 2)
        ]
        sweep += [(room, "s2c", 1, 3.0, False) for room in ("court", "hive")]
    with get_context("spawn").Pool(2) as pool:
        safety = pool.map(_session, sweep)
    walls = [
        r["min_wall_distance_m"] for r in [demo, *safety] if r["controller"] == "potential-field"
    ]
    return {
        "benchmark": "runtime",
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_average_before": load_before,
            "load_average_after": os.getloadavg(),
            "note": "a shared machine: other processes ran during the measurement; "
            "wall-time figures include time this process was not scheduled",
        },
        "quick": quick,
        "targets": {
            "frame_ms_p99": 2.0,
            "realtime_factor": 10.0,
            "min_wall_distance_m": 0.3,
            "demo_total_wall_s": 90.0,
        },
        "demo": demo,
        "absolute_controller": absolute,
        "safety_runs": safety,
        "safety_min_wall_distance_m": min(w for w in walls if w is not None),
        "safety_left_walk_area": any(r["left_walk_area"] for r in [demo, *safety]),
    }


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"
    if isinstance(v, dict):
        return ", ".join(f"{k}={val}" for k, val in v.items()) or "-"
    return str(v)


def print_table(doc: dict[str, Any]) -> None:
    rows = [doc["demo"], doc["absolute_controller"], *doc["safety_runs"]]
    cols = (
        "room",
        "controller",
        "seed",
        "minutes",
        "record",
        "total_wall_s",
        "realtime_factor",
        "frame_ms_p50",
        "frame_ms_p99",
        "frame_cpu_ms_p99",
        "frame_amortised_cpu_ms_p99",
        "min_wall_distance_m",
        "resets",
        "virtual_distance_m",
        "real_estimate_rmse_m",
    )
    widths = [max(len(c), *(len(_fmt(r.get(c))) for r in rows)) for c in cols]
    print(" | ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True)))
    print("-+-".join("-" * w for w in widths))
    for r in rows:
        print(" | ".join(_fmt(r.get(c)).ljust(w) for c, w in zip(cols, widths, strict=True)))
    print(
        f"safety: closest approach to a wall (potential-field runs) "
        f"{doc['safety_min_wall_distance_m']:.3f} m; left the walk area: "
        f"{doc['safety_left_walk_area']}"
    )
    print(
        f"load average before/after: {doc['machine']['load_average_before']} / "
        f"{doc['machine']['load_average_after']}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short smoke run")
    args = parser.parse_args()
    doc = run(quick=args.quick)
    print_table(doc)
    out = RESULTS.with_name("runtime_quick.json") if args.quick else RESULTS
    write_text_atomic(out, json.dumps(doc, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
