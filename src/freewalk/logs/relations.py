"""Relations files of the Freiburg SLAM benchmark (Kümmerle et al. 2009).

One line per relation, ``t1 t2 x y z roll pitch yaw``: the true motion of the robot
(``base_link``) from its pose at stamp ``t1`` to its pose at stamp ``t2``, expressed
in the frame at ``t1`` (metres, radians).  The benchmark is planar: z, roll and pitch
are read and must be finite, and only x, y, yaw are kept.  Lines starting with ``#``
and blank lines are comments.  A malformed line raises one FormatError naming the
file and line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.errors import FormatError, InputError


@dataclass(frozen=True, eq=False)
class Relations:
    """Relations: stamps t1_s, t2_s (N,) and the true motions T_base1_base2 (N, 3)."""

    t1_s: FloatArray
    t2_s: FloatArray
    motion: FloatArray
    source: str = ""

    def __len__(self) -> int:
        return int(self.t1_s.shape[0])


def _parse(line: str, path: Path, lineno: int) -> list[float]:
    tok = line.replace(",", " ").split()
    if len(tok) != 8:
        raise FormatError(
            f"expected 8 values 't1 t2 x y z roll pitch yaw', found {len(tok)}",
            path=path,
            line=lineno,
        )
    try:
        vals = [float(v) for v in tok]
    except ValueError as exc:
        raise FormatError(f"not a number ({exc})", path=path, line=lineno) from None
    if not all(math.isfinite(v) for v in vals):
        raise FormatError("non-finite value", path=path, line=lineno)
    return vals


def read_relations(path: str | Path) -> Relations:
    """Read a ``.relations`` file; FormatError on a bad line, InputError if missing/empty."""
    p = Path(path)
    if not p.is_file():
        raise InputError("no such relations file", path=p)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(f"cannot read the relations: {exc}", path=p) from None
    rows = [
        _parse(s, p, n)
        for n, line in enumerate(text.splitlines(), start=1)
        if (s := line.strip()) and not s.startswith("#")
    ]
    if not rows:
        raise FormatError("no relations in the file", path=p)
    a = np.asarray(rows, dtype=float)
    return Relations(t1_s=a[:, 0], t2_s=a[:, 1], motion=a[:, [2, 3, 7]], source=str(p))
