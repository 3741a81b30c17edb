"""Line extraction on known geometry (Ch. III-F.3)."""

import numpy as np

from freewalk.logs.rooms import load_room
from freewalk.mapping.lines import LineConfig, extract_segments, line_params
from freewalk.sim.laser import SimulatedLaser


def _seg_len(seg: np.ndarray) -> np.ndarray:
    return np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])


def test_square_room_gives_four_walls() -> None:
    plan = load_room("square-10")
    scan = SimulatedLaser(plan, seed=3).scan(0.0, [5.0, 5.0, 0.3])
    seg = extract_segments(scan.points_xy())
    long = seg[_seg_len(seg) > 2.0]
    assert len(long) in (4, 5)  # four walls; the wall behind may be cut by the 90-degree blind spot
    r, _ = line_params(long)
    assert np.all(np.abs(r - 5.0) < 0.02)  # every wall is 5 m from the centre


def test_noise_free_line_is_exact() -> None:
    x = np.linspace(1.0, 4.0, 200)
    pts = np.column_stack([x, 2.0 + 0.5 * x])
    seg = extract_segments(pts)
    assert seg.shape == (1, 4)
    np.testing.assert_allclose(seg[0], [1.0, 2.5, 4.0, 4.0], atol=1e-9)


def test_corner_is_split_and_gap_is_left_open() -> None:
    a = np.column_stack([np.linspace(0, 3, 100), np.zeros(100)])
    b = np.column_stack([np.full(100, 3.0), np.linspace(0.03, 3, 100)])
    c = np.column_stack([np.full(50, 3.0), np.linspace(4.5, 6, 50)])  # 1.5 m gap
    seg = extract_segments(np.vstack([a, b, c]), LineConfig(gap_per_range=0.0))
    assert len(seg) == 3
    np.testing.assert_allclose(np.sort(_seg_len(seg)), [1.5, 2.97, 3.0], atol=0.05)


def test_too_few_points_gives_nothing() -> None:
    assert extract_segments(np.zeros((0, 2))).shape == (0, 4)
    assert extract_segments(np.array([[1.0, 1.0], [1.1, 1.0]])).shape == (0, 4)


def test_line_params_eq_3_13() -> None:
    r, th = line_params(np.array([[2.0, -1.0, 2.0, 1.0], [-1.0, 3.0, 1.0, 3.0]]))
    np.testing.assert_allclose(r, [2.0, 3.0])
    np.testing.assert_allclose(th, [0.0, np.pi / 2])
