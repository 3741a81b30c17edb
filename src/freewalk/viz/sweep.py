"""A sweep's figures: resets per 100 m against room area per controller, and the distributions."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from freewalk.viz.figures import save_figure


def _by(rows: Sequence[dict[str, Any]], key: str) -> list[str]:
    return sorted({str(r[key]) for r in rows if r.get(key) is not None})


def plot_resets_vs_area(summary: Sequence[dict[str, Any]], path: Path) -> Path:
    """One panel per limits preset: mean resets per 100 m (± 95 %) against room area (log)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = [c for c in summary if c.get("room_area_m2") is not None]
    limits = _by(cells, "limits") or ["-"]
    fig, axes = plt.subplots(1, len(limits), figsize=(5.5 * len(limits), 4.2), squeeze=False)
    for ax, lim in zip(axes[0], limits, strict=True):
        sel = [c for c in cells if str(c["limits"]) == lim]
        for ctrl in _by(sel, "controller"):
            pts = sorted(
                (
                    float(c["room_area_m2"]),
                    float(c["resets_per_100m"]),
                    float(c["resets_per_100m_ci95"]),
                )
                for c in sel
                if str(c["controller"]) == ctrl
            )
            if not pts:
                continue
            x, y, e = zip(*pts, strict=True)
            ax.errorbar(x, y, yerr=e, marker="o", ms=3, lw=1, capsize=2, label=ctrl)
        ax.set_xscale("log")
        ax.set_xlabel("room area (m²)")
        ax.set_ylabel("resets per 100 m (mean ± 95 %)")
        ax.set_title(f"{lim} limits", fontsize=9)
        ax.grid(True, lw=0.3, which="both")
        ax.legend(fontsize=7)
    return save_figure(fig, path, dpi=110)


def plot_distributions(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Box plots of resets per 100 m per controller, one panel per room (all limits pooled)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("status") == "ok" and r.get("resets_per_100m") is not None]
    rooms = _by(ok, "room") or ["-"]
    ncol = min(3, len(rooms))
    nrow = (len(rooms) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.0 * ncol, 3.4 * nrow), squeeze=False)
    for i, room in enumerate(rooms):
        ax = axes[i // ncol][i % ncol]
        sel = [r for r in ok if str(r["room"]) == room]
        ctrls = _by(sel, "controller")
        data = [[float(r["resets_per_100m"]) for r in sel if r["controller"] == c] for c in ctrls]
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(ctrls) + 1), ctrls, rotation=35, ha="right", fontsize=7)
        ax.set_title(room, fontsize=9)
        ax.set_ylabel("resets per 100 m")
        ax.grid(True, lw=0.3, axis="y")
    for j in range(len(rooms), nrow * ncol):
        axes[j // ncol][j % ncol].axis("off")
    return save_figure(fig, path, dpi=100)


def plot_sweep(
    rows: Sequence[dict[str, Any]], summary: Sequence[dict[str, Any]], out_dir: Path
) -> list[Path]:
    """Both figures into the sweep folder."""
    return [
        plot_resets_vs_area(summary, out_dir / "resets_vs_area.png"),
        plot_distributions(rows, out_dir / "distributions.png"),
    ]
