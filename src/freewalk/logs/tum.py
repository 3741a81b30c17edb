"""TUM trajectory files: one pose per line, ``t x y z qx qy qz qw`` (evo, rgbd-benchmark).

Planar trajectories (Trajectory2D) are written with z = 0 and the yaw quaternion
q = [cos(yaw/2), 0, 0, sin(yaw/2)] (written x, y, z, w); reading one back takes the
yaw of the quaternion, so a roll or pitch in the file is dropped (``read_tum`` keeps
it).  Lines starting with ``#`` and blank lines are comments.  Every write is atomic.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.errors import FormatError, InputError
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.logs.atomic import write_text_atomic
from freewalk.logsetup import get_logger

log = get_logger(__name__)


def read_tum(path: str | Path) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(t_s (N,), positions_xyz (N, 3), quaternions_wxyz (N, 4)) of a TUM file."""
    p = Path(path)
    if not p.is_file():
        raise InputError("no such file", path=p)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(f"cannot read the trajectory: {exc}", path=p) from exc
    rows: list[list[float]] = []
    where: list[int] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        tok = s.replace(",", " ").split()
        if len(tok) != 8:
            raise FormatError(
                f"expected 8 values 't x y z qx qy qz qw', found {len(tok)}", path=p, line=lineno
            )
        try:
            vals = [float(v) for v in tok]
        except ValueError as exc:
            raise FormatError(f"not a number ({exc})", path=p, line=lineno) from exc
        if not all(np.isfinite(vals)):
            raise FormatError("non-finite value", path=p, line=lineno)
        with np.errstate(over="ignore"):
            norm = float(np.linalg.norm(vals[4:]))
        if abs(norm - 1.0) > 1e-3:
            raise FormatError(f"quaternion norm {norm:.6g} is not 1", path=p, line=lineno)
        rows.append(vals)
        where.append(lineno)
    if not rows:
        raise FormatError("no poses in the trajectory file", path=p)
    a = _increasing(np.asarray(rows, dtype=float), where, p)
    q_wxyz = a[:, [7, 4, 5, 6]] / np.linalg.norm(a[:, 4:], axis=1, keepdims=True)
    return a[:, 0], a[:, 1:4], q_wxyz


MAX_DROPPED_SHARE = 0.1  # more repeated or backward stamps than this: rejected, not repaired


def _increasing(a: FloatArray, lines: list[int], path: Path) -> FloatArray:
    """Rows whose stamp is later than every earlier one; drops counted in a warning.

    A repeated stamp keeps the first pose; a step back drops the poses until time passes
    the latest stamp again.  More than MAX_DROPPED_SHARE dropped: the file is rejected.
    """
    t = a[:, 0]
    prev_max = np.r_[-np.inf, np.maximum.accumulate(t)[:-1]]
    keep = t > prev_max
    dropped = int((~keep).sum())
    if dropped == 0:
        return a
    first = lines[int(np.flatnonzero(~keep)[0])]
    if dropped > MAX_DROPPED_SHARE * len(t):
        raise FormatError(
            f"{dropped} of {len(t)} poses have repeated or decreasing timestamps "
            "(first at this line)",
            path=path,
            line=first,
        )
    log.warning(
        "%s: dropped %d poses with repeated or decreasing timestamps (first at line %d)",
        path,
        dropped,
        first,
    )
    return a[keep]


def write_tum(
    path: str | Path,
    t_s: FloatArray,
    positions_xyz: FloatArray,
    quaternions_wxyz: FloatArray,
    header: str | None = None,
) -> Path:
    """Write poses (atomically); quaternions are [w, x, y, z] and written as qx qy qz qw."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    xyz = np.asarray(positions_xyz, dtype=float).reshape(-1, 3)
    q = np.asarray(quaternions_wxyz, dtype=float).reshape(-1, 4)
    if not (len(t) == len(xyz) == len(q)):
        raise InputError(
            f"{len(t)} times, {len(xyz)} positions and {len(q)} quaternions do not match", path=path
        )
    lines = [f"# {h}" for h in (header or "").splitlines() if h]
    lines.append("# timestamp x y z qx qy qz qw")
    for ti, (x, y, z), (w, qx, qy, qz) in zip(t, xyz, q, strict=True):
        lines.append(f"{ti:.9f} {x:.9f} {y:.9f} {z:.9f} {qx:.9f} {qy:.9f} {qz:.9f} {w:.9f}")
    return write_text_atomic(Path(path), "\n".join(lines) + "\n")


def write_tum_2d(path: str | Path, trajectory: Trajectory2D) -> Path:
    """Write a planar trajectory: z = 0 and the yaw quaternion."""
    P = trajectory.poses
    half = 0.5 * P[:, 2]
    q = np.column_stack([np.cos(half), np.zeros(len(P)), np.zeros(len(P)), np.sin(half)])
    xyz = np.column_stack([P[:, 0], P[:, 1], np.zeros(len(P))])
    header = f"frame {trajectory.frame} child_frame {trajectory.child_frame}"
    return write_tum(path, trajectory.t_s, xyz, q, header=header)


def read_tum_2d(
    path: str | Path, frame: str = "map", child_frame: str = "base_link"
) -> Trajectory2D:
    """Read a TUM file as a planar trajectory (x, y and the yaw of each quaternion)."""
    t, xyz, q = read_tum(path)
    w, x, y, z = q.T
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return Trajectory2D(
        t_s=t,
        poses=np.column_stack([xyz[:, 0], xyz[:, 1], yaw]),
        frame=frame,
        child_frame=child_frame,
        meta={"source": str(path)},
    )
