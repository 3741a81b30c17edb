"""Plot a foot track: the dead-reckoned path, one point per stance, the measured footprints."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Protocol

import numpy as np

from freewalk.inertial.pipeline import FootTrack
from freewalk.logs.sources import ImuLog
from freewalk.viz.figures import STYLE, finish_plan_axes, new_figure, save_figure, scale_bar


class TrackReport(Protocol):
    """What the plot reads of a track report (``freewalk.apps.tracking.TrackReport``)."""

    @property
    def log(self) -> ImuLog: ...
    @property
    def track(self) -> FootTrack: ...
    @property
    def footprints(self) -> dict[str, float | int] | None: ...
    @property
    def loop(self) -> dict[str, float] | None: ...


def plot_track(report: TrackReport, path: str | Path) -> Path:
    """Write the track figure (PNG, PDF or SVG by extension), seen from above; returns the path.

    With footprints, our track is rotated about the origin onto them (the
    alignment used for the error) so that both are drawn in the truth's frame.
    """
    z = report.track.zupt
    p = (
        z.positions_m[:, :2] - z.stride_positions_m[:1, :2]
        if len(z.stride_positions_m)
        else z.positions_m[:, :2]
    )
    fp = (
        z.stride_positions_m[:, :2] - z.stride_positions_m[:1, :2]
        if len(z.stride_positions_m)
        else np.zeros((0, 2))
    )
    a = math.radians(float(report.footprints["alignment_deg"])) if report.footprints else 0.0
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    p, fp = p @ rot.T, fp @ rot.T
    fig, axes = new_figure(1)
    ax = axes[0]
    ax.plot(p[:, 0], p[:, 1], **STYLE["real"], label=f"foot path (ZUPT), {len(fp)} stances (dots)")
    ax.plot(fp[:, 0], fp[:, 1], "o", ms=2.5, color=STYLE["real"]["color"])
    gt = report.log.meta.get("footprints_m")
    if gt is not None:
        g = np.asarray(gt, dtype=float)
        ax.plot(
            g[:, 0],
            g[:, 1],
            **(STYLE["truth"] | {"marker": "x", "ms": 5}),
            label=f"measured footprints ({len(g)})",
        )
    ax.plot([0.0], [0.0], **STYLE["start"], label="start")
    title = f"{Path(report.log.source).name}: {z.distance_m:.1f} m, {z.n_strides} strides"
    if report.footprints:
        title += f", footprint error {report.footprints['mean_error_pct']:.2f}%"
    if report.loop:
        title += f", loop closure {report.loop['error_pct']:.2f}%"
    finish_plan_axes(ax, title, "x (m)", "y (m)")
    scale_bar(ax)
    return save_figure(fig, path)
