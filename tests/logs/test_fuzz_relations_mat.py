"""Fuzzing of the relations and PyShoe .mat readers, as in tests/logs/test_fuzz_readers.py."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import scipy.io
from hypothesis import given

from freewalk.errors import FreewalkError
from freewalk.logs.imu_pyshoe import read_pyshoe
from freewalk.logs.relations import read_relations
from tests.fuzzing import FUZZ, all_finite, mutate, mutations


def relations_text() -> bytes:
    rows = [f"{1.0 + i:.6f} {1.5 + i:.6f} 0.3 0.01 0 0 0 0.05" for i in range(6)]
    return ("\n".join(rows) + "\n").encode()


def pyshoe_bytes() -> bytes:
    n = 400
    t = np.arange(n) / 200.0
    imu = np.zeros((n, 6))
    imu[:, 2] = -9.81
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"imu": imu, "ts": t[None, :], "gt": np.zeros((n, 3))})
    return buf.getvalue()


def _write(tmp: Path, name: str, data: bytes) -> Path:
    path = tmp / name
    path.write_bytes(data)
    return path


@FUZZ
@given(m=mutations())
def test_fuzz_relations(tmp_path_factory: object, m: tuple[int, int]) -> None:
    tmp = tmp_path_factory.mktemp("rel")  # type: ignore[attr-defined]
    path = _write(tmp, "log.relations", mutate(relations_text(), *m))
    try:
        rel = read_relations(path)
    except FreewalkError:
        return
    assert all_finite(rel.t1_s, rel.t2_s, rel.motion)


@FUZZ
@given(m=mutations(text=False))
def test_fuzz_pyshoe_mat(tmp_path_factory: object, m: tuple[int, int]) -> None:
    tmp = tmp_path_factory.mktemp("mat")  # type: ignore[attr-defined]
    path = _write(tmp, "walk.mat", mutate(pyshoe_bytes(), *m, text=False))
    try:
        log = read_pyshoe(path)
    except FreewalkError:
        return
    s = log.imu
    assert all_finite(s.t_s, s.accel_m_s2, s.gyro_rad_s)
