"""The sweep's table: one row per walk, Parquet parts written as results arrive.

Columns use the toolkits' metric names where they exist (OpenRDW's
``StatisticsLogger``, shared/reference/redirected-walking.md 3.3) and ours
otherwise (units in the name). ``walks.parquet`` holds only what the walk itself
determines, so the same sweep gives the same file bit for bit whatever the
number of workers; where and how long each walk ran (worker, CPU seconds, reruns
after a worker died) goes to ``walks_timing.parquet``.

The folder ``OUT/``::

    OUT/parts/part-*.parquet   rows as they arrived (each part written atomically)
    OUT/walks.parquet          every row, sorted by walk_id (written at the end)
    OUT/walks_timing.parquet   walk_id, worker, cpu_s, wall_s, reruns_after_worker_loss
"""

from __future__ import annotations

import json
import math
import uuid
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from freewalk.errors import require
from freewalk.logs.atomic import atomic_path

# (column, arrow type name). Toolkit names first where they exist (OpenRDW).
TOOLKIT_NAMES = {
    "resets": "reset_count",
    "mean_virtual_distance_between_resets_m": "virtual_distance_between_resets_average",
    "virtual_distance_m": "sum_virtual_distance_travelled",
    "real_distance_m": "sum_real_distance_travelled",
    "mean_wall_distance_m": "distance_to_boundary_average",
    "mean_center_distance_m": "distance_to_center_average",
}
COLUMNS: tuple[tuple[str, str], ...] = (
    ("walk_id", "string"),
    ("kind", "string"),
    ("room", "string"),
    ("room_area_m2", "float64"),
    ("controller", "string"),
    ("limits", "string"),
    ("reset", "string"),
    ("walker", "string"),
    ("path", "string"),
    ("path_length_m", "float64"),
    ("beams", "int64"),
    ("reset_buffer_m", "float64"),
    ("seed", "int64"),
    ("run_dir", "string"),
    ("status", "string"),  # ok | error
    ("error", "string"),
    ("completed", "bool_"),
    # OpenRDW StatisticsLogger names
    ("reset_count", "int64"),
    ("virtual_distance_between_resets_average", "float64"),
    ("time_elapsed_between_resets_average", "float64"),
    ("sum_virtual_distance_travelled", "float64"),
    ("sum_real_distance_travelled", "float64"),
    ("distance_to_boundary_average", "float64"),
    ("distance_to_center_average", "float64"),
    # ours
    ("resets_per_100m", "float64"),
    ("forced_resets", "int64"),
    ("min_wall_distance_m", "float64"),
    ("injected_rotation_deg", "float64"),
    ("reset_rotation_deg", "float64"),
    ("peak_injected_rate_deg_s", "float64"),
    ("time_s", "float64"),
    ("time_in_resets_s", "float64"),
    ("virtual_extent_m", "float64"),
    ("virtual_max_beyond_walls_m", "float64"),
    ("real_left_room", "bool_"),
    ("real_estimate_rmse_m", "float64"),
    ("identical_to_recording", "bool_"),
    ("reset_kinds", "string"),  # JSON object
    ("faults", "string"),  # JSON object
)
TIMING_COLUMNS: tuple[tuple[str, str], ...] = (
    ("walk_id", "string"),
    ("worker", "string"),
    ("cpu_s", "float64"),
    ("wall_s", "float64"),
    ("reruns_after_worker_loss", "int64"),
)
COLUMN_NAMES = tuple(c for c, _ in COLUMNS)
TIMING_NAMES = tuple(c for c, _ in TIMING_COLUMNS)


def _pa() -> Any:
    return require("pyarrow", "sweep")


def _schema(columns: Sequence[tuple[str, str]]) -> Any:
    pa = _pa()
    return pa.schema([(name, getattr(pa, kind)()) for name, kind in columns])


def row_from_metrics(base: dict[str, Any], m: dict[str, Any]) -> dict[str, Any]:
    """A table row from a walk's metrics (sim/rdw.py names) and its parameters."""
    row: dict[str, Any] = dict.fromkeys(COLUMN_NAMES)
    row.update(base)
    for ours, value in m.items():
        key = TOOLKIT_NAMES.get(ours, ours)
        if key in row and key not in base:
            row[key] = value
    resets = m.get("resets")
    if resets is not None and m.get("time_s") is not None:
        # OpenRDW counts the stretches before the first and after the last reset too.
        row["time_elapsed_between_resets_average"] = float(m["time_s"]) / (int(resets) + 1)
    vd = m.get("virtual_distance_m")
    if resets is not None and vd is not None:
        n, dist = int(resets), float(vd)
        row["resets_per_100m"] = 100.0 * n / dist if dist > 0 else 0.0
        if row["virtual_distance_between_resets_average"] is None:
            row["virtual_distance_between_resets_average"] = dist / (n + 1)
    for key in ("reset_kinds", "faults"):
        if isinstance(m.get(key), dict):
            row[key] = json.dumps(m[key], sort_keys=True)
    return row


def _table(rows: Sequence[dict[str, Any]], columns: Sequence[tuple[str, str]]) -> Any:
    pa = _pa()
    names = [c for c, _ in columns]
    data = {n: [r.get(n) for r in rows] for n in names}
    return pa.Table.from_pydict(data, schema=_schema(columns))


def write_parquet(
    path: Path, rows: Sequence[dict[str, Any]], columns: Sequence[tuple[str, str]]
) -> None:
    """Write rows atomically as one Parquet file (no statistics that vary between runs)."""
    pq = require("pyarrow.parquet", "sweep")
    with atomic_path(path) as tmp:
        pq.write_table(_table(rows, columns), tmp, compression="zstd")  # type: ignore[attr-defined]


class PartWriter:
    """Appends arrived rows to ``OUT/parts`` in atomically written part files."""

    def __init__(self, out_dir: Path) -> None:
        self.parts = out_dir / "parts"
        self.parts.mkdir(parents=True, exist_ok=True)
        self.written = 0

    def write(self, rows: Sequence[dict[str, Any]], timing: Sequence[dict[str, Any]]) -> None:
        if not rows:
            return
        stem = f"part-{uuid.uuid4().hex}"
        # Timing first: a part's rows are only "done" once their file exists.
        write_parquet(self.parts / f"{stem}.timing.parquet", timing, TIMING_COLUMNS)
        write_parquet(self.parts / f"{stem}.parquet", rows, COLUMNS)
        self.written += len(rows)


def _read_all(files: Iterable[Path]) -> list[dict[str, Any]]:
    pq = require("pyarrow.parquet", "sweep")
    rows: list[dict[str, Any]] = []
    for f in sorted(files):
        rows += pq.read_table(f).to_pylist()  # type: ignore[attr-defined]
    return rows


def read_parts(out_dir: Path) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(rows, timing rows) of every part in OUT/parts (unfinished temporaries ignored)."""
    parts = out_dir / "parts"
    if not parts.is_dir():
        return [], []
    done = sorted(p for p in parts.glob("part-*.parquet") if not p.name.endswith(".timing.parquet"))
    rows = _read_all(done)
    # A part's timing counts only with its rows (a run stopped between the two files).
    timing = _read_all(p.with_suffix(".timing.parquet") for p in done)
    return rows, timing


def consolidate(
    out_dir: Path, order: Sequence[str]
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Write OUT/walks.parquet and walks_timing.parquet from the parts, sorted by the sweep's order.

    A walk present twice (a part written just before an interruption and redone)
    keeps its first copy: its values are the same by determinism.
    """
    rows, timing = read_parts(out_dir)
    rank = {w: i for i, w in enumerate(order)}
    by_id: dict[str, dict[str, Any]] = {}
    for r in rows:
        by_id.setdefault(str(r["walk_id"]), r)
    keyed = sorted(by_id.values(), key=lambda r: (rank.get(r["walk_id"], len(rank)), r["walk_id"]))
    t_by_id: dict[str, dict[str, Any]] = {}
    for t in timing:
        t_by_id.setdefault(str(t["walk_id"]), t)
    t_rows = [t_by_id[r["walk_id"]] for r in keyed if r["walk_id"] in t_by_id]
    write_parquet(out_dir / "walks.parquet", keyed, COLUMNS)
    write_parquet(out_dir / "walks_timing.parquet", t_rows, TIMING_COLUMNS)
    return keyed, t_rows


def ci95(values: Sequence[float]) -> float:
    """Half-width of the 95 % Student-t interval of the mean (sim/rdw.py's)."""
    from freewalk.sim.rdw import ci95 as _ci95

    return _ci95(np.asarray(values, dtype=float))


SUMMARY_METRICS = (
    "resets_per_100m",
    "virtual_distance_between_resets_average",
    "reset_count",
    "forced_resets",
    "distance_to_boundary_average",
    "injected_rotation_deg",
)
CELL_KEYS = ("room", "limits", "controller", "reset", "walker", "path", "beams")


def summarize_rows(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One summary per cell (room, limits, controller, reset, walker, path, beams): means ± 95 %."""
    cells: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in rows:
        if r.get("status") != "ok":
            continue
        cells.setdefault(tuple(r.get(k) for k in CELL_KEYS), []).append(r)
    out: list[dict[str, Any]] = []
    for key, sel in cells.items():
        cell: dict[str, Any] = dict(zip(CELL_KEYS, key, strict=True))
        cell["room_area_m2"] = sel[0].get("room_area_m2")
        cell["n"] = len(sel)
        for m in SUMMARY_METRICS:
            vals = [float(r[m]) for r in sel if r.get(m) is not None and math.isfinite(float(r[m]))]
            cell[m] = float(np.mean(vals)) if vals else math.nan
            cell[m + "_ci95"] = ci95(vals) if vals else math.nan
        mins = [
            float(r["min_wall_distance_m"]) for r in sel if r.get("min_wall_distance_m") is not None
        ]
        cell["min_wall_distance_m"] = min(mins) if mins else math.nan
        out.append(cell)
    return out
