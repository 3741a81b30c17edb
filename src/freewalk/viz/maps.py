"""Plots like the dissertation's map figures (Fig. 41-44, 49, 52): the line map in
colours, the map points, the estimated trajectory in red and the ground truth in blue."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freewalk.geometry.trajectory import Trajectory2D
from freewalk.mapping.linemap import LineMap
from freewalk.viz.figures import finish_plan_axes, save_figure


def plot_map(
    path: str | Path,
    line_map: LineMap,
    trajectory: Trajectory2D | None = None,
    ground_truth: Trajectory2D | None = None,
    title: str = "",
) -> Path:
    """Write a PNG (Agg backend) of a map and trajectories; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    if line_map.points is not None and len(line_map.points):
        p = line_map.points
        ax.plot(p[:, 0], p[:, 1], ".", ms=0.8, color="0.7", label=f"points ({len(p)})")
    if len(line_map):
        colours = plt.get_cmap("tab10")(np.arange(len(line_map)) % 10)
        ax.add_collection(
            LineCollection(
                list(line_map.segments.reshape(-1, 2, 2)),
                colors=colours,
                linewidths=1.2,
                label=f"lines ({len(line_map)})",
            )
        )
    if ground_truth is not None:
        g = ground_truth.positions_xy
        ax.plot(g[:, 0], g[:, 1], "-", lw=1.0, color="tab:blue", label="ground truth")
    if trajectory is not None:
        t = trajectory.positions_xy
        ax.plot(
            t[:, 0], t[:, 1], ".", ms=1.5, color="tab:red", label=f"trajectory ({len(t)} scans)"
        )
        ax.plot(t[:1, 0], t[:1, 1], "k^", ms=6, label="start")
    ax.autoscale()
    finish_plan_axes(
        ax,
        title or "Laser scan map",
        f"x ({line_map.units}, frame {line_map.frame})",
        f"y ({line_map.units})",
    )
    return save_figure(fig, path)
