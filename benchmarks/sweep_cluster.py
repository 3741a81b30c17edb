"""The 10,000-walk sweep on a real multi-process Dask cluster on this machine, interrupted
partway and resumed.

Starts ``dask scheduler`` and two ``dask worker`` processes (``--nthreads 1``) as
separate processes on loopback, as a user starts them on several machines (docs/sweep.md
"On a real cluster"), then runs ``freewalk sweep benchmarks/sweeps/field-10k.toml
--scheduler ADDRESS`` as its own process. Once ``--interrupt-at`` rows are in the
output's ``parts/`` the sweep gets SIGINT (Ctrl-C); the same command is then run again
and must skip every row already written and run only the rest. Recorded: the walks,
each run's wall time and counts (run, already done, errors, walks rerun after a worker
died), the rows in ``walks.parquet`` (and that every walk is there once), the walks'
CPU seconds, the load average sampled every 10 s, and a determinism spot check: a
random sample of rows recomputed in this process with the per-walk function must equal
the cluster's rows. Writes benchmarks/results/sweep_cluster.json
(``--quick``: 2 paths per cell, 160 walks, sweep_cluster_quick.json).

    nice -n 10 .venv/bin/python benchmarks/sweep_cluster.py           # 10,000 walks
    nice -n 10 .venv/bin/python benchmarks/sweep_cluster.py --quick   # 160 walks
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from freewalk.apps.sweep import (  # noqa: E402
    loopback_scheduler_args,
    loopback_worker_args,
    run_walk,
)
from freewalk.apps.sweep_spec import SweepSpec, load_spec  # noqa: E402
from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from mdtable import md_table  # noqa: E402

SPEC = ROOT / "benchmarks/sweeps/field-10k.toml"
DASK = Path(sys.executable).parent / "dask"
FINISH_FILES = ("run-1.json", "run-2.json", "load.json")
SUMMARY = re.compile(
    r"(\d+) walks: (\d+) run, (\d+) already done, (\d+) errors, (\d+) rerun after a worker died"
)


def _start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        args, stdout=log.open("wb"), stderr=subprocess.STDOUT, start_new_session=True
    )


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=20)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
    proc.wait(timeout=20)


@contextmanager
def cluster(folder: Path, workers: int = 2) -> Iterator[str]:
    """A scheduler and ``workers`` worker processes on 127.0.0.1; yields the address."""
    import distributed

    sched_file = folder / "scheduler.json"
    procs = [
        _start(
            [str(DASK), *loopback_scheduler_args(sched_file)],
            folder / "scheduler.log",
        )
    ]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = str(json.loads(sched_file.read_text())["address"])
        for k in range(workers):
            procs.append(
                _start(
                    [str(DASK), *loopback_worker_args(address, f"worker-{k}")],
                    folder / f"worker-{k}.log",
                )
            )
        with distributed.Client(address, timeout=60) as client:
            client.wait_for_workers(workers, timeout=120)
        yield address
    finally:
        for p in reversed(procs):
            _stop(p)


class LoadSampler:
    """The 1-minute load average every ``every_s`` seconds, on a thread."""

    def __init__(self, every_s: float = 10.0) -> None:
        self.samples: list[tuple[float, float]] = []
        self._stop = threading.Event()
        self._t0 = time.monotonic()
        self._every = every_s
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.samples.append((round(time.monotonic() - self._t0, 1), os.getloadavg()[0]))
            self._stop.wait(self._every)

    def close(self) -> dict[str, Any]:
        self._stop.set()
        self._thread.join()
        loads = [v for _, v in self.samples]
        return {
            "every_s": self._every,
            "min": min(loads),
            "mean": sum(loads) / len(loads),
            "max": max(loads),
            "samples": self.samples,
        }


def parts_rows(out: Path) -> int:
    """Rows in the output's finished part files (what a rerun will skip)."""
    import pyarrow.parquet as pq

    parts = out / "parts"
    if not parts.is_dir():
        return 0
    return sum(
        pq.read_metadata(p).num_rows
        for p in parts.glob("part-*.parquet")
        if not p.name.endswith(".timing.parquet")
    )


def sweep_cmd(spec_path: Path, address: str, out: Path) -> list[str]:
    return [
        sys.executable,
        "-c",
        "from freewalk.cli import main; main()",
        "sweep",
        str(spec_path),
        "--scheduler",
        address,
        "--out",
        str(out),
        "--no-plots",
    ]


def one_run(
    spec_path: Path, address: str, out: Path, log: Path, interrupt_at: int | None
) -> dict[str, Any]:
    """One ``freewalk sweep --scheduler`` process; SIGINT once ``interrupt_at`` rows are in."""
    env = dict(os.environ, COLUMNS="200", PYTHONUNBUFFERED="1")
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        sweep_cmd(spec_path, address, out),
        stdout=log.open("wb"),
        stderr=subprocess.STDOUT,
        env=env,
    )
    interrupted = False
    while proc.poll() is None:
        if interrupt_at is not None and not interrupted and parts_rows(out) >= interrupt_at:
            proc.send_signal(signal.SIGINT)
            interrupted = True
        time.sleep(1.0)
    wall = time.perf_counter() - t0
    text = log.read_text(errors="replace")
    row: dict[str, Any] = {
        "interrupted": interrupted,
        "exit_status": proc.returncode,
        "wall_s": wall,
        "loadavg_before": load0,
        "loadavg_after": os.getloadavg(),
        "rows_in_parts_after": parts_rows(out),
    }
    m = SUMMARY.search(text)
    if m:
        walks, run, skipped, errors, rerun = (int(g) for g in m.groups())
        row.update(
            walks=walks,
            run=run,
            skipped_already_done=skipped,
            errors=errors,
            walks_rerun_after_worker_loss=rerun,
        )
    if not interrupted:
        row["sweep_json"] = {
            k: v for k, v in json.loads((out / "sweep.json").read_text()).items() if k != "cells"
        }
    print(json.dumps(row), flush=True)
    return row


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def spot_check(spec: SweepSpec, out: Path, n: int, seed: int = 0) -> dict[str, Any]:
    """n random rows recomputed here with the per-walk function against the cluster's."""
    import pyarrow.parquet as pq

    table = {r["walk_id"]: r for r in pq.read_table(out / "walks.parquet").to_pylist()}
    sample = random.Random(seed).sample(list(spec.tasks), min(n, len(spec.tasks)))
    tmp = Path(tempfile.mkdtemp(prefix="sweep-spot-"))
    differing = []
    try:
        for task in sample:
            row, _ = run_walk(task, str(tmp))
            theirs = table[task.walk_id]
            bad = [k for k, v in row.items() if not _same(v, theirs.get(k))]
            if bad:
                differing.append({"walk_id": task.walk_id, "columns": bad})
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {"rows_checked": len(sample), "rows_differing": differing}


def markdown_tables(*docs: dict[str, Any]) -> str:
    """One row per run of the benchmark (the quick one and the full one), in Markdown."""
    rows = []
    for d in docs:
        first, second, load = d["runs"][0], d["runs"][1], d["loadavg"]
        spot = d["determinism_spot_check"]
        rows.append(
            [
                "`--quick`" if d.get("quick") else "full",
                d["walks"],
                "/".join(f"{v:g}" for v in d["path_length_m"]),
                f"{first['rows_in_parts_after']} rows, {first['wall_s']:.0f} s",
                f"{second.get('run')} run + {second.get('skipped_already_done')} skipped, "
                f"{second['wall_s']:.0f} s",
                f"{d['wall_s_total']:.0f} s",
                f"{d['cpu_s_all_walks']:.0f} s",
                d["rows_in_table"],
                "yes" if d["resume"]["skipped_equals_written"] else "no",
                d["walks_rerun_after_worker_loss"],
                f"{spot['rows_checked'] - len(spot['rows_differing'])} of {spot['rows_checked']}",
                f"{load['min']:.1f} / {load['mean']:.1f} / {load['max']:.1f}",
            ]
        )
    head = ["run", "walks", "path m", "run 1 (interrupted)", "run 2 (resumed)", "wall total"]
    head += ["CPU s of the walks", "rows", "skipped = written before", "worker-loss reruns"]
    head += ["rows recomputed equal", "load min / mean / max"]
    return md_table(head, rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 paths per cell (160 walks)")
    ap.add_argument(
        "--interrupt-at", type=float, default=0.3, help="interrupt at this share of the rows"
    )
    ap.add_argument("--keep", default=None, help="keep the output and logs under this folder")
    ap.add_argument("--spot", type=int, default=40, help="rows recomputed for the spot check")
    ap.add_argument(
        "--finish",
        action="store_true",
        help="with --keep: the runs are done (KEEP/run-1.json, run-2.json, load.json); "
        "only check the table and write the result",
    )
    args = ap.parse_args()
    base = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="sweep-cluster-"))
    base.mkdir(parents=True, exist_ok=True)
    spec_path = SPEC
    if args.quick:
        spec_path = base / "field-quick.toml"
        spec_path.write_text(SPEC.read_text().replace("paths = 125", "paths = 2"))
    spec = load_spec(spec_path)
    out = base / "out"
    interrupt_at = max(1, int(args.interrupt_at * len(spec.tasks)))
    if args.finish:  # the two runs done (their rows saved): only the table checks
        first, second, load = (json.loads((base / f).read_text()) for f in FINISH_FILES)
    else:
        sampler = LoadSampler()
        with cluster(base) as address:
            first = one_run(spec_path, address, out, base / "sweep-1.log", interrupt_at)
            write_text_atomic(base / FINISH_FILES[0], json.dumps(first) + "\n")
            second = one_run(spec_path, address, out, base / "sweep-2.log", None)
            write_text_atomic(base / FINISH_FILES[1], json.dumps(second) + "\n")
        load = sampler.close()
        write_text_atomic(base / FINISH_FILES[2], json.dumps(load) + "\n")
    import pyarrow.parquet as pq

    ids = pq.read_table(out / "walks.parquet", columns=["walk_id", "status"]).to_pylist()
    rows = len(ids)
    result: dict[str, Any] = {
        "benchmark": "sweep_cluster",
        "spec": str(SPEC.relative_to(ROOT)),
        "quick": args.quick,
        "walks": len(spec.tasks),
        "path_length_m": sorted({t.length_m for t in spec.tasks}),
        "cluster": "dask scheduler + 2 dask worker processes (--nthreads 1) on 127.0.0.1; "
        "freewalk sweep --scheduler as its own process",
        "interrupted_at_rows": interrupt_at,
        "runs": [first, second],
        "wall_s_total": first["wall_s"] + second["wall_s"],
        "rows_in_table": rows,
        "distinct_walks_in_table": len({r["walk_id"] for r in ids}),
        "rows_ok": sum(1 for r in ids if r["status"] == "ok"),
        "resume": {
            "rows_written_before_interrupt": first["rows_in_parts_after"],
            "skipped_by_rerun": second.get("skipped_already_done"),
            "run_by_rerun": second.get("run"),
            "skipped_equals_written": second.get("skipped_already_done")
            == first["rows_in_parts_after"],
            "all_walks_once": rows == len(spec.tasks) == len({r["walk_id"] for r in ids}),
        },
        "walks_rerun_after_worker_loss": sum(
            r.get("walks_rerun_after_worker_loss", 0) for r in (first, second)
        ),
        "cpu_s_all_walks": second.get("sweep_json", {}).get("cpu_s"),
        "loadavg": load,
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "nice": os.nice(0),
            "note": "2 cores shared with other agents' jobs: the load average says how shared",
        },
    }
    result["determinism_spot_check"] = spot_check(spec, out, args.spot)
    name = "sweep_cluster_quick.json" if args.quick else "sweep_cluster.json"
    write_text_atomic(ROOT / "benchmarks/results" / name, json.dumps(result, indent=1) + "\n")
    print(markdown_tables(result))
    if not args.keep:
        shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()
