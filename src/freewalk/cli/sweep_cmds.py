"""``freewalk sweep SPEC``: a sweep file's walks on a Dask cluster, into a Parquet table."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from freewalk.cli.app import app
from freewalk.cli.common import console, progress


@app.command("sweep")
def sweep_cmd(
    spec: Annotated[Path, typer.Argument(help="The sweep file (TOML; see docs/sweep.md).")],
    out: Annotated[
        Path | None, typer.Option("--out", help="Output folder (default sweeps/NAME).")
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option("--workers", help="Local cluster: worker processes (default: the cores)."),
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler", help="Run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786."
        ),
    ] = None,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write the figures.")] = True,
) -> None:
    """Run every walk of a sweep (resumable: a rerun skips the finished rows)."""
    from freewalk.apps.sweep import SweepConfig, run_sweep, summary_table_rows
    from freewalk.apps.sweep_spec import load_spec

    sweep = load_spec(spec)  # every name checked before anything runs
    folder = out if out is not None else Path("sweeps") / sweep.name
    cfg = SweepConfig(workers=workers, scheduler=scheduler, plots=plots)
    where = scheduler or f"a local cluster of {workers or 'all cores'} workers"
    console.print(f"sweep {sweep.name}: {len(sweep.tasks)} walks on {where} -> {folder}/")
    with progress(f"sweep {sweep.name}") as update:
        result = run_sweep(sweep, folder, cfg, on_progress=update)
    rows = summary_table_rows(result.summary)
    if rows:
        table = Table(title=f"sweep {sweep.name} (mean ± 95 % interval over the paths)")
        for key in rows[0]:
            table.add_column(
                key, justify="left" if key in ("room", "limits", "controller") else "right"
            )
        for r in rows:
            table.add_row(*r.values())
        console.print(table)
    c = result.counts
    console.print(
        f"{c['walks']} walks: {c['run']} run, {c['skipped_already_done']} already done, "
        f"{c['errors']} errors, {c['walks_rerun_after_worker_loss']} rerun after a worker "
        f"died; {c['elapsed_s']:.1f} s; wrote {folder}/walks.parquet"
    )
