"""Benchmark: separated map building + localisation, and real-time line SLAM.

Simulated UTM-30LX (1081 beams, 40 Hz, datasheet noise) carried at 1.3 m/s:

* localisation: a map is built by the separated process (Ch. IV-B) from a 30 m
  loop walk ("a small circle around the environment is suggested"), then a
  second, random walk of 120 m is localised against it (Ch. IV-C).  Errors
  are measured in the map's frame against the truth, with no alignment (the map's
  own error is part of them); RMS and 99th percentile of the position error.
* line SLAM (Ch. III-G): the 100 m loop in the court (and the ballroom and the
  corridor), end-point error, for every merge rule, with and without the
  line-feature correction, side by side.
* the corridor (2.5 x 60 m): the errors split along and across the corridor.
* time per call, one thread (BLAS pinned to one thread): median and 95th
  percentile CPU ms of this process per localisation / per SLAM cycle (the
  machine is shared, so the wall clock, also recorded, is inflated by others).

Run: .venv/bin/python benchmarks/localization.py [--quick]
Writes benchmarks/results/localization.json (atomically) and prints a table.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from freewalk.geometry.angles import wrap_angle  # noqa: E402
from freewalk.geometry.se2 import se2_compose, se2_inverse  # noqa: E402
from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from freewalk.logs.rooms import load_room  # noqa: E402
from freewalk.mapping.localize import Localizer  # noqa: E402
from freewalk.mapping.mapbuild import build_map_separated  # noqa: E402
from freewalk.mapping.metrics import ate  # noqa: E402
from freewalk.mapping.slam_line import LineSlam, LineSlamConfig  # noqa: E402
from freewalk.sim.carrier import simulate_walk  # noqa: E402
from freewalk.sim.laser import LaserConfig  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "localization.json"


def _errors(est: np.ndarray, gt: np.ndarray, T_world_map: np.ndarray) -> dict[str, float]:
    d = est[:, :2] - gt[:, :2]
    e = np.hypot(d[:, 0], d[:, 1])
    c, s = np.cos(T_world_map[2]), np.sin(T_world_map[2])
    world = d @ np.array([[c, s], [-s, c]])  # the error vector in the room's axes
    return {
        "rms_m": float(np.sqrt(np.mean(e**2))),
        "p99_m": float(np.percentile(e, 99)),
        "max_m": float(e.max()),
        "end_m": float(e[-1]),
        "heading_rms_deg": float(
            np.rad2deg(np.sqrt(np.mean(wrap_angle(est[:, 2] - gt[:, 2]) ** 2)))
        ),
        "ate_aligned_m": ate(est, gt).rmse,
        "x_rms_m": float(np.sqrt(np.mean(world[:, 0] ** 2))),
        "y_rms_m": float(np.sqrt(np.mean(world[:, 1] ** 2))),
        "x_end_m": float(abs(world[-1, 0])),
        "y_end_m": float(abs(world[-1, 1])),
    }


def _ms(wall_s: list[float], cpu_s: list[float]) -> dict[str, float]:
    """Wall and CPU (this process) time per call; under load the CPU time is the cost."""
    a, c = np.asarray(wall_s) * 1e3, np.asarray(cpu_s) * 1e3
    return {
        "p50_ms": float(np.median(c)),
        "p95_ms": float(np.percentile(c, 95)),
        "wall_p50_ms": float(np.median(a)),
        "wall_p95_ms": float(np.percentile(a, 95)),
        "wall_max_ms": float(a.max()),
    }


def localisation(
    room: str,
    map_m: float,
    walk_m: float,
    seed: int,
    laser: LaserConfig | None = None,
    label: str = "",
) -> dict[str, object]:
    plan = load_room(room)
    kind = "loop" if room != "office" else "random"
    mlog = simulate_walk(plan, kind, map_m, seed, laser)
    t0 = time.perf_counter()
    line_map, _ = build_map_separated(mlog.scans)
    build_s = time.perf_counter() - t0
    assert mlog.ground_truth is not None
    T_world_map = mlog.ground_truth.poses[0]
    walk = simulate_walk(plan, "random", walk_m, seed + 100, laser)
    assert walk.ground_truth is not None
    gt = se2_compose(se2_inverse(T_world_map), walk.ground_truth.poses)
    loc = Localizer(line_map, T_init=gt[0])
    est, times, cpu, ok = [], [], [], 0
    for scan in walk.scans:
        t, c = time.perf_counter(), time.process_time()
        r = loc.update(scan)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        est.append(r.T_map_laser)
        ok += r.ok
    return {
        "task": "localise",
        "room": label or room,
        "map_walk_m": map_m,
        "walk_m": walk_m,
        "scans": len(walk.scans),
        "ok": ok,
        "map_segments": len(line_map),
        "map_build_s": build_s,
        **_errors(np.array(est), gt, T_world_map),
        **_ms(times, cpu),
    }


def slam(room: str, length_m: float, seed: int, rule: str, correction: bool) -> dict[str, object]:
    plan = load_room(room)
    log = simulate_walk(plan, "loop", length_m, seed)
    assert log.ground_truth is not None
    T_world_map = log.ground_truth.poses[0]
    gt = se2_compose(se2_inverse(T_world_map), log.ground_truth.poses)
    s = LineSlam(LineSlamConfig(merge_rule=rule, use_correction=correction))
    est, times, cpu, ok, corrected = [], [], [], 0, 0
    for scan in log.scans:
        t, c = time.perf_counter(), time.process_time()
        st = s.update(scan)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        est.append(st.T_map_laser)
        ok += st.ok
        corrected += st.n_pairs_corrected > 0
    return {
        "task": "slam",
        "room": room,
        "walk_m": length_m,
        "merge_rule": rule,
        "correction": correction,
        "scans": len(log.scans),
        "ok": ok,
        "corrected_scans": corrected,
        "map_segments": int(s.segments.shape[0]),
        **_errors(np.array(est), gt, T_world_map),
        **_ms(times, cpu),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short walks, court only")
    args = ap.parse_args()
    rows: list[dict[str, object]] = []
    if args.quick:
        rows.append(localisation("court", 20.0, 15.0, 0))
        rows.append(slam("court", 20.0, 0, "view", True))
    else:
        for room in ("ballroom", "court", "hive"):
            rows.append(localisation(room, 30.0, 120.0, 0))
        rows.append(
            localisation(
                "court",
                30.0,
                120.0,
                0,
                LaserConfig(skew=True, spurious_probability=0.01),
                "court (skew, 1% spurious)",
            )
        )
        rows.append(localisation("corridor", 30.0, 60.0, 0))
        for rule in ("view", "replace", "anchor"):
            for corr in (True, False):
                rows.append(slam("court", 100.0, 0, rule, corr))
        for room in ("ballroom", "corridor"):
            rows.append(slam(room, 100.0, 0, "view", True))
    header = (
        f"{'task':8} {'room':26} {'rule':8} {'corr':5} {'scans':>6} {'ok':>6} "
        f"{'rms m':>8} {'p99 m':>8} {'end m':>8} {'along x':>8} {'p50 ms':>7} "
        f"{'p95 ms':>7} {'wall50':>7}"
    )
    print(header)
    print("-" * len(header))
    for r in rows:
        print(
            f"{r['task']:8} {r['room']!s:26} {r.get('merge_rule', '-')!s:8} "
            f"{r.get('correction', '-')!s:5} {r['scans']:>6} {r['ok']:>6} "
            f"{r['rms_m']:8.4f} {r['p99_m']:8.4f} {r['end_m']:8.4f} {r['x_rms_m']:8.4f} "
            f"{r['p50_ms']:7.2f} {r['p95_ms']:7.2f} {r['wall_p50_ms']:7.2f}"
        )
    doc = {
        "benchmark": "localization",
        "quick": args.quick,
        "machine": {
            "python": platform.python_version(),
            "cpu_count": os.cpu_count(),
            "note": "2 cores shared with other processes during the run; "
            "BLAS pinned to one thread; p50_ms/p95_ms are CPU time of "
            "this process per call (time.process_time), wall_* wall "
            "clock",
            "load_avg_1min": os.getloadavg()[0],
        },
        "laser": "simulated UTM-30LX, 1081 beams, 40 Hz, datasheet noise",
        "errors": "position error in the map frame against the truth, no alignment; "
        "x = along the room's x axis (along the corridor)",
        "rows": rows,
    }
    out = OUT.with_name("localization_quick.json") if args.quick else OUT  # ignored by git
    write_text_atomic(out, json.dumps(doc, indent=1) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
