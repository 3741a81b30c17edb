"""Relations files: the real benchmark files read; bad lines name file and line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from freewalk.errors import FormatError, InputError
from freewalk.logs.relations import read_relations


def test_reads_the_four_benchmark_files(shared_data: Path) -> None:
    counts = {"intel": 2984, "aces": 1279, "fr079": 1685, "mit-csail": 1172}
    for name, n in counts.items():
        rel = read_relations(shared_data / "slam-benchmark" / f"{name}.relations")
        assert len(rel) == n
        assert rel.motion.shape == (n, 3)
        assert np.all(np.abs(rel.motion[:, 2]) <= np.pi + 1e-6)


def test_comments_and_commas(tmp_path: Path) -> None:
    p = tmp_path / "r.relations"
    p.write_text("# t1 t2 x y z roll pitch yaw\n\n1.0 2.0 0.5 0.1 0 0 0 0.2\n3,4,1,2,0,0,0,-0.1\n")
    rel = read_relations(p)
    assert rel.t1_s.tolist() == [1.0, 3.0]
    assert rel.motion.tolist() == [[0.5, 0.1, 0.2], [1.0, 2.0, -0.1]]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1 2 3\n", "r.relations:1: expected 8 values"),
        ("1 2 0 0 0 0 0 0\n1 2 0 x 0 0 0 0\n", "r.relations:2: not a number"),
        ("1 2 0 nan 0 0 0 0\n", "r.relations:1: non-finite value"),
        ("# only a comment\n", "no relations in the file"),
    ],
)
def test_bad_lines(tmp_path: Path, text: str, message: str) -> None:
    p = tmp_path / "r.relations"
    p.write_text(text)
    with pytest.raises(FormatError, match=message):
        read_relations(p)


def test_missing_and_binary(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such relations file"):
        read_relations(tmp_path / "nope.relations")
    p = tmp_path / "b.relations"
    p.write_bytes(b"\x1f\x8b\x08\x00\xff\xfe")
    with pytest.raises(FormatError, match="cannot read the relations"):
        read_relations(p)
