"""The one home of the plots' look and their files: colours, plan-view axes, scale bar, save.

The colour convention follows the dissertation's figures: the real path (the
user in the room) blue, the virtual path red, walls and map lines black or grey,
ground truth dashed.  Every plot draws with :data:`STYLE` so that a figure reads
the same in every command, and in greyscale print the dashes still tell the
truth from the estimate.

:func:`save_figure` writes the format the file's extension asks for (PNG, PDF,
SVG; JPEG for raster shots) and refuses an unknown extension with a clear error
instead of writing PNG bytes under a ``.pdf`` name.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from freewalk.errors import ConfigError
from freewalk.logs.atomic import atomic_path

#: Vector and raster formats of the plots (by file extension).
FIGURE_FORMATS = ("png", "pdf", "svg")
#: Formats of raster shots (the viewer's screenshots).
RASTER_FORMATS = ("png", "jpg", "jpeg")

#: name -> matplotlib keyword arguments (colour, line style, width).
STYLE: dict[str, dict[str, Any]] = {
    "real": {"color": "#1f4fd1", "lw": 1.0, "ls": "-"},  # blue: the user in the room
    "virtual": {"color": "#d62728", "lw": 0.9, "ls": "-"},  # red: the virtual path
    "truth": {"color": "#2ca02c", "lw": 1.2, "ls": "--"},  # green dashed: ground truth
    "walls": {"color": "black", "lw": 1.6, "ls": "-"},  # the room's walls
    "map": {"color": "0.35", "lw": 1.1, "ls": "-"},  # grey: the line map
    "area": {"color": "0.6", "lw": 0.8, "ls": ":"},  # the walkable area
    "points": {"color": "0.72", "ms": 0.6, "ls": "none", "marker": "."},  # scan points
    "resets": {"color": "#ff7f0e", "ms": 5, "ls": "none", "marker": "x"},  # orange
    "start": {"color": "#8c2d9c", "ms": 7, "ls": "none", "marker": "^"},  # purple
}


def figure_format(path: str | Path, formats: tuple[str, ...] = FIGURE_FORMATS) -> str:
    """The format a path's extension asks for; ConfigError for an unsupported one."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in formats:
        raise ConfigError(
            f"{path}: cannot write a figure as '.{suffix}'; "
            f"supported: {', '.join('.' + f for f in formats)}"
        )
    return "jpeg" if suffix == "jpg" else suffix


def finish_plan_axes(
    ax: Any,
    title: str,
    xlabel: str,
    ylabel: str,
    title_size: float = 9,
    adjustable: str | None = "datalim",
    legend: bool = True,
) -> None:
    """Equal aspect, labels, a light grid and the legend on a plan view (x, y in metres)."""
    if adjustable is None:
        ax.set_aspect("equal")
    else:
        ax.set_aspect("equal", adjustable=adjustable)
    ax.set_title(wrap_title(title), fontsize=title_size)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3, color="0.85")
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7.5, loc="best", framealpha=0.85)


def wrap_title(title: str, width_chars: int = 64) -> str:
    """A title broken into lines that fit a 6-inch panel (never cut at the figure's edge)."""
    import textwrap

    return "\n".join(textwrap.fill(line, width_chars) for line in title.splitlines())


def fit_to(ax: Any, xy_min: Any, xy_max: Any, margin: float = 0.06) -> None:
    """Set equal-aspect limits that frame the box [xy_min, xy_max] with a small margin."""
    (x0, y0), (x1, y1) = xy_min, xy_max
    pad = margin * max(x1 - x0, y1 - y0, 1e-6)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)


def scale_bar(ax: Any, length_m: float | None = None) -> None:
    """A scale bar (metres) in the lower left of a plan view."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    x0, x1 = ax.get_xlim()
    span = abs(x1 - x0)
    if length_m is None:
        length_m = nice_length(span / 5.0)
    bar = AnchoredSizeBar(
        ax.transData,
        length_m,
        f"{length_m:g} m",
        "lower left",
        pad=0.4,
        frameon=False,
        size_vertical=0,
    )
    ax.add_artist(bar)


def nice_length(x: float) -> float:
    """The largest of 1, 2, 5 x 10^k that is at most x (x > 0)."""
    import math

    if not x > 0:
        return 1.0
    k = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10**k <= x:
            return m * 10**k
    return 10.0**k


def new_figure(panels: int = 1, size_in: float = 6.0) -> tuple[Any, list[Any]]:
    """A headless (Agg) figure with ``panels`` plan-view axes side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, panels, figsize=(size_in * panels, size_in), squeeze=False)
    return fig, list(axes[0])


def save_figure(fig: Any, path: str | Path, dpi: float | None = 150, tight: bool = True) -> Path:
    """Write a figure in the format its extension names (PNG, PDF, SVG), atomically; close it."""
    import matplotlib.pyplot as plt

    out = Path(path)
    fmt = figure_format(out)
    if tight:  # leave room for a figure title above the panels' own titles
        fig.tight_layout(rect=(0, 0, 1, 0.95) if fig._suptitle is not None else None)
    try:
        with atomic_path(out) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=_metadata(fmt))
    finally:
        plt.close(fig)
    return out


def _metadata(fmt: str) -> dict[str, Any] | None:
    """Reproducible files: no creation date in PDF/SVG metadata."""
    if fmt == "pdf":
        return {"CreationDate": None, "Creator": "freewalk"}
    if fmt == "svg":
        return {"Date": None, "Creator": "freewalk"}
    return None


def save_rgb(rgb: Any, path: str | Path) -> Path:
    """Write an (H, W, 3) uint8 picture as PNG or JPEG by its extension, atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image

    out = Path(path)
    fmt = figure_format(out, RASTER_FORMATS)
    with atomic_path(out) as tmp:
        if fmt == "jpeg":
            from PIL import Image

            Image.fromarray(rgb).save(tmp, format="JPEG", quality=92)
        else:
            matplotlib.image.imsave(tmp, rgb, format="png")
    return out
