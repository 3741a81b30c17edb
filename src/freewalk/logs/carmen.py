"""CARMEN laser logs (FLASER, ROBOTLASER1, PARAM), plain or gzipped; and a FLASER writer.

Lines read (everything else, e.g. ODOM, NEFF, RLASER, comments, is skipped):

    PARAM robot_frontlaser_offset <m> ...     the laser's forward offset on the robot
    PARAM robot_front_laser_max <m> ...       the maximum range (default 50 m)
    FLASER n r_1 .. r_n x y theta odom_x odom_y odom_theta ipc_t host logger_t
    ROBOTLASER1 type start_angle fov res max_range accuracy remission_mode
                n r_1 .. r_n m rem_1 .. rem_m laser_x laser_y laser_theta
                robot_x robot_y robot_theta tv rv fwd_safety side_safety turn_axis
                ipc_t host logger_t

FLASER beams are spread evenly over 180 degrees, right to left (counter-clockwise,
REP 103): angle_min = -90 deg; the step is 180/(n-1) deg for an odd n (181, 361
beams include both ends) and 180/n deg for an even n (180, 360 beams; the SICK's
last beam is dropped).  On the five logs here both conventions fit the corrected
poses equally well (median residual of consecutive scans within 1 mm), so this is a
convention, not a measurement.  Readings at or above the maximum range mean no
return and become +inf;
readings <= 0 become nan (invalid); nan and +-inf written in the file are kept.

The ``x y theta`` of a corrected log are the robot poses corrected by a SLAM system.
They become ``LaserLog.ground_truth`` as T_world_laser = T_world_robot * (offset, 0, 0):
for evaluation only, never an input.  Timestamps are the logger's; when they are not
strictly increasing (some logs print them with 6 digits, or wrap), evenly spaced times
over the log's span replace them and ``meta["timestamps"]`` says so.
"""

from __future__ import annotations

import gzip
import io
import math
import zlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.errors import FormatError, InputError
from freewalk.geometry.se2 import se2_compose
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.logs.atomic import write_text_atomic
from freewalk.logs.sources import LaserLog
from freewalk.logsetup import get_logger

log = get_logger(__name__)

DEFAULT_MAX_RANGE_M = 50.0
MAX_TIME_S = 1e11  # about the year 5138: a larger stamp is a corrupt field
MAX_POSE = 1e6  # m (and rad): a corrected pose beyond 1000 km is a corrupt field


def _lines(path: Path) -> Iterator[tuple[int, str]]:
    """Numbered lines of a plain or gzipped text file, with read errors as InputError."""
    opener = gzip.open if path.name.endswith(".gz") else open
    try:
        with opener(path, "rb") as raw:
            text = io.TextIOWrapper(raw, encoding="utf-8", errors="replace")
            yield from enumerate(text, start=1)
    except (OSError, EOFError, zlib.error) as exc:  # gzip.BadGzipFile is an OSError
        raise FormatError(
            f"cannot read the log: {exc} (truncated or not a CARMEN log?)", path=path
        ) from exc


def _floats(tokens: list[str], path: Path, line: int, what: str) -> list[float]:
    try:
        return [float(t) for t in tokens]
    except ValueError as exc:
        raise FormatError(f"{what}: not a number ({exc})", path=path, line=line) from exc


def _finite(tokens: list[str], path: Path, line: int, what: str) -> list[float]:
    """Numbers that must be finite (angles, offsets, limits): nan or inf is an error."""
    vals = _floats(tokens, path, line, what)
    if not all(math.isfinite(v) for v in vals):
        raise FormatError(f"{what}: non-finite value in {tokens}", path=path, line=line)
    return vals


def _count(token: str, path: Path, line: int, what: str) -> int:
    try:
        n = int(token)
    except ValueError as exc:
        raise FormatError(
            f"{what}: the beam count {token!r} is not an integer", path=path, line=line
        ) from exc
    if n <= 0 or n > 100_000:
        raise FormatError(f"{what}: implausible beam count {n}", path=path, line=line)
    return n


def flaser_angles(n: int) -> tuple[float, float]:
    """(angle_min, angle_increment) of an n-beam FLASER scan over 180 degrees."""
    step = math.pi / (n - 1) if n % 2 == 1 else math.pi / n
    return -math.pi / 2.0, step


def _ranges(values: list[float], max_range_m: float) -> np.ndarray:
    r = np.asarray(values, dtype=float)
    with np.errstate(invalid="ignore"):
        r[np.isfinite(r) & (r <= 0.0)] = np.nan
        r[np.isfinite(r) & (r >= max_range_m)] = np.inf
    return r


def _parse_flaser(
    tok: list[str], path: Path, line: int, max_range_m: float
) -> tuple[LaserScan, list[float]]:
    if len(tok) < 2:
        raise FormatError("FLASER line without a beam count", path=path, line=line)
    n = _count(tok[1], path, line, "FLASER")
    if n < 2:
        raise FormatError(
            f"FLASER scan of {n} beam: at least 2 are needed to span 180 degrees",
            path=path,
            line=line,
        )
    if len(tok) != 2 + n + 6 + 3:
        raise FormatError(
            f"FLASER says {n} beams but the line has {len(tok) - 2} fields "
            f"after the count (expected {n} ranges + 6 pose values + "
            f"ipc_timestamp host logger_timestamp = {n + 9})",
            path=path,
            line=line,
        )
    vals = _floats(tok[2 : 2 + n + 6], path, line, "FLASER")
    t = _timestamp(tok[2 + n + 6 :], path, line)
    a0, da = flaser_angles(n)
    scan = LaserScan(
        t_s=t,
        angle_min_rad=a0,
        angle_increment_rad=da,
        ranges_m=_ranges(vals[:n], max_range_m),
        range_min_m=0.0,
        range_max_m=max_range_m,
        scan_time_s=0.0,
        frame_id="laser",
    )
    return scan, vals[n : n + 3]


def _parse_robotlaser(tok: list[str], path: Path, line: int) -> tuple[LaserScan, list[float]]:
    if len(tok) < 9:
        raise FormatError("ROBOTLASER1 line too short", path=path, line=line)
    head = _finite(tok[2:8], path, line, "ROBOTLASER1 header")
    start, _fov, res, max_range = head[0], head[1], head[2], head[3]
    n = _count(tok[8], path, line, "ROBOTLASER1")
    if not (0.0 < abs(res) and abs(res) * n <= 2.0 * math.pi + 1e-6 and abs(start) <= 2 * math.pi):
        raise FormatError(
            f"ROBOTLASER1: angle step {res:g} rad x {n} beams from {start:g} rad is not a "
            "scan of at most one turn",
            path=path,
            line=line,
        )
    if len(tok) < 9 + n + 1:
        raise FormatError(
            f"ROBOTLASER1 says {n} beams but the line is shorter", path=path, line=line
        )
    ranges = _floats(tok[9 : 9 + n], path, line, "ROBOTLASER1")
    m = _count(tok[9 + n], path, line, "ROBOTLASER1 remissions") if tok[9 + n] != "0" else 0
    rest = tok[10 + n + m :]
    if len(rest) < 12 + 1:
        raise FormatError(
            "ROBOTLASER1 line ends before its poses and timestamps", path=path, line=line
        )
    poses = _floats(rest[:6], path, line, "ROBOTLASER1")
    t = _timestamp(rest[11:], path, line)
    max_r = max_range if max_range > 0 else DEFAULT_MAX_RANGE_M
    scan = LaserScan(
        t_s=t,
        angle_min_rad=start,
        angle_increment_rad=res,
        ranges_m=_ranges(ranges, max_r),
        range_min_m=0.0,
        range_max_m=max_r,
        scan_time_s=0.0,
        frame_id="laser",
    )
    # the laser's own pose is logged: no offset needs to be applied (flagged by None z)
    return scan, [*poses[:3], math.nan]


def _timestamp(tail: list[str], path: Path, line: int) -> float:
    """The logger timestamp (last field) or, failing that, the ipc timestamp (first)."""
    for tok in tail[-1:] + tail[:1]:
        try:
            v = float(tok)
        except ValueError:
            continue
        if math.isfinite(v) and abs(v) < MAX_TIME_S:
            return v
    raise FormatError(
        "no numeric timestamp (finite, below 1e11 s) at the end of the line", path=path, line=line
    )


def read_carmen(path: str | Path, topic: str | None = None) -> LaserLog:
    """Read the laser scans and corrected poses of a CARMEN log (``topic`` is ignored)."""
    p = Path(path)
    if not p.is_file():
        raise InputError("no such file", path=p)
    offset_m = 0.0
    max_range_m = DEFAULT_MAX_RANGE_M
    scans: list[LaserScan] = []
    poses: list[list[float]] = []
    pose_lines: list[int] = []
    for lineno, text in _lines(p):
        tok = text.split()
        if not tok:
            continue
        kind = tok[0]
        if kind == "PARAM" and len(tok) >= 3:
            if tok[1] == "robot_frontlaser_offset":
                offset_m = _finite(tok[2:3], p, lineno, "PARAM robot_frontlaser_offset")[0]
            elif tok[1] == "robot_front_laser_max":
                max_range_m = _finite(tok[2:3], p, lineno, "PARAM robot_front_laser_max")[0]
                if max_range_m <= 0:
                    raise FormatError(
                        f"PARAM robot_front_laser_max {max_range_m:g} is not positive",
                        path=p,
                        line=lineno,
                    )
        elif kind == "FLASER":
            scan, pose = _parse_flaser(tok, p, lineno, max_range_m)
            scans.append(scan)
            poses.append(pose)
            pose_lines.append(lineno)
        elif kind == "ROBOTLASER1":
            scan, pose = _parse_robotlaser(tok, p, lineno)
            scans.append(scan)
            poses.append(pose)
            pose_lines.append(lineno)
    if not scans:
        raise FormatError("no FLASER or ROBOTLASER1 lines: not a CARMEN laser log", path=p)
    t_s, note = _monotonic_times(np.array([s.t_s for s in scans]))
    if note:
        log.warning("%s: %s", p, note)
        scans = [_with_time(s, float(t)) for s, t in zip(scans, t_s, strict=True)]
    gt, gt_note = _ground_truth(t_s, poses, offset_m, p, pose_lines)
    meta: dict[str, object] = {
        "format": "carmen",
        "laser_offset_m": offset_m,
        "max_range_m": max_range_m,
        "n_scans": len(scans),
        "timestamps": note or "logger",
        "ground_truth": gt_note,
    }
    return LaserLog(scans=scans, source=str(p), ground_truth=gt, meta=meta)


def _with_time(s: LaserScan, t: float) -> LaserScan:
    return LaserScan(
        t_s=t,
        angle_min_rad=s.angle_min_rad,
        angle_increment_rad=s.angle_increment_rad,
        ranges_m=s.ranges_m,
        range_min_m=s.range_min_m,
        range_max_m=s.range_max_m,
        time_increment_s=s.time_increment_s,
        scan_time_s=s.scan_time_s,
        frame_id=s.frame_id,
    )


def _monotonic_times(t: np.ndarray) -> tuple[np.ndarray, str]:
    """The times if strictly increasing, else evenly spaced ones over the span (and a note)."""
    if len(t) < 2 or np.all(np.diff(t) > 0):
        return t, ""
    span = float(t[-1] - t[0])
    dt = span / (len(t) - 1) if span > 0 else 1.0
    out = t[0] + dt * np.arange(len(t))
    if not np.all(np.diff(out) > 0):  # a step too small for the stamps' magnitude
        dt = 1.0
        out = t[0] + dt * np.arange(len(t))
    return out, (
        f"synthesized: the log's timestamps are not strictly increasing; evenly spaced "
        f"every {dt:.6g} s from the first"
    )


def _ground_truth(
    t_s: np.ndarray, poses: list[list[float]], offset_m: float, path: Path, lines: list[int]
) -> tuple[Trajectory2D | None, str]:
    """The corrected poses as T_world_laser, or None (and why) when any is not finite."""
    bad = [
        i
        for i, pose in enumerate(poses)
        if not all(math.isfinite(v) and abs(v) <= MAX_POSE for v in pose[:3])
    ]
    if bad:
        why = (
            f"none: {len(bad)} of {len(poses)} corrected poses are not finite "
            f"(or beyond {MAX_POSE:g} m) "
            f"(first at {path}:{lines[bad[0]]})"
        )
        log.warning("%s: %s; the log has no ground truth", path, why)
        return None, why
    out = np.empty((len(poses), 3))
    for i, pose in enumerate(poses):
        T_world_robot = np.asarray(pose[:3], dtype=float)
        is_laser_pose = len(pose) == 4  # ROBOTLASER1 logs the laser pose itself
        out[i] = (
            T_world_robot
            if is_laser_pose
            else se2_compose(T_world_robot, np.array([offset_m, 0.0, 0.0]))
        )
    return Trajectory2D(
        t_s=np.asarray(t_s, dtype=float),
        poses=out,
        frame="world",
        child_frame="laser",
        meta={"source": "corrected poses"},
    ), "corrected poses"


def write_carmen(
    path: str | Path,
    scans: list[LaserScan],
    T_world_laser: np.ndarray | None = None,
    host: str = "freewalk",
) -> None:
    """Write scans as FLASER lines (180-degree scans; no return -> the maximum range)."""
    poses = np.zeros((len(scans), 3)) if T_world_laser is None else np.asarray(T_world_laser)
    if poses.shape != (len(scans), 3):
        raise InputError(
            f"need one pose per scan, got {poses.shape} for {len(scans)} scans", path=path
        )
    max_r = max((s.range_max_m for s in scans), default=DEFAULT_MAX_RANGE_M)
    out = [
        "# message formats defined: PARAM FLASER",
        "PARAM robot_frontlaser_offset 0.0 nohost 0",
        f"PARAM robot_front_laser_max {max_r:.6g} nohost 0",
    ]
    for s, (x, y, th) in zip(scans, poses, strict=True):
        r = np.where(np.isposinf(s.ranges_m), max_r, s.ranges_m)
        r = np.where(np.isfinite(r), r, 0.0)
        rs = " ".join(f"{v:.6g}" for v in r)
        pose = f"{x:.9g} {y:.9g} {th:.9g}"
        out.append(f"FLASER {len(r)} {rs} {pose} {pose} {s.t_s:.6f} {host} {s.t_s:.6f}")
    write_text_atomic(Path(path), "\n".join(out) + "\n")
