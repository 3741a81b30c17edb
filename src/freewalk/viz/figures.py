"""The steps every plan-view plot ends with: equal axes, labels, grid, legend, atomic save."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from freewalk.logs.atomic import atomic_path


def finish_plan_axes(
    ax: Any,
    title: str,
    xlabel: str,
    ylabel: str,
    title_size: float = 9,
    adjustable: str | None = "datalim",
) -> None:
    """Equal aspect, labels, a light grid and the legend on a plan view (x, y in metres)."""
    if adjustable is None:
        ax.set_aspect("equal")
    else:
        ax.set_aspect("equal", adjustable=adjustable)
    ax.set_title(title, fontsize=title_size)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="best")


def save_figure(fig: Any, path: str | Path, dpi: float | None = None, tight: bool = True) -> Path:
    """Write a figure as PNG through a temporary file, then close it."""
    import matplotlib.pyplot as plt

    if tight:
        fig.tight_layout()
    out = Path(path)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    plt.close(fig)
    return out
