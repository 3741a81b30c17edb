"""``freewalk sweep SPEC``: thousands of walks on a Dask cluster, one Parquet row each.

Why Dask (not Ray): Dask's ``distributed`` is pure Python (a few MB with its
dependencies, no binary object store or extra daemons), runs a ``LocalCluster``
of worker processes on a laptop's cores and the same code on a cluster started
with two commands (``dask scheduler``, ``dask worker ADDRESS``); its futures and
``as_completed`` are exactly "run these independent walks, give me each result
as it arrives", and the scheduler reruns the tasks of a worker that dies. Ray
would add a 100+ MB wheel and its own object store for no gain on tasks this
small (a walk is a tuple of names in, a dict of numbers out).

The sweep:

1. the spec is parsed and checked (``apps/sweep_spec.py``) before anything runs;
2. walks already in ``OUT/parts`` (a previous, interrupted run) are skipped;
3. the others are submitted, one Dask task each, keyed by ``walk_id``; each runs
   the per-walk function of ``apps/simulate.py`` (``simulate(SimulateRequest(..., paths=1))``) or
   ``apps/replay.py`` (``replay``) in a worker process;
4. rows are written as they arrive (a Parquet part every ``flush_every`` rows or
   ``flush_s`` seconds); the scheduler's count of worker deaths a task lived
   through (``TaskState.suspicious``) is kept as ``reruns_after_worker_loss``;
5. at the end ``walks.parquet`` (sorted by the spec's order: the same bytes
   whatever the number of workers), the summary (means ± 95 %) and the plots.

Walks are independent and seeded by their own parameters, so a walk's row does
not depend on which worker ran it, when, or next to what.
"""

from __future__ import annotations

import json
import math
import os
import socket
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from freewalk.apps.sweep_spec import SweepSpec, WalkTask
from freewalk.apps.sweep_table import (
    PartWriter,
    consolidate,
    read_parts,
    row_from_metrics,
    summarize_rows,
)
from freewalk.errors import ConfigError, FreewalkError, require
from freewalk.logs.atomic import write_text_atomic
from freewalk.logsetup import get_logger

log = get_logger(__name__)
ProgressFn = Callable[[int, int], None]


@dataclass(frozen=True)
class SweepConfig:
    """How to run a sweep.

    workers: local cluster size (default: this machine's cores); scheduler: the
    address of an existing cluster (``tcp://host:8786``) instead; flush_every /
    flush_s: write a part after this many rows or seconds; plots: write the figures.
    """

    workers: int | None = None
    scheduler: str | None = None
    flush_every: int = 64
    flush_s: float = 5.0
    plots: bool = True

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise ConfigError(f"--workers must be at least 1, got {self.workers}")


@dataclass
class SweepResult:
    """What a sweep produced: the rows in spec order, the per-cell summary, the counts."""

    out_dir: Path
    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    counts: dict[str, Any] = field(default_factory=dict)


def _room_area_m2(room: str) -> float:
    from freewalk.logs.rooms import load_room
    from freewalk.world.floorplan import polygon_area

    plan = load_room(room)
    return abs(polygon_area(plan.walk_area)) - sum(abs(polygon_area(o)) for o in plan.obstacles)


def _base_row(task: WalkTask) -> dict[str, Any]:
    row: dict[str, Any] = {"walk_id": task.walk_id, "kind": task.kind, "status": "ok"}
    if task.kind == "simulate":
        row.update(
            room=task.room,
            room_area_m2=_room_area_m2(task.room),
            controller=task.controller,
            limits=task.limits,
            reset=task.reset,
            walker=task.walker,
            path=task.path,
            path_length_m=task.length_m,
            beams=task.beams,
            reset_buffer_m=task.reset_buffer_m,
            seed=task.seed,
        )
    else:
        row["run_dir"] = task.run_dir
    return row


def _simulate_row(task: WalkTask) -> dict[str, Any]:
    from freewalk.apps.simulate import SimulateRequest, simulate

    req = SimulateRequest(
        task.room,
        task.controller,
        limits=task.limits,
        path=task.path,
        paths=1,
        length_m=task.length_m,
        seed=task.seed,
        walker=task.walker,
        reset=task.reset,
        beams=task.beams,
        reset_buffer_m=task.reset_buffer_m,
    )
    rep = simulate(req)
    metrics = dict(rep.report["runs"][0])
    metrics.pop("path", None)
    metrics.pop("seed", None)
    return row_from_metrics(_base_row(task), metrics)


def _replay_row(task: WalkTask, out_dir: Path) -> dict[str, Any]:
    from freewalk.apps.replay import replay

    name = Path(task.run_dir).resolve().name
    summary = replay(task.run_dir, out_dir / "replays" / name)
    base = _base_row(task)
    base.update(
        room=summary.get("room"),
        controller=summary.get("controller"),
        limits=summary.get("limits"),
        seed=summary.get("seed"),
    )
    if summary.get("room") is not None:
        try:
            base["room_area_m2"] = _room_area_m2(str(summary["room"]))
        except FreewalkError:
            pass  # a room that is not built in: its plan lives in the run folder only
    identical = summary.get("identical", {})
    base["identical_to_recording"] = bool(identical) and all(identical.values())
    keep = {
        k: summary.get(k)
        for k in (
            "virtual_distance_m",
            "real_distance_m",
            "resets",
            "min_wall_distance_m",
            "injected_rotation_deg",
            "reset_rotation_deg",
            "virtual_extent_m",
            "real_estimate_rmse_m",
            "reset_kinds",
            "faults",
        )
        if summary.get(k) is not None
    }
    keep["time_s"] = summary.get("duration_s")
    return row_from_metrics(base, keep)


def run_walk(task: WalkTask, out_dir: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """One walk in a worker: (table row, timing row). A FreewalkError becomes an error row."""
    cpu0, t0 = time.process_time(), time.perf_counter()
    try:
        if task.kind == "simulate":
            row = _simulate_row(task)
        else:
            row = _replay_row(task, Path(out_dir))
    except FreewalkError as exc:
        row = {**_base_row_safe(task), "status": "error", "error": str(exc)}
    timing = {
        "walk_id": task.walk_id,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "cpu_s": time.process_time() - cpu0,
        "wall_s": time.perf_counter() - t0,
        "reruns_after_worker_loss": 0,
    }
    return row, timing


def _base_row_safe(task: WalkTask) -> dict[str, Any]:
    try:
        return _base_row(task)
    except FreewalkError:
        return {"walk_id": task.walk_id, "kind": task.kind, "room": task.room}


def _suspicious(keys: list[str], dask_scheduler: Any = None) -> dict[str, int]:
    """On the scheduler: how many worker deaths each task lived through (it was rerun)."""
    tasks = dask_scheduler.tasks if dask_scheduler is not None else {}
    return {k: int(tasks[k].suspicious) for k in keys if k in tasks}


def loopback_scheduler_args(scheduler_file: str | Path) -> list[str]:
    """``dask scheduler`` arguments for a cluster on this machine's loopback (a free port,
    its address written to ``scheduler_file``), as the tests and benchmarks start it."""
    return [
        "scheduler",
        "--host",
        "127.0.0.1",
        "--port",
        "0",
        "--dashboard-address",
        "127.0.0.1:0",
        "--scheduler-file",
        str(scheduler_file),
    ]


def loopback_worker_args(address: str, name: str) -> list[str]:
    """``dask worker`` arguments: one single-threaded worker (the walks are CPU-bound
    Python) on loopback, joining the scheduler at ``address``."""
    return [
        "worker",
        address,
        "--name",
        name,
        "--nthreads",
        "1",
        "--host",
        "127.0.0.1",
        "--no-dashboard",
    ]


@contextmanager
def dask_client(config: SweepConfig) -> Iterator[Any]:
    """A Dask client on ``config.scheduler`` or on a new LocalCluster of worker processes."""
    distributed = require("distributed", "sweep")
    Client = distributed.Client  # type: ignore[attr-defined]
    if config.scheduler:
        try:
            client = Client(config.scheduler, timeout=20)
        except OSError as exc:
            raise ConfigError(
                f"cannot reach the Dask scheduler at {config.scheduler}: {exc}"
            ) from exc
        try:
            yield client
        finally:
            client.close()
        return
    n = config.workers or os.cpu_count() or 1
    cluster = distributed.LocalCluster(  # type: ignore[attr-defined]
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",  # no fixed port: several sweeps may run at once
        silence_logs=40,  # logging.ERROR
    )
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    config: SweepConfig | None = None,
    on_progress: ProgressFn | None = None,
) -> SweepResult:
    """Run (or resume) a sweep into ``out_dir``; returns its rows, summary and counts."""
    cfg = config or SweepConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    order = [t.walk_id for t in spec.tasks]
    done_rows, _ = read_parts(out)
    done = {str(r["walk_id"]) for r in done_rows if r.get("status") == "ok" or r.get("error")}
    todo = [t for t in spec.tasks if t.walk_id not in done]
    total = len(spec.tasks)
    counts: dict[str, Any] = {
        "walks": total,
        "skipped_already_done": total - len(todo),
        "run": 0,
        "reruns_after_worker_loss": 0,
        "walks_rerun_after_worker_loss": 0,
    }
    t0 = time.perf_counter()
    if on_progress is not None:
        on_progress(total - len(todo), total)
    if todo:
        with dask_client(cfg) as client:
            counts["workers"] = len(client.scheduler_info().get("workers", {}))
            counts["scheduler"] = cfg.scheduler or "local"
            _run_tasks(client, todo, out, cfg, counts, total, on_progress)
    counts["elapsed_s"] = time.perf_counter() - t0
    rows, timing = consolidate(out, order)
    counts["errors"] = sum(1 for r in rows if r.get("status") != "ok")
    counts["cpu_s"] = float(sum(float(t["cpu_s"]) for t in timing))
    summary = summarize_rows(rows)
    meta = {"schema": "freewalk.sweep/1", "name": spec.name, "source": spec.source, **counts}
    write_text_atomic(out / "sweep.json", json.dumps({**meta, "cells": summary}, indent=1) + "\n")
    if cfg.plots and summary:
        from freewalk.viz.sweep import plot_sweep

        plot_sweep(rows, summary, out)
    return SweepResult(out, rows, summary, counts)


def _run_tasks(
    client: Any,
    todo: Sequence[WalkTask],
    out: Path,
    cfg: SweepConfig,
    counts: dict[str, Any],
    total: int,
    on_progress: ProgressFn | None,
) -> None:
    """Submit every walk, write rows as they arrive, count reruns after worker deaths."""
    distributed = require("distributed", "sweep")
    writer = PartWriter(out)
    futures = [
        client.submit(run_walk, t, str(out), key=t.walk_id, pure=False, retries=0) for t in todo
    ]
    rows: list[dict[str, Any]] = []
    timing: list[dict[str, Any]] = []
    held: list[Any] = []
    last = time.monotonic()
    finished = total - len(todo)

    def flush() -> None:
        nonlocal last, rows, timing, held
        reruns = client.run_on_scheduler(_suspicious, [t["walk_id"] for t in timing])
        for t in timing:
            n = int(reruns.get(t["walk_id"], 0))
            t["reruns_after_worker_loss"] = n
            counts["reruns_after_worker_loss"] += n
            counts["walks_rerun_after_worker_loss"] += int(n > 0)
        writer.write(rows, timing)
        rows, timing, held = [], [], []  # releasing the futures frees their results
        last = time.monotonic()

    for fut in distributed.as_completed(futures):  # type: ignore[attr-defined]
        try:
            row, trow = fut.result()
        except distributed.KilledWorker as exc:  # type: ignore[attr-defined]
            log.warning(
                "walk %s killed its workers repeatedly (%s); left for a rerun", fut.key, exc
            )
            counts["killed"] = counts.get("killed", 0) + 1
            continue
        rows.append(row)
        timing.append(trow)
        held.append(fut)
        counts["run"] += 1
        finished += 1
        if on_progress is not None:
            on_progress(finished, total)
        if len(rows) >= cfg.flush_every or time.monotonic() - last > cfg.flush_s:
            flush()
    futures.clear()
    flush()


def summary_table_rows(summary: Sequence[dict[str, Any]]) -> list[dict[str, str]]:
    """The printed summary: one line per cell, means ± 95 % intervals."""

    def fmt(cell: dict[str, Any], key: str, digits: int) -> str:
        m, ci = cell.get(key), cell.get(key + "_ci95")
        if m is None or ci is None or not math.isfinite(float(m)):
            return "-"
        return f"{float(m):.{digits}f} ± {float(ci):.{digits}f}"

    out = []
    for c in summary:
        out.append(
            {
                "room": str(c["room"]),
                "limits": str(c["limits"]),
                "controller": str(c["controller"]),
                "n": str(c["n"]),
                "resets / 100 m": fmt(c, "resets_per_100m", 2),
                "virtual m between resets": fmt(c, "virtual_distance_between_resets_average", 1),
                "min wall m": f"{float(c['min_wall_distance_m']):.2f}",
            }
        )
    return out


def config_dict(cfg: SweepConfig) -> dict[str, Any]:
    return asdict(cfg)
