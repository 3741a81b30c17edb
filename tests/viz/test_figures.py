"""Every plot kind, from short real runs, in every format: the bytes are that format, the
legend's colours are distinct, and the real room covers at least a third of its panel."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import to_rgb

from freewalk.errors import ConfigError
from freewalk.logs.rooms import load_room
from freewalk.viz.figures import FIGURE_FORMATS, figure_format

pytestmark = pytest.mark.slow  # long: the suite starts it first (tests/conftest.py)

MAGIC = {"png": b"\x89PNG\r\n\x1a\n", "pdf": b"%PDF-", "jpg": b"\xff\xd8\xff"}


def is_format(path: Path, fmt: str) -> bool:
    data = path.read_bytes()
    if fmt == "svg":
        return data.lstrip().startswith(b"<?xml") and b"<svg" in data[:2000]
    return data.startswith(MAGIC[fmt])


@pytest.fixture
def kept_figures(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The figures save_figure closes, kept open for inspection."""
    kept: list[Any] = []
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    return kept


def _legend_colours(fig: Any) -> list[list[tuple[float, float, float]]]:
    out = []
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is None:
            continue
        colours = []
        for handle in legend.legend_handles:
            if hasattr(handle, "get_color"):
                c = handle.get_color()
            else:
                c = handle.get_edgecolor()
            c = np.asarray(c if isinstance(c, str) else np.asarray(c).reshape(-1, 4)[0][:3])
            colours.append(to_rgb(c.item() if c.ndim == 0 else tuple(c)))
        out.append(colours)
    return out


def assert_distinct_legend(fig: Any) -> None:
    groups = _legend_colours(fig)
    assert groups, "no legend"
    for colours in groups:
        for a, b in itertools.combinations(colours, 2):
            assert np.linalg.norm(np.subtract(a, b)) > 0.15, (a, b, colours)


def room_share(fig: Any, room_box: tuple[float, float, float, float]) -> float:
    """The share of the first panel's area that the room's bounding box covers."""
    fig.canvas.draw()
    ax = fig.axes[0]
    x0, y0, x1, y1 = room_box
    corners = ax.transData.transform([[x0, y0], [x1, y1]])
    room = abs(np.prod(corners[1] - corners[0]))
    box = ax.get_window_extent()
    return float(room / (box.width * box.height))


@pytest.fixture(scope="module")
def sim_run() -> Any:
    from freewalk.apps.simulate import SimulateRequest, simulate

    return simulate(
        SimulateRequest("square-10", "potential-field", "imperceptible", length_m=120.0)
    ).results[0]


@pytest.mark.parametrize("fmt", FIGURE_FORMATS)
def test_paths_plot_splits_the_room_to_scale(
    fmt: str, sim_run: Any, tmp_path: Path, kept_figures: list[Any]
) -> None:
    from freewalk.viz.paths import plot_paths

    plan = load_room("square-10")
    out = plot_paths(
        sim_run.real_xy, sim_run.virtual_xy, plan, tmp_path / f"p.{fmt}", "t", sim_run.resets_xy
    )
    assert is_format(out, fmt)
    fig = kept_figures[-1]
    assert len(fig.axes) == 2  # a 120 m virtual path dwarfs a 10 m room: two panels
    assert_distinct_legend(fig)
    lo, hi = plan.walls.min(axis=0), plan.walls.max(axis=0)
    assert room_share(fig, (*lo, *hi)) >= 1 / 3


def test_paths_plot_one_panel_when_the_paths_fit(tmp_path: Path, kept_figures: list[Any]) -> None:
    from freewalk.viz.paths import plot_paths

    plan = load_room("court")
    lo, hi = plan.walls.min(axis=0), plan.walls.max(axis=0)
    t = np.linspace(0, 1, 50)[:, None]
    real = lo + (hi - lo) * (0.3 + 0.4 * t)
    plot_paths(real, real + 1.0, plan, tmp_path / "p.png", truth_xy=real + 0.1)
    fig = kept_figures[-1]
    assert len(fig.axes) == 1
    assert_distinct_legend(fig)
    assert room_share(fig, (*lo, *hi)) >= 1 / 3


@pytest.mark.parametrize("fmt", FIGURE_FORMATS)
def test_map_plot_shows_the_estimate_against_the_truth(
    fmt: str, tmp_path: Path, kept_figures: list[Any]
) -> None:
    from freewalk.apps.mapping import MapRequest, map_source, write_outputs

    report = map_source(MapRequest("sim:square-10", length_m=12.0))
    (out,) = write_outputs(report, plot=tmp_path / f"m.{fmt}")
    assert is_format(out, fmt)
    fig = kept_figures[-1]
    assert len(fig.axes) == 2  # the plan view and the error per scan
    assert_distinct_legend(fig)
    assert "ATE" in fig.axes[0].get_title() and "rms" in fig.axes[1].get_title()


@pytest.mark.parametrize("fmt", FIGURE_FORMATS)
def test_track_plot(fmt: str, shared_data: Path, tmp_path: Path, kept_figures: list[Any]) -> None:
    from freewalk.apps.tracking import TrackRequest, track_file, write_outputs

    report = track_file(TrackRequest(shared_data / "imu/gait-driven/SensorConnectData_31.csv.gz"))
    (out,) = write_outputs(report, plot=tmp_path / f"t.{fmt}")
    assert is_format(out, fmt)
    fig = kept_figures[-1]
    assert_distinct_legend(fig)
    title = fig.axes[0].get_title()
    assert "strides" in title and "footprint error" in title


def test_run_folder_title_never_says_none() -> None:
    from freewalk.runtime.outputs import paths_title

    live = {"controller": "potential-field", "room": None, "duration_s": 60.0, "resets": 2}
    title = paths_title(live)
    assert "None" not in title and "potential-field" in title and "2 resets" in title
    sim = paths_title({"controller": "s2c", "room": "court", "real_estimate_rmse_m": 0.2})
    assert "in court" in sim and "0.20 m" in sim


def test_unsupported_extension_is_a_clear_error(tmp_path: Path) -> None:
    from freewalk.viz.paths import plot_paths

    with pytest.raises(ConfigError, match=r"\.gif.*supported: \.png, \.pdf, \.svg"):
        plot_paths([[0, 0]], [[0, 0]], load_room("square-10"), tmp_path / "x.gif")
    assert not list(tmp_path.iterdir())
    assert figure_format("a.JPG", ("png", "jpg")) == "jpeg"


@pytest.mark.parametrize("fmt", ["png", "jpg"])
def test_viewer_screenshot_format_and_inset(fmt: str, tmp_path: Path) -> None:
    pytest.importorskip("panda3d")
    from freewalk.viz.viewer import FarmViewer

    from .test_viewer import _pose

    room = np.array([[0, 0, 10, 0], [10, 0, 10, 10], [10, 10, 0, 10], [0, 10, 0, 0]], float)
    viewer = FarmViewer(room, size=(320, 240), offscreen=True)
    try:
        viewer.show(_pose(), real_path_xy=[[5, 5], [6, 5], [6, 6]])
        out = viewer.screenshot(tmp_path / f"v.{fmt}")
        clock = viewer._clock.getText()
    finally:
        viewer.close()
    assert is_format(out, fmt)
    assert clock == "t = 1.0 s"
    with pytest.raises(ConfigError, match="supported"):
        figure_format(tmp_path / "v.pdf", ("png", "jpg", "jpeg"))
