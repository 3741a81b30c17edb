"""The graph SLAM's optimised map: points, lines, keyframe path and the loop closures drawn."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freewalk.geometry.trajectory import Trajectory2D
from freewalk.mapping.graph_slam import GraphSlamResult
from freewalk.mapping.linemap import LineMap
from freewalk.viz.figures import finish_plan_axes, save_figure


def plot_graph_map(
    path: str | Path,
    line_map: LineMap,
    graph: GraphSlamResult,
    ground_truth: Trajectory2D | None = None,
    title: str = "",
) -> Path:
    """Write a PNG: the map at the optimised poses, the trajectory, loop-closure edges."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(8, 8), dpi=120)
    if line_map.points is not None and len(line_map.points):
        p = line_map.points
        ax.plot(p[:, 0], p[:, 1], ".", ms=0.6, color="0.35", label=f"map points ({len(p)})")
    if len(line_map):
        ax.add_collection(
            LineCollection(
                list(line_map.segments.reshape(-1, 2, 2)),
                colors="tab:green",
                linewidths=0.8,
                label=f"lines ({len(line_map)})",
            )
        )
    if ground_truth is not None:
        g = ground_truth.positions_xy
        ax.plot(g[:, 0], g[:, 1], "-", lw=0.8, color="tab:blue", label="ground truth")
    t = graph.trajectory.positions_xy
    ax.plot(t[:, 0], t[:, 1], "-", lw=0.7, color="tab:red", label=f"trajectory ({len(t)} scans)")
    K = graph.keyframe_poses
    if graph.loops:
        seg = np.array([[K[lp.j, :2], K[lp.k, :2]] for lp in graph.loops])
        ax.add_collection(
            LineCollection(
                list(seg),
                colors="tab:orange",
                linewidths=1.0,
                label=f"loop closures ({len(graph.loops)})",
            )
        )
    ax.plot(t[:1, 0], t[:1, 1], "k^", ms=6, label="start")
    ax.autoscale()
    finish_plan_axes(ax, title or "Graph SLAM map", "x (m, frame map)", "y (m)")
    return save_figure(fig, path)
