"""TUM trajectory files: round trips and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from freewalk.errors import FormatError, InputError
from freewalk.geometry.quaternion import q_from_euler
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.logs.tum import read_tum, read_tum_2d, write_tum, write_tum_2d


@given(seed=st.integers(0, 10_000), n=st.integers(1, 40))
@settings(max_examples=25, deadline=None)
def test_round_trip_2d(tmp_path_factory: pytest.TempPathFactory, seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    poses = np.column_stack(
        [
            rng.normal(size=n) * 10,
            rng.normal(size=n) * 10,
            rng.uniform(-np.pi + 1e-6, np.pi - 1e-6, n),
        ]
    )
    traj = Trajectory2D(t_s=np.sort(rng.uniform(0, 100, n)), poses=poses)
    path = tmp_path_factory.mktemp("tum") / "traj.tum"
    write_tum_2d(path, traj)
    back = read_tum_2d(path)
    assert np.allclose(back.t_s, traj.t_s, atol=1e-8)
    assert np.allclose(back.poses[:, :2], poses[:, :2], atol=1e-8)
    assert np.allclose(np.angle(np.exp(1j * (back.poses[:, 2] - poses[:, 2]))), 0, atol=1e-7)


def test_round_trip_3d(tmp_path: Path) -> None:
    q = np.array([q_from_euler(0.1, -0.2, 2.0), q_from_euler(0.0, 0.3, -1.0)])
    xyz = np.array([[1.0, 2.0, 3.0], [-1.0, 0.5, 0.25]])
    write_tum(tmp_path / "a.tum", np.array([0.5, 1.5]), xyz, q, header="test")
    t, xyz2, q2 = read_tum(tmp_path / "a.tum")
    assert np.allclose(t, [0.5, 1.5]) and np.allclose(xyz2, xyz) and np.allclose(q2, q)
    assert not list(tmp_path.glob("*.tmp*"))


@pytest.mark.parametrize(
    "body, where",
    [
        ("0 1 2 3 0 0 0 1\n1 2 3 0 0 0 1\n", ":2"),
        ("0 1 2 3 0 0 0 1\n1 x 3 0 0 0 0 1\n", ":2"),
        ("# c\n0 1 2 3 0 0 0 2\n", ":2"),
        ("0 1 nan 3 0 0 0 1\n", ":1"),
        ("# only a comment\n", "no poses"),
    ],
)
def test_bad_input_names_the_line(tmp_path: Path, body: str, where: str) -> None:
    p = tmp_path / "bad.tum"
    p.write_text(body)
    with pytest.raises(FormatError, match=where):
        read_tum(p)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such file"):
        read_tum(tmp_path / "none.tum")
