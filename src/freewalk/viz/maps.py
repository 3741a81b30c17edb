"""Map figures like the dissertation's (Fig. 41-44, 49, 52): the line map, the scans'
points, the estimated trajectory against the ground truth.

Map lines grey, scan points light grey, the estimate blue, the truth dashed green
(:data:`freewalk.viz.figures.STYLE`).  With ground truth a second panel plots the
position error against the scan number, so that a failure (a jump, a drift) is
visible at a glance rather than hidden in a tangle of lines.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from freewalk.geometry.trajectory import Trajectory2D
from freewalk.mapping.linemap import LineMap
from freewalk.viz.figures import (
    STYLE,
    finish_plan_axes,
    new_figure,
    save_figure,
    scale_bar,
    wrap_title,
)

MAX_POINTS = 20000  # scan points drawn (evenly thinned beyond this)


def plot_map(
    path: str | Path,
    line_map: LineMap,
    trajectory: Trajectory2D | None = None,
    ground_truth: Trajectory2D | None = None,
    title: str = "",
    loops_xy: np.ndarray | None = None,
) -> Path:
    """Write the map figure (format by extension: PNG, PDF, SVG); returns the path.

    ``loops_xy`` (K, 2, 2): the graph SLAM's loop-closure edges, drawn between the two
    keyframes each one joins (orange)."""
    from matplotlib.collections import LineCollection

    truth = ground_truth if _comparable(trajectory, ground_truth) else None
    fig, axes = new_figure(2 if truth is not None else 1)
    ax = axes[0]
    if line_map.points is not None and len(line_map.points):
        p = line_map.points[:: max(1, len(line_map.points) // MAX_POINTS)]
        ax.plot(p[:, 0], p[:, 1], **STYLE["points"], label=f"scan points ({len(line_map.points)})")
    if len(line_map):
        ax.add_collection(
            LineCollection(
                list(line_map.segments.reshape(-1, 2, 2)),
                colors=STYLE["map"]["color"],
                linewidths=STYLE["map"]["lw"] * (0.6 if len(line_map) > 300 else 1.0),
                label=f"map lines ({len(line_map)})",
            )
        )
    if truth is not None:
        g = truth.positions_xy
        ax.plot(g[:, 0], g[:, 1], **STYLE["truth"], label="ground truth")
    if trajectory is not None and len(trajectory):
        t = trajectory.positions_xy
        ax.plot(t[:, 0], t[:, 1], **STYLE["real"], label=f"estimate ({len(t)} scans)")
        ax.plot(t[:1, 0], t[:1, 1], **STYLE["start"], label="start")
    if loops_xy is not None and len(loops_xy):
        ax.add_collection(
            LineCollection(
                list(loops_xy),
                colors=STYLE["resets"]["color"],
                linewidths=0.9,
                label=f"loop closures ({len(loops_xy)})",
            )
        )
    ax.autoscale()
    units, frame = line_map.units, line_map.frame
    finish_plan_axes(ax, title or "Laser scan map", f"x ({units}, frame {frame})", f"y ({units})")
    scale_bar(ax)
    if truth is not None and trajectory is not None:
        _error_panel(axes[1], trajectory, truth)
    return save_figure(fig, path)


def _comparable(traj: Trajectory2D | None, truth: Trajectory2D | None) -> bool:
    return traj is not None and truth is not None and len(traj) == len(truth) and len(traj) > 0


def _error_panel(ax: Any, traj: Trajectory2D, truth: Trajectory2D) -> None:
    """Position error (m) of each scan's estimate against the truth."""
    err = np.hypot(*(traj.positions_xy - truth.positions_xy).T)
    rms = float(np.sqrt(np.mean(err**2)))
    ax.plot(np.arange(len(err)), err, **STYLE["real"], label="position error")
    ax.axhline(rms, color="0.4", lw=0.8, ls=":", label=f"rms {rms:.2f} m")
    ax.set_title(
        wrap_title(
            f"Error against the truth: rms {rms:.2f} m, max {err.max():.2f} m, end {err[-1]:.2f} m"
        ),
        fontsize=9,
    )
    ax.set_xlabel("scan number")
    ax.set_ylabel("position error (m)")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, lw=0.3, color="0.85")
    ax.legend(fontsize=7.5, loc="upper left")
