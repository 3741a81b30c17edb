"""Real (blue) and virtual (red) paths over the room, like the dissertation's Figures 73-78."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from freewalk.viz.figures import finish_plan_axes, save_figure
from freewalk.world.floorplan import FloorPlan, polygon_edges


def _segments(plan_or_segments: FloorPlan | ArrayLike) -> tuple[np.ndarray, np.ndarray | None]:
    """(wall and obstacle segments (M, 4), walkable-area segments or None)."""
    if isinstance(plan_or_segments, FloorPlan):
        area = None if plan_or_segments.area is None else polygon_edges(plan_or_segments.area)
        return plan_or_segments.segments, area
    return np.asarray(plan_or_segments, dtype=float).reshape(-1, 4), None


def plot_paths(
    real_xy: ArrayLike,
    virtual_xy: ArrayLike,
    plan_or_segments: FloorPlan | ArrayLike,
    out_path: str | Path,
    title: str = "Real (blue) and virtual (red) paths",
    resets_xy: ArrayLike | None = None,
) -> Path:
    """Write a PNG: the room's walls (black), walkable area (dashed), real path in blue,
    virtual path in red, both in the room frame ``map`` (metres); optional reset marks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    real = np.asarray(real_xy, dtype=float).reshape(-1, 2)
    virt = np.asarray(virtual_xy, dtype=float).reshape(-1, 2)
    walls, area = _segments(plan_or_segments)
    fig, ax = plt.subplots(figsize=(7.0, 7.0))
    for x1, y1, x2, y2 in walls:
        ax.plot([x1, x2], [y1, y2], color="black", linewidth=1.5)
    if area is not None:
        for x1, y1, x2, y2 in area:
            ax.plot([x1, x2], [y1, y2], color="gray", linewidth=1.0, linestyle="--")
    ax.plot(virt[:, 0], virt[:, 1], color="red", linewidth=0.8, label="virtual path")
    ax.plot(real[:, 0], real[:, 1], color="blue", linewidth=0.8, label="real path")
    if len(real):
        ax.plot(real[0, 0], real[0, 1], "ko", markersize=4, label="start")
    if resets_xy is not None:
        r = np.asarray(resets_xy, dtype=float).reshape(-1, 2)
        if len(r):
            ax.plot(r[:, 0], r[:, 1], "x", color="orange", markersize=5, label="resets")
    finish_plan_axes(ax, title, "x (m, map)", "y (m, map)", title_size=10, adjustable=None)
    return save_figure(fig, out_path, dpi=110, tight=False)
