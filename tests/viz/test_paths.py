"""plot_paths: a PNG from a floor plan or from bare segments."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freewalk.logs.rooms import load_room
from freewalk.viz.paths import plot_paths


def test_plot_paths_from_plan_and_segments(tmp_path: Path) -> None:
    real = np.column_stack([np.linspace(1, 5, 50), np.full(50, 2.0)])
    virt = np.column_stack([np.linspace(1, 15, 50), np.full(50, 2.0)])
    a = plot_paths(real, virt, load_room("court"), tmp_path / "a.png", resets_xy=[[5.0, 2.0]])
    b = plot_paths(real, virt, load_room("square-10").segments, tmp_path / "b.png", title="t")
    for p in (a, b):
        assert p.read_bytes()[:4] == b"\x89PNG"
    assert not list(tmp_path.glob("*.tmp*"))
