"""Shared parts of the IMU CSV readers: read a numeric table, clean its timeline.

``read_table`` reads a (possibly gzipped) CSV with one header line into columns
by name; a row with the wrong number of fields or a non-numeric field raises one
FormatError naming the file and line, except a truncated last line (a log cut
off mid-write), which is dropped and counted.  ``clean_series`` drops and counts
rows with NaN or out-of-range values (beyond 1e6 in the file's units), repeated and
non-monotonic timestamps, and counts gaps and
saturated values; the counts go into ``ImuLog.meta``.
"""

from __future__ import annotations

import gzip
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from freewalk.core.types import FloatArray
from freewalk.errors import FormatError, InputError


@dataclass
class Table:
    """Columns by header name (float arrays), the source line of each row, counts."""

    header: list[str]
    data: FloatArray  # (N, C)
    lines: NDArray[np.int64]  # 1-based file line of each row
    counts: dict[str, int] = field(default_factory=dict)

    def column(self, name: str) -> FloatArray:
        return np.asarray(self.data[:, self.header.index(name)], dtype=float)


def open_text(path: Path) -> list[str]:
    """All lines of a text file, gunzipped when its name ends in .gz."""
    try:
        if path.name.endswith(".gz"):
            with gzip.open(path, "rt", encoding="utf-8", errors="replace") as fh:
                return fh.read().splitlines()
        return path.read_text(encoding="utf-8", errors="replace").splitlines()
    except (OSError, EOFError, UnicodeDecodeError, zlib.error) as exc:
        raise InputError(f"cannot read ({exc}; truncated or corrupt?)", path=path) from exc


def read_table(path: Path) -> Table:
    """Parse a header line and numeric rows (empty lines are skipped)."""
    lines = open_text(path)
    if not lines:
        raise FormatError("empty file", path=path)
    header = [h.strip() for h in lines[0].split(",")]
    ncol = len(header)
    rows: list[list[float]] = []
    where: list[int] = []
    counts = {"truncated_last_line": 0}
    last = len(lines)
    for ln, text in enumerate(lines[1:], start=2):
        if not text.strip():
            continue
        fields = text.split(",")
        try:
            if len(fields) != ncol:
                raise ValueError(f"{len(fields)} fields, expected {ncol}")
            rows.append([float(f) if f.strip() else float("nan") for f in fields])
            where.append(ln)
        except ValueError as exc:
            if ln == last:  # a log cut off mid-line: drop it, count it
                counts["truncated_last_line"] = 1
                continue
            raise FormatError(f"bad row ({exc}): {text[:80]!r}", path=path, line=ln) from None
    if not rows:
        raise FormatError("no data rows after the header", path=path)
    return Table(header, np.array(rows, dtype=float), np.array(where, dtype=np.int64), counts)


MAX_ABS_VALUE = 1e6  # no IMU reads 1e6 g, deg/s, rad/s or gauss: a corrupt field
MAX_TIME_S = 1e11  # about the year 5138


def clean_timeline(t_s: FloatArray, values: FloatArray) -> tuple[NDArray[np.bool_], dict[str, int]]:
    """Rows to keep, and counts: NaN rows, out-of-range rows, repeated and non-monotonic stamps.

    A row is kept when all its values and its time are finite and its time is
    strictly later than the last kept row's (so a repeated timestamp keeps the
    first row and a step back in time drops the rows until time passes it again).
    """
    n = t_s.shape[0]
    nan = ~(np.isfinite(t_s) & np.all(np.isfinite(values), axis=1))
    with np.errstate(invalid="ignore"):
        wild = ~nan & ((np.abs(t_s) > MAX_TIME_S) | np.any(np.abs(values) > MAX_ABS_VALUE, axis=1))
    finite = ~nan & ~wild
    tf = np.where(finite, t_s, -np.inf)
    prev_max = np.r_[-np.inf, np.maximum.accumulate(tf)[:-1]]
    repeat = finite & (tf == prev_max)
    back = finite & (tf < prev_max)
    keep = finite & ~repeat & ~back
    return keep, {
        "rows": int(n),
        "nan_rows": int(nan.sum()),
        "out_of_range_rows": int(wild.sum()),
        "repeated_timestamps": int(repeat.sum()),
        "non_monotonic": int(back.sum()),
    }


MAX_DROPPED_SHARE = 0.1  # more bad rows than this: the file is rejected, not repaired


def checked_timeline(
    table: Table, t_s: FloatArray, values: FloatArray, path: Path
) -> tuple[NDArray[np.bool_], dict[str, int], float]:
    """clean_timeline, then reject a file with too many bad rows; also counts gaps.

    Returns (rows to keep, counts, the longest time step in s of the kept rows).
    """
    keep, counts = clean_timeline(t_s, values)
    dropped = int((~keep).sum())
    if dropped > MAX_DROPPED_SHARE * len(t_s):
        first = int(table.lines[int(np.flatnonzero(~keep)[0])])
        raise FormatError(
            f"{dropped} of {len(t_s)} rows have NaN, out-of-range or flagged-invalid values, "
            "or repeated or backward timestamps (first at this line)",
            path=path,
            line=first,
        )
    if int(keep.sum()) < 2:
        raise FormatError(
            f"{int(keep.sum())} usable IMU sample(s): at least 2 are needed", path=path
        )
    gaps, longest = count_gaps(t_s[keep])
    counts.update(truncated_last_line=table.counts["truncated_last_line"], gaps=gaps)
    return keep, counts, longest


def count_gaps(t_s: FloatArray, factor: float = 5.0) -> tuple[int, float]:
    """Gaps longer than ``factor`` median steps, and the longest step (s)."""
    if t_s.shape[0] < 3:
        return 0, 0.0
    dt = np.diff(t_s)
    return int(np.sum(dt > factor * np.median(dt))), float(dt.max())


def count_saturated(values: FloatArray, limit: float) -> int:
    """Samples with any component at (within 0.5% of) the sensor's full-scale ``limit``."""
    return int(np.sum(np.any(np.abs(values) >= 0.995 * limit, axis=1)))


def require_columns(header: list[str], names: list[str], path: Path) -> None:
    """One FormatError listing every missing column."""
    missing = [c for c in names if c not in header]
    if missing:
        raise FormatError(f"missing column(s) {', '.join(missing)}", path=path, line=1)


RATE_BLOCK = 100  # samples per block when looking for a change of sample rate
RATE_TOLERANCE = 0.2  # a block whose median step differs by more than this share is a change


def check_rate(
    t_s: FloatArray, lines: NDArray[np.int64] | None, path: Path, unit: str = "line"
) -> None:
    """One FormatError when the sample rate changes part-way through the file.

    The median time step of each block of ``RATE_BLOCK`` samples is compared with
    the whole file's median; a block off by more than ``RATE_TOLERANCE`` means the
    device was switched to another rate mid-recording.  Every estimator's noise
    model and window is set per rate, so such a file is refused (split it) rather
    than tracked with the wrong settings.  Isolated gaps do not move a block's median.
    """
    if t_s.shape[0] < 2 * RATE_BLOCK:
        return
    dt = np.diff(t_s)
    ref = float(np.median(dt))
    nb = dt.shape[0] // RATE_BLOCK
    med = np.median(dt[: nb * RATE_BLOCK].reshape(nb, RATE_BLOCK), axis=1)
    off = np.flatnonzero(np.abs(med - ref) > RATE_TOLERANCE * ref)
    if off.size:
        b = int(off[0])
        where = b * RATE_BLOCK
        at = f" near sample {where}" if lines is None else ""
        raise FormatError(
            f"the sample rate changes from {1 / ref:.1f} Hz to {1 / med[b]:.1f} Hz{at}"
            f"{' (this ' + unit + ')' if lines is not None else ''}; "
            "split the recording where the rate changes",
            path=path,
            line=None if lines is None else int(lines[where]),
        )
