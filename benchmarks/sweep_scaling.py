"""Sweep scaling: the redirection benchmark's grid on a local Dask cluster of 1 and of 2 workers.

Runs ``benchmarks/sweeps/redirection.toml`` (1920 walks at 271 beams + 36 at
1081 beams) with ``freewalk.apps.sweep.run_sweep`` twice, each into a fresh
folder: one worker, then two. Reports the wall times, their ratio (target
<= 0.6), the CPU seconds of all walks, the load average before and after each
run (the machine is shared), and whether the two ``walks.parquet`` files are
identical (bytes and values). Writes benchmarks/results/sweep_scaling.json.

    .venv/bin/python benchmarks/sweep_scaling.py            # the full grid (~25 min idle)
    .venv/bin/python benchmarks/sweep_scaling.py --quick    # 3 rooms x 2 paths of 100 m
    .venv/bin/python benchmarks/sweep_scaling.py --workers 2  # rerun 2 workers only

``--workers 2`` reruns only the two-worker run (when other jobs disturbed it) and keeps
the one-worker run of the existing JSON (same spec and walk count, else it refuses); the
JSON says which run was reused and when each was measured.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from freewalk.apps.sweep import SweepConfig, run_sweep  # noqa: E402
from freewalk.apps.sweep_spec import SweepSpec, load_spec  # noqa: E402
from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from mdtable import md_table  # noqa: E402

SPEC = ROOT / "benchmarks/sweeps/redirection.toml"
QUICK_ROOMS = ("square-10", "ballroom", "l-shaped")


def quick_spec(spec: SweepSpec) -> SweepSpec:
    """The smoke subset: 3 rooms, the first 2 paths (1 at 1081 beams), 100 m each."""
    tasks = tuple(
        dataclasses.replace(t, length_m=100.0)
        for t in spec.tasks
        if t.room in QUICK_ROOMS and t.seed < (1 if t.beams == 1081 else 2)
    )
    return SweepSpec(name=spec.name + "-quick", source=spec.source, tasks=tasks)


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def one_run(spec: SweepSpec, workers: int, folder: Path) -> dict[str, Any]:
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    result = run_sweep(spec, folder, SweepConfig(workers=workers, plots=False))
    elapsed = time.perf_counter() - t0
    load1 = os.getloadavg()
    print(
        f"{workers} worker(s): {elapsed:.1f} s, load {load0[0]:.1f} -> {load1[0]:.1f}", flush=True
    )
    return {
        "workers": workers,
        "elapsed_s": elapsed,
        "cpu_s_all_walks": result.counts["cpu_s"],
        "walks_run": result.counts["run"],
        "errors": result.counts["errors"],
        "loadavg_before": load0,
        "loadavg_after": load1,
        "walks_parquet_sha256": sha256(folder / "walks.parquet"),
        "measured_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def reusable_one_worker_run(path: Path, walks: int) -> dict[str, Any] | None:
    """The 1-worker run of an earlier JSON of the same spec and size, else None."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if doc.get("spec") != str(SPEC.relative_to(ROOT)) or doc.get("walks") != walks:
        return None
    one = doc["runs"][0]
    return one if one.get("workers") == 1 else None


def markdown_tables(*docs: dict[str, Any]) -> str:
    """One row per scaling run (the quick one and the full one), in Markdown."""
    rows = []
    for d in docs:
        one, two = d["runs"][0], d["runs"][1]
        rows.append(
            [
                "`--quick`" if d.get("quick") else "full",
                d["walks"],
                f"{one['elapsed_s']:.1f} s",
                f"{two['elapsed_s']:.1f} s",
                f"{d['ratio_2_over_1']:.2f}",
                f"{one['loadavg_before'][0]:.1f} -> {one['loadavg_after'][0]:.1f}",
                f"{two['loadavg_before'][0]:.1f} -> {two['loadavg_after'][0]:.1f}",
                "yes" if d["tables_identical_bytes"] else "no",
                "reused from an earlier run" if one.get("reused") else "this run",
            ]
        )
    head = ["run", "walks", "1 worker", "2 workers", "ratio (target <= 0.6)"]
    head += ["load 1 worker", "load 2 workers", "tables identical", "1-worker run"]
    return md_table(head, rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--keep", default=None, help="keep the sweep folders under this folder")
    ap.add_argument(
        "--workers", default="1,2", choices=["1,2", "2"], help="2: keep the JSON's 1-worker run"
    )
    args = ap.parse_args()
    spec = load_spec(SPEC)
    if args.quick:
        spec = quick_spec(spec)
    name = "sweep_scaling_quick.json" if args.quick else "sweep_scaling.json"
    previous = reusable_one_worker_run(ROOT / "benchmarks/results" / name, len(spec.tasks))
    if args.workers == "2" and previous is None:
        raise SystemExit(f"--workers 2 needs a 1-worker run of {len(spec.tasks)} walks in {name}")
    base = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="sweep-scaling-"))
    if args.workers == "2" and previous is not None:
        runs = [{**previous, "reused": True}, one_run(spec, 2, base / "workers-2")]
    else:
        runs = [one_run(spec, w, base / f"workers-{w}") for w in (1, 2)]
    import pyarrow.parquet as pq

    t2 = pq.read_table(base / "workers-2" / "walks.parquet")
    one_table = base / "workers-1" / "walks.parquet"
    values_equal = bool(pq.read_table(one_table).equals(t2)) if one_table.exists() else None
    ratio = runs[1]["elapsed_s"] / runs[0]["elapsed_s"]
    result = {
        "benchmark": "sweep_scaling",
        "spec": str(SPEC.relative_to(ROOT)),
        "quick": args.quick,
        "walks": len(spec.tasks),
        "runs": runs,
        "ratio_2_over_1": ratio,
        "target_ratio": 0.6,
        "tables_identical_bytes": runs[0]["walks_parquet_sha256"]
        == runs[1]["walks_parquet_sha256"],
        # None when the 1-worker table was not rebuilt in this run (--workers 2): the bytes
        # are compared against the stored hash.
        "tables_identical_values": values_equal,
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "note": "2 cores shared with other agents' jobs: the load average says how shared",
        },
    }
    write_text_atomic(ROOT / "benchmarks/results" / name, json.dumps(result, indent=1) + "\n")
    print(markdown_tables(result))
    if not args.keep:
        shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()
