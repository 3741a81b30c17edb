"""Real (blue) and virtual (red) paths over the room, like the dissertation's Figures 73-78.

When the virtual path reaches far beyond the room (the room's box would cover less
than ``MIN_ROOM_SHARE`` of the box of both), one panel would shrink the room to a
scribble beside the virtual path; the figure then has two panels: the real room
drawn to scale with the real path (and the truth, dashed, when known), and the
virtual world with the virtual path and the
room's outline at the start for scale.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from freewalk.viz.figures import (
    STYLE,
    finish_plan_axes,
    fit_to,
    new_figure,
    save_figure,
    scale_bar,
    wrap_title,
)
from freewalk.world.floorplan import FloorPlan, polygon_edges

# The room's share of the plotted box below which it gets its own panel: with the 6 %
# margins the room then always covers at least a third of the panel it is drawn in.
MIN_ROOM_SHARE = 0.45


def _segments(plan_or_segments: FloorPlan | ArrayLike) -> tuple[np.ndarray, np.ndarray | None]:
    """(wall and obstacle segments (M, 4), walkable-area segments or None)."""
    if isinstance(plan_or_segments, FloorPlan):
        area = None if plan_or_segments.area is None else polygon_edges(plan_or_segments.area)
        return plan_or_segments.segments, area
    return np.asarray(plan_or_segments, dtype=float).reshape(-1, 4), None


def _box(*arrays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = np.concatenate([a.reshape(-1, 2) for a in arrays if a.size] or [np.zeros((1, 2))])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if not len(pts):
        pts = np.zeros((1, 2))
    return pts.min(axis=0), pts.max(axis=0)


def _area(lo: np.ndarray, hi: np.ndarray) -> float:
    return float(max(hi[0] - lo[0], 1e-6) * max(hi[1] - lo[1], 1e-6))


def _draw_segments(ax: Any, seg: np.ndarray, style: str, label: str | None) -> None:
    from matplotlib.collections import LineCollection

    if not len(seg):
        return
    s = STYLE[style]
    ax.add_collection(
        LineCollection(
            list(seg.reshape(-1, 2, 2)),
            colors=s["color"],
            linewidths=s["lw"],
            linestyles="dotted" if s["ls"] == ":" else "solid",
            label=label,
        )
    )


def plot_paths(
    real_xy: ArrayLike,
    virtual_xy: ArrayLike,
    plan_or_segments: FloorPlan | ArrayLike,
    out_path: str | Path,
    title: str = "Real (blue) and virtual (red) paths",
    resets_xy: ArrayLike | None = None,
    truth_xy: ArrayLike | None = None,
    walls_label: str = "walls",
) -> Path:
    """Write the paths figure (PNG, PDF or SVG by extension), in the room frame ``map`` (m).

    The room's walls black (``walls_label`` names them: "walls" or "line map"), the
    walkable area dotted, the real path blue, the truth dashed green, the virtual
    path red, resets as orange crosses.
    """
    real = np.asarray(real_xy, dtype=float).reshape(-1, 2)
    virt = np.asarray(virtual_xy, dtype=float).reshape(-1, 2)
    truth = None if truth_xy is None else np.asarray(truth_xy, dtype=float).reshape(-1, 2)
    resets = np.zeros((0, 2)) if resets_xy is None else np.asarray(resets_xy, float).reshape(-1, 2)
    walls, area = _segments(plan_or_segments)
    room_lo, room_hi = _box(walls if len(walls) else real)
    v_lo, v_hi = _box(virt, walls if len(walls) else real)
    split = _area(room_lo, room_hi) < MIN_ROOM_SHARE * _area(v_lo, v_hi)
    fig, axes = new_figure(2 if split else 1)
    ax = axes[0]
    _draw_segments(ax, walls, "walls", walls_label)
    if area is not None:
        _draw_segments(ax, area, "area", "walkable area")
    if not split:
        ax.plot(virt[:, 0], virt[:, 1], **STYLE["virtual"], label="virtual path")
    if truth is not None and len(truth):
        ax.plot(truth[:, 0], truth[:, 1], **STYLE["truth"], label="real path (truth)")
    ax.plot(real[:, 0], real[:, 1], **STYLE["real"], label="real path")
    if len(real):
        ax.plot(real[:1, 0], real[:1, 1], **STYLE["start"], label="start")
    if len(resets):
        ax.plot(resets[:, 0], resets[:, 1], **STYLE["resets"], label=f"resets ({len(resets)})")
    if split:
        fit_to(ax, *_box(walls if len(walls) else real, real))
        finish_plan_axes(
            ax, "The real room (to scale)", "x (m, map)", "y (m, map)", adjustable="box"
        )
        _virtual_panel(axes[1], virt, walls)
        fig.suptitle(wrap_title(title, 130), fontsize=10)
    else:
        fit_to(ax, v_lo, v_hi)
        finish_plan_axes(ax, title, "x (m, map)", "y (m, map)", title_size=10, adjustable="box")
    scale_bar(ax)
    return save_figure(fig, out_path)


def _virtual_panel(ax: Any, virt: np.ndarray, walls: np.ndarray) -> None:
    """The virtual path in the virtual world, with the room's outline at the start."""
    _draw_segments(ax, walls, "map", "the room, at the start")
    ax.plot(virt[:, 0], virt[:, 1], **STYLE["virtual"], label="virtual path")
    if len(virt):
        ax.plot(virt[:1, 0], virt[:1, 1], **STYLE["start"], label="start")
    fit_to(ax, *_box(virt, walls))
    finish_plan_axes(ax, "The virtual world", "x (m, virtual)", "y (m, virtual)", adjustable="box")
    scale_bar(ax)
