"""Horn's solution, the viewing-range outlier rejection and point-to-point ICP."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from freewalk.errors import ConfigError, MatchError
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_inverse
from freewalk.logs.rooms import load_room
from freewalk.mapping.correspondence import build_tree, nearest_brute_force, nearest_kdtree
from freewalk.mapping.downsample import effective_step, voxel_downsample
from freewalk.mapping.horn import horn_align, horn_quaternion
from freewalk.mapping.icp import IcpConfig, icp_point_to_point
from freewalk.mapping.outliers import in_viewing_range, viewing_range_rad
from freewalk.sim.laser import SimulatedLaser


def _room_points(rng: np.random.Generator, n: int = 400) -> np.ndarray:
    """Points on the walls of an irregular room (a rectangle and a box)."""
    walls = [
        ((0, 0), (8, 0)),
        ((8, 0), (8, 5)),
        ((8, 5), (0, 5)),
        ((0, 5), (0, 0)),
        ((3, 2), (4, 2)),
        ((4, 2), (4, 3.5)),
    ]
    pts = []
    for a, b in walls:
        t = rng.random(n // len(walls))[:, None]
        pts.append(np.asarray(a) + t * (np.asarray(b) - np.asarray(a)))
    return np.vstack(pts) - np.array([4.0, 2.5])


@given(x=st.floats(-2, 2), y=st.floats(-2, 2), yaw=st.floats(-3.1, 3.1), seed=st.integers(0, 1000))
@settings(max_examples=60, deadline=None)
def test_horn_is_exact_for_noise_free_pairs(x: float, y: float, yaw: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    src = rng.normal(size=(30, 2)) * 3
    T = np.array([x, y, yaw])
    est = horn_align(src, se2_apply(T, src))
    assert np.allclose(est[:2], T[:2], atol=1e-9)
    assert abs(np.angle(np.exp(1j * (est[2] - yaw)))) < 1e-9


def test_horn_3d_quaternion_and_weights() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal(size=(20, 3))
    q_true = np.array([np.cos(0.3), np.sin(0.3) * 0.6, 0.0, np.sin(0.3) * 0.8])
    from freewalk.geometry.quaternion import q_rotate

    b = np.array([q_rotate(q_true, p) for p in a]) + np.array([1.0, -2.0, 0.5])
    q, d = horn_quaternion(a, b)
    assert np.allclose(q, q_true, atol=1e-9) and np.allclose(d, [1.0, -2.0, 0.5], atol=1e-9)
    # a zero weight removes a corrupted pair exactly
    b2 = b.copy()
    b2[0] += 5.0
    w = np.ones(20)
    w[0] = 0.0
    q2, d2 = horn_quaternion(a, b2, w)
    assert np.allclose(q2, q_true, atol=1e-9) and np.allclose(d2, d, atol=1e-9)


def test_horn_rejects_bad_input() -> None:
    with pytest.raises(MatchError):
        horn_align(np.zeros((1, 2)), np.zeros((1, 2)))
    with pytest.raises(MatchError):
        horn_align(np.zeros((5, 2)), np.zeros((4, 2)))


def test_viewing_range_rejects_points_behind() -> None:
    pts = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [-1.0, -0.1]])
    view = (-np.deg2rad(95), np.deg2rad(95))
    assert in_viewing_range(pts, view).tolist() == [True, True, False, True, False]
    assert np.allclose(viewing_range_rad(pts[:2]), (0.0, np.pi / 2))
    # a full circle rejects nothing; a view across +-pi works
    assert in_viewing_range(pts, (-np.pi, np.pi)).all()
    assert in_viewing_range(pts, (np.deg2rad(150), np.deg2rad(210))).tolist() == [
        False,
        False,
        True,
        False,
        True,
    ]


def test_kdtree_equals_brute_force() -> None:
    rng = np.random.default_rng(2)
    t, q = rng.normal(size=(300, 2)), rng.normal(size=(100, 2))
    d1, i1 = nearest_kdtree(build_tree(t), q)
    d2, i2 = nearest_brute_force(t, q)
    assert np.array_equal(i1, i2) and np.allclose(d1, d2)


def test_downsample_helpers() -> None:
    assert effective_step(1081, 20, 200) == 5
    assert effective_step(180, 20, 200) == 1
    pts = np.array([[0.01, 0.01], [0.02, 0.02], [0.5, 0.5]])
    assert len(voxel_downsample(pts, 0.1)) == 2


@pytest.mark.parametrize("correspondence", ["kdtree", "brute"])
def test_icp_recovers_known_transform_exactly(correspondence: str) -> None:
    rng = np.random.default_rng(3)
    src = _room_points(rng)
    T_true = np.array([0.3, -0.2, np.deg2rad(8.0)])
    tgt = se2_apply(T_true, src)
    cfg = IcpConfig(
        correspondence=correspondence,
        downsample_step=1,
        reject_outside_view=False,
        mse_improvement_m2=0.0,
        max_iterations=100,
    )
    res = icp_point_to_point(src, tgt, np.zeros(3), cfg)
    assert res.ok
    assert np.allclose(res.T_target_source, T_true, atol=1e-6)
    assert res.rmse_m < 1e-6


def test_icp_on_simulated_utm30lx_pair() -> None:
    plan = load_room("office")
    laser = SimulatedLaser(plan, seed=4)
    c = np.asarray(plan.center, dtype=float)
    T_map_a = np.array([c[0], c[1], 0.2])
    T_a_b = np.array([0.25, 0.1, np.deg2rad(5.0)])
    T_map_b = se2_compose(T_map_a, T_a_b)
    a = laser.scan(0.0, T_map_a).points_xy()
    b = laser.scan(0.025, T_map_b).points_xy()
    # match the old scan a (source) with the new scan b (target): T_b_a
    res = icp_point_to_point(a, b, np.zeros(3))
    T_b_a = se2_inverse(T_a_b)
    assert res.ok and res.converged
    assert np.linalg.norm(res.T_target_source[:2] - T_b_a[:2]) < 0.02
    assert abs(res.T_target_source[2] - T_b_a[2]) < np.deg2rad(0.5)


def test_icp_reports_too_few_points() -> None:
    res = icp_point_to_point(np.zeros((5, 2)), np.ones((100, 2)), np.array([1.0, 2.0, 0.1]))
    assert not res.ok and "too few" in res.reason
    assert np.allclose(res.T_target_source, [1.0, 2.0, 0.1])
    nan_pts = np.full((100, 2), np.nan)
    assert not icp_point_to_point(nan_pts, nan_pts, np.zeros(3)).ok


def test_icp_reports_no_pairs_when_far_apart() -> None:
    rng = np.random.default_rng(5)
    src = _room_points(rng)
    res = icp_point_to_point(src, src + 50.0, np.zeros(3), IcpConfig(reject_outside_view=False))
    assert not res.ok and "pairs" in res.reason


def test_icp_config_validation() -> None:
    with pytest.raises(ConfigError):
        IcpConfig(correspondence="octree")
    with pytest.raises(ConfigError):
        IcpConfig(max_iterations=0)


@given(seed=st.integers(0, 10_000))
@settings(max_examples=40, deadline=None)
def test_planar_closed_form_equals_the_4x4_eigenproblem(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(25, 2)) * 4
    b = se2_apply(np.array([1.0, -0.5, rng.uniform(-3, 3)]), a) + rng.normal(size=(25, 2)) * 0.3
    zeros = np.zeros((25, 1))
    q, d = horn_quaternion(np.hstack([a, zeros]), np.hstack([b, zeros]))
    yaw = 2.0 * np.arctan2(q[3], q[0])
    est = horn_align(a, b)
    assert abs(np.angle(np.exp(1j * (est[2] - yaw)))) < 1e-9
    assert np.allclose(est[:2], d[:2], atol=1e-9)
