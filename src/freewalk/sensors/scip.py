"""SCIP 2.0, the Hokuyo URG/UTM command protocol: a pure codec (no I/O).

Framing (Hokuyo's urg_library ``urg_sensor.c``; shared/reference/protocols.md section 4.1):
a command is an ASCII line ending in LF; the reply echoes the command line, then a status
line (2 chars + checksum), then data lines, then an empty line, so a reply block ends in
``\\n\\n``.  Every status and data line ends in a checksum char
``chr((sum(payload) & 0x3F) + 0x30)``; a data line carries at most 64 payload chars.

Values are 6 bits per char, ``v = (v << 6) | (ord(c) - 0x30)``: 2 chars (12 bits, GS/MS),
3 chars (18 bits, GD/MD ranges in mm), 4 chars (24 bits, the millisecond timestamp, which
wraps every 2**24 ms = 4.66 h).  ``MD`` + start(4) + end(4) + cluster(2) + interval(1) +
count(2) streams scans: the first reply is echo + ``00``, then each scan is echo + ``99`` +
the 4-char timestamp + the data lines.

Range values below DMIN are error codes (the UTM-30LX reports no-return and too-weak echoes
this way).  Our mapping to REP 117 is a choice, documented here and used by the emulator:
code < DMIN -> nan (invalid), DMIN <= v < 100 mm (below the 0.1 m spec) -> -inf (too close),
v > 30000 mm (beyond the 30 m spec, up to DMAX = 60 m) -> +inf (no return).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from freewalk.errors import ProtocolError

LINE_PAYLOAD = 64  # chars per data line before the checksum char
TIMESTAMP_WRAP = 1 << 24  # ms


def checksum(payload: bytes) -> int:
    """The SCIP checksum char of a line's payload (checked: b"00" -> 'P', b"99" -> 'b')."""
    return (sum(payload) & 0x3F) + 0x30


def with_checksum(payload: bytes) -> bytes:
    return payload + bytes([checksum(payload)])


def line_ok(line: bytes, param: bool = False) -> bool:
    """A status/data line whose last char is the checksum of the rest.

    Parameter lines (``param``) like ``DMIN:23;7`` carry a ';' before the sum that is not
    summed; in data lines ';' is an ordinary 6-bit char.
    """
    if len(line) < 2:
        return False
    body = line[:-1]
    if param and body.endswith(b";"):
        body = body[:-1]
    return checksum(body) == line[-1]


def decode(chars: bytes) -> int:
    """A SCIP n-char value."""
    v = 0
    for c in chars:
        v = (v << 6) | (c - 0x30)
    return v


def encode(value: int, n_chars: int) -> bytes:
    """A non-negative value in n chars (6 bits each, most significant first)."""
    if not 0 <= value < 1 << (6 * n_chars):
        raise ValueError(f"{value} does not fit in {n_chars} SCIP chars")
    return bytes(((value >> (6 * (n_chars - 1 - i))) & 0x3F) + 0x30 for i in range(n_chars))


def decode_array(data: bytes, n_chars: int) -> NDArray[np.int64]:
    """Concatenated n-char values (checksums already removed), vectorised."""
    if len(data) % n_chars:
        raise ProtocolError(f"scan data of {len(data)} chars is not a multiple of {n_chars}")
    a = (np.frombuffer(data, dtype=np.uint8).astype(np.int64) - 0x30).reshape(-1, n_chars)
    v = np.zeros(a.shape[0], dtype=np.int64)
    for k in range(n_chars):
        v = (v << 6) | a[:, k]
    return v


def encode_array(values: NDArray[np.int64], n_chars: int) -> bytes:
    """The inverse of decode_array, split into checksummed 64-char lines (each + LF)."""
    v = np.asarray(values, dtype=np.int64)
    shifts = 6 * np.arange(n_chars - 1, -1, -1)
    chars = (((v[:, None] >> shifts) & 0x3F) + 0x30).astype(np.uint8).tobytes()
    out = bytearray()
    for i in range(0, len(chars), LINE_PAYLOAD):
        out += with_checksum(chars[i : i + LINE_PAYLOAD]) + b"\n"
    return bytes(out)


# --------------------------------------------------------------------------- commands


def md_command(
    start: int = 0, end: int = 1080, cluster: int = 1, interval: int = 0, count: int = 0
) -> bytes:
    """``MD`` continuous 3-char distance streaming (count 0 = until QT)."""
    return b"MD%04d%04d%02d%01d%02d\n" % (start, end, cluster, interval, count)


@dataclass(frozen=True)
class Reply:
    """One reply block: the echoed command, the status (2 chars), and the payload lines."""

    echo: bytes
    status: bytes
    lines: list[bytes]


def parse_block(block: bytes) -> Reply:
    """A reply block (without its closing empty line); checks every line's checksum."""
    parts = block.split(b"\n")
    if len(parts) < 2:
        raise ProtocolError(f"reply without a status line: {block[:40]!r}")
    echo, status = parts[0], parts[1]
    # SCIP 2.0 status lines carry a checksum; some firmware sends 2 bare chars
    if len(status) == 3 and not line_ok(status):
        raise ProtocolError(f"status line checksum error in reply to {echo[:16]!r}")
    if len(status) < 2:
        raise ProtocolError(f"short status line {status!r} in reply to {echo[:16]!r}")
    return Reply(echo=echo, status=status[:2], lines=parts[2:])


def data_payload(lines: list[bytes]) -> bytes:
    """The data lines' payloads concatenated, after checking each checksum."""
    for i, line in enumerate(lines):
        if not line_ok(line):
            raise ProtocolError(f"checksum error in data line {i + 1}")
    return b"".join(line[:-1] for line in lines)


def parse_params(lines: list[bytes]) -> dict[str, str]:
    """``NAME:value;sum`` lines of a PP / VV / II reply -> {NAME: value}."""
    out: dict[str, str] = {}
    for line in lines:
        if not line:
            continue
        if not line_ok(line, param=True):
            raise ProtocolError(f"checksum error in parameter line {line!r}")
        name, _, value = line[:-1].rstrip(b";").partition(b":")
        out[name.decode("ascii", "replace")] = value.decode("ascii", "replace")
    return out


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class ScanGeometry:
    """The PP parameters that turn steps into angles and codes into ranges (UTM-30LX)."""

    dmin_mm: int = 23
    dmax_mm: int = 60000
    ares: int = 1440  # steps per turn
    amin: int = 0
    amax: int = 1080
    afrt: int = 540  # the step straight ahead
    scan_rpm: int = 2400  # 40 Hz
    spec_min_mm: int = 100  # UTM-30LX datasheet: 0.1-30 m
    spec_max_mm: int = 30000

    @staticmethod
    def from_pp(p: dict[str, str]) -> ScanGeometry:
        """The geometry of a PP reply; ProtocolError when a value is missing or impossible."""
        try:
            g = ScanGeometry(
                dmin_mm=int(p["DMIN"]),
                dmax_mm=int(p["DMAX"]),
                ares=int(p["ARES"]),
                amin=int(p["AMIN"]),
                amax=int(p["AMAX"]),
                afrt=int(p["AFRT"]),
                scan_rpm=int(p["SCAN"]),
            )
        except (KeyError, ValueError) as exc:
            raise ProtocolError(f"PP reply lacks or garbles {exc}: {p}") from exc
        g.check()
        return g

    def check(self) -> None:
        """Reject a geometry no scanner has (ARES or SCAN 0 would divide by zero later)."""
        problems = []
        if not 0 < self.ares <= 1 << 24:
            problems.append(f"ARES {self.ares} (steps per turn) is not positive")
        if not 0 < self.scan_rpm <= 1 << 24:
            problems.append(f"SCAN {self.scan_rpm} (rpm) is not positive")
        if not 0 <= self.dmin_mm < self.dmax_mm:
            problems.append(f"DMIN {self.dmin_mm} mm / DMAX {self.dmax_mm} mm are not a range")
        if not 0 <= self.amin <= self.afrt <= self.amax < max(self.ares, 1):
            problems.append(
                f"AMIN {self.amin} <= AFRT {self.afrt} <= AMAX {self.amax} < ARES {self.ares} "
                "does not hold"
            )
        if problems:
            raise ProtocolError("PP reply: " + "; ".join(problems))

    def step_angle_rad(self, step: float) -> float:
        """Step i is at (i - AFRT) * 2 pi / ARES, counter-clockwise (REP 103)."""
        return (step - self.afrt) * 2.0 * math.pi / self.ares

    @property
    def scan_time_s(self) -> float:
        return 60.0 / self.scan_rpm

    @property
    def time_increment_s(self) -> float:
        return self.scan_time_s / self.ares

    def ranges_m(self, codes: NDArray[np.int64]) -> NDArray[np.float64]:
        """Device values (mm or error codes) -> metres with REP 117 specials (module doc)."""
        r = codes.astype(np.float64) / 1000.0
        r[codes > self.spec_max_mm] = np.inf
        r[(codes >= self.dmin_mm) & (codes < self.spec_min_mm)] = -np.inf
        r[codes < self.dmin_mm] = np.nan
        return r

    def codes(self, ranges_m: NDArray[np.float64]) -> NDArray[np.int64]:
        """The inverse of ranges_m (the emulator): nan -> 0, -inf -> DMIN, +inf -> DMAX."""
        r = np.asarray(ranges_m, dtype=np.float64)
        mm = np.round(np.where(np.isfinite(r), r, 0.0) * 1000.0)
        mm = np.clip(mm, self.spec_min_mm, self.spec_max_mm)
        mm = np.where(r == np.inf, self.dmax_mm, mm)
        mm = np.where(r == -np.inf, self.dmin_mm, mm)
        return np.where(np.isnan(r), 0, mm).astype(np.int64)


class TimestampUnwrapper:
    """The 24-bit millisecond counter made monotonic: count the wraps (every 4.66 h)."""

    def __init__(self) -> None:
        self.last: int | None = None
        self.wraps = 0

    def __call__(self, raw_ms: int) -> int:
        if self.last is not None and raw_ms < self.last - TIMESTAMP_WRAP // 2:
            self.wraps += 1
        self.last = raw_ms
        return raw_ms + self.wraps * TIMESTAMP_WRAP
