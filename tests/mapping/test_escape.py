"""The local-minimum escape, the coarse search, the fit quality and the point-to-line polish."""

from __future__ import annotations

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_inverse
from freewalk.logs.rooms import load_room
from freewalk.mapping.escape import EscapeConfig, icp_with_escape
from freewalk.mapping.icp import IcpConfig, icp_point_to_point
from freewalk.mapping.plicp import icp_point_to_line, scan_normals, target_normals
from freewalk.mapping.quality import FreeSpace, fit_quality
from freewalk.mapping.search import coarse_search
from freewalk.sim.laser import SimulatedLaser

ICP_ALL = IcpConfig(reject_outside_view=False, downsample_step=1)


def _l_room() -> np.ndarray:
    """Points along an L-shaped room's walls, seen all around (a 360-degree outline)."""
    walls = [
        ((0, 0), (10, 0)),
        ((10, 0), (10, 4)),
        ((10, 4), (4, 4)),
        ((4, 4), (4, 10)),
        ((4, 10), (0, 10)),
        ((0, 10), (0, 0)),
    ]
    pts = []
    for a, b in walls:
        n = int(np.hypot(b[0] - a[0], b[1] - a[1]) * 20)
        t = np.linspace(0, 1, n)[:, None]
        pts.append(np.asarray(a, float) + t * (np.asarray(b, float) - np.asarray(a, float)))
    return np.vstack(pts) - np.array([2.0, 2.0])


def test_escape_leaves_a_constructed_local_minimum() -> None:
    src = _l_room()
    T_true = np.array([0.3, -0.2, np.deg2rad(40.0)])
    tgt = se2_apply(T_true, src)
    # plain ICP from identity is trapped: the rotation stays far off
    plain = icp_point_to_point(src, tgt, np.zeros(3), ICP_ALL)
    assert plain.ok and abs(plain.T_target_source[2] - T_true[2]) > np.deg2rad(20)
    # the escape kicks it out of the minimum (user-specified 20-degree rotation)
    res, fit, restarts = icp_with_escape(
        src, tgt, np.zeros(3), ICP_ALL, EscapeConfig(kick_rad=np.deg2rad(20), max_restarts=6)
    )
    assert restarts >= 1
    assert np.linalg.norm(res.T_target_source[:2] - T_true[:2]) < 0.05
    assert abs(res.T_target_source[2] - T_true[2]) < np.deg2rad(1.0)
    assert fit.score_m < 0.03


def test_escape_does_nothing_when_not_trapped() -> None:
    src = _l_room()
    T_true = np.array([0.1, 0.05, np.deg2rad(5.0)])
    _, fit, restarts = icp_with_escape(src, se2_apply(T_true, src), np.zeros(3), ICP_ALL)
    assert restarts == 0 and fit.bounded_mean_m < 0.05


def _office_pair(T_a_b: np.ndarray, seed: int = 3) -> tuple[np.ndarray, np.ndarray, LaserScan]:
    plan = load_room("office")
    laser = SimulatedLaser(plan, seed=seed)
    c = np.asarray(plan.center, dtype=float)
    T_map_a = np.array([c[0], c[1], 0.1])
    a = laser.scan(0.0, T_map_a)
    b = laser.scan(0.025, se2_compose(T_map_a, T_a_b))
    return a.points_xy(), b.points_xy(), b


def test_coarse_search_finds_a_large_motion_without_prior() -> None:
    T_a_b = np.array([0.8, -0.3, np.deg2rad(30.0)])
    a, b, scan_b = _office_pair(T_a_b)
    truth = se2_inverse(T_a_b)  # T_b_a
    free = FreeSpace(scan_b.angle_min_rad, scan_b.angle_increment_rad, scan_b.ranges_m)
    view = (scan_b.angle_min_rad, scan_b.angle_max_rad)
    cands = coarse_search(a, b, np.zeros(3), free_space=free, view_rad=view)
    best = None
    for T, _ in cands:
        r = icp_point_to_point(a, b, T)
        from scipy.spatial import cKDTree

        q = fit_quality(a, cKDTree(b), r.T_target_source, view, free_space=free)
        if best is None or q.score_m < best[1]:
            best = (r, q.score_m)
    assert best is not None
    assert np.linalg.norm(best[0].T_target_source[:2] - truth[:2]) < 0.05
    assert abs(best[0].T_target_source[2] - truth[2]) < np.deg2rad(1.0)


def test_free_space_and_occlusion() -> None:
    # a 3-beam scan: returns at 2 m straight ahead and to both sides
    fs = FreeSpace(-np.pi / 2, np.pi / 2, np.array([2.0, 2.0, 2.0]), tol_m=0.1, tol_per_m=0.0)
    free, hidden = fs.classify(np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [-1.0, 0.0]]))
    assert free.tolist() == [True, False, False, False]
    assert hidden.tolist() == [False, False, True, False]


def test_point_to_line_removes_along_wall_bias() -> None:
    T_a_b = np.array([0.03, 0.0, np.deg2rad(0.3)])
    a, b, _ = _office_pair(T_a_b, seed=5)
    truth = se2_inverse(T_a_b)
    p2p = icp_point_to_point(a, b, np.zeros(3))
    pl = icp_point_to_line(a, b, p2p.T_target_source, normals=scan_normals(b))
    assert pl.ok
    assert np.linalg.norm(pl.T_target_source[:2] - truth[:2]) < 0.005
    # the two normal estimates agree on a straight wall
    from scipy.spatial import cKDTree

    wall = np.column_stack([np.linspace(0, 5, 50), np.full(50, 2.0)])
    n1 = scan_normals(wall)
    n2, planarity = target_normals(cKDTree(wall))
    assert np.allclose(np.abs(n1[:, 1]), 1.0) and np.allclose(np.abs(n2[:, 1]), 1.0)
    assert planarity.min() > 0.99


def test_point_to_line_keeps_the_guess_along_an_unobserved_direction() -> None:
    # two parallel walls: motion along them (x) is not observed
    x = np.linspace(-10, 10, 200)
    walls = np.vstack(
        [np.column_stack([x, np.full(200, 1.5)]), np.column_stack([x + 0.05, np.full(200, -1.5)])]
    )
    target = walls + np.array([0.0, 0.1])
    guess = np.array([0.3, 0.0, 0.0])
    res = icp_point_to_line(
        walls, target, guess, IcpConfig(reject_outside_view=False), degeneracy_ratio=0.01
    )
    assert res.ok
    assert abs(res.T_target_source[0] - 0.3) < 1e-6  # along the walls: the guess is kept
    assert abs(res.T_target_source[1] - 0.1) < 1e-3  # across: solved
