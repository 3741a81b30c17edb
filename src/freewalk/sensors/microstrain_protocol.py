"""The MicroStrain 3DM-GX3-25 single-byte protocol: a pure codec (no I/O).

Framing (MicroStrain's ``i3dmgx3_Cmd`` table, ros-drivers/microstrain_3dmgx2_imu, cgsn-parsers;
shared/reference/protocols.md 4.1): the host sends a command byte (+ confirmation bytes); the
reply echoes the command byte, then big-endian IEEE-754 float32 fields, a big-endian uint32
timer (62,500 ticks/s on the GX3, wrapping every 2**32 ticks = 19.1 h), and a big-endian uint16
checksum = the 16-bit sum of all preceding reply bytes.

Data packets used here: 0xCB accel (g) + angular rate (rad/s) + mag (gauss), 43 bytes; 0xCC the
same + the orientation matrix M, 79 bytes.  M maps earth (NED) vectors into the sensor (FRD)
frame, v_s = M v_e, so R_ned_frd = M^T (at rest M [0, 0, -1] = a / g, which the tests check
against the accelerometer).  The accelerometer reports specific force: about -1 g on z (down)
when level and still.

Conversion where the data enters (docs/conventions.md): body FRD -> FLU is (x, -y, -z); g -> m/s^2
(9.80665); gauss -> tesla (1e-4); R_enu_flu = C R_ned_frd diag(1, -1, -1) (freewalk.geometry
.frames), then the quaternion [w, x, y, z] of the sensor in ENU.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from freewalk.core.messages import ImuSample
from freewalk.errors import ProtocolError
from freewalk.geometry.frames import R_enu_flu_from_ned_frd, frd_to_flu
from freewalk.geometry.quaternion import q_from_matrix

TICKS_PER_S = 62_500
TIMER_WRAP = 1 << 32
G = 9.80665  # m/s^2 per g
GAUSS_T = 1e-4  # tesla per gauss

ACCEL_RATE_MAG = 0xCB
ACCEL_RATE_MAG_ORIENT = 0xCC
CONTINUOUS = 0xC4
STOP = 0xFA
GYRO_BIAS = 0xCD
SAMPLING = 0xDB
DEVICE_ID = 0xEA
FIRMWARE = 0xE9

# reply lengths in bytes, by command byte
REPLY_LEN = {
    0xC2: 31,
    0xC8: 67,
    ACCEL_RATE_MAG: 43,
    ACCEL_RATE_MAG_ORIENT: 79,
    0xCE: 19,
    0xCF: 31,
    CONTINUOUS: 8,
    GYRO_BIAS: 19,
    SAMPLING: 19,
    DEVICE_ID: 20,
    FIRMWARE: 7,
}
DATA_FORMATS = {ACCEL_RATE_MAG: ">B9fIH", ACCEL_RATE_MAG_ORIENT: ">B18fIH"}


def checksum16(data: bytes) -> int:
    """The 16-bit sum of the bytes."""
    return sum(data) & 0xFFFF


def seal(body: bytes) -> bytes:
    """A reply: body + its big-endian checksum (used by the emulator and the tests)."""
    return body + struct.pack(">H", checksum16(body))


def valid(packet: bytes) -> bool:
    return len(packet) >= 3 and struct.unpack(">H", packet[-2:])[0] == checksum16(packet[:-2])


# --------------------------------------------------------------------------- commands


def cmd_stop() -> bytes:
    return bytes([STOP, 0x75, 0xB4])


def cmd_continuous(data_cmd: int) -> bytes:
    return bytes([CONTINUOUS, 0xC1, 0x29, data_cmd])


def cmd_gyro_bias(duration_ms: int) -> bytes:
    return bytes([GYRO_BIAS, 0xC1, 0x29]) + struct.pack(">H", duration_ms)


def cmd_device_id(selector: int = 2) -> bytes:
    """0xEA: 0 = serial, 1 = model number, 2 = model name, 3 = options."""
    return bytes([DEVICE_ID, selector])


def cmd_sampling(
    decimation: int,
    orientation: bool = False,
    coning_sculling: bool = True,
    filter_window: int = 15,
    mag_window: int = 17,
    write: bool = True,
) -> bytes:
    """0xDB sampling settings: rate = 1000 / decimation Hz (flags: bit0 orientation, bit1
    coning and sculling); the 10 trailing bytes are left zero."""
    flags = (1 if orientation else 0) | (2 if coning_sculling else 0)
    return (
        bytes([SAMPLING, 0xA8, 0xB9, 1 if write else 0])
        + struct.pack(">HHBB", decimation, flags, filter_window, mag_window)
        + bytes(10)
    )


@dataclass(frozen=True)
class SamplingSettings:
    """The 0xDB reply: decimation (rate = 1000 / decimation Hz), flags, filter windows."""

    decimation: int
    flags: int
    filter_window: int
    mag_window: int

    @property
    def rate_hz(self) -> float:
        return 1000.0 / self.decimation


def parse_sampling(reply: bytes) -> SamplingSettings:
    _check(reply, SAMPLING)
    dec, flags, win, mag = struct.unpack(">HHBB", reply[1:7])
    if dec == 0:
        raise ProtocolError("sampling settings reply with decimation 0")
    return SamplingSettings(dec, flags, win, mag)


def parse_device_id(reply: bytes) -> str:
    _check(reply, DEVICE_ID)
    return reply[2:18].decode("ascii", errors="replace").strip(" \x00")


def parse_gyro_bias(reply: bytes) -> NDArray[np.float64]:
    """The captured gyro bias (rad/s, sensor FRD)."""
    _check(reply, GYRO_BIAS)
    return np.array(struct.unpack(">3f", reply[1:13]), dtype=float)


def _check(reply: bytes, cmd: int) -> None:
    if len(reply) != REPLY_LEN[cmd] or reply[0] != cmd:
        raise ProtocolError(
            f"expected a {REPLY_LEN[cmd]}-byte 0x{cmd:02X} reply, got "
            f"{len(reply)} bytes starting {reply[:4].hex()}"
        )
    if not valid(reply):
        raise ProtocolError(f"checksum error in the 0x{cmd:02X} reply")


# --------------------------------------------------------------------------- data packets


@dataclass(frozen=True, eq=False)
class RawPacket:
    """A data packet as the device sends it: FRD axes, g, rad/s, gauss, M (earth -> sensor)."""

    cmd: int
    accel_g: NDArray[np.float64]
    gyro_rad_s: NDArray[np.float64]
    mag_gauss: NDArray[np.float64]
    timer_ticks: int
    M: NDArray[np.float64] | None = None


def pack_packet(p: RawPacket) -> bytes:
    """RawPacket -> bytes (the emulator's side)."""
    fields = [*p.accel_g, *p.gyro_rad_s, *p.mag_gauss]
    if p.cmd == ACCEL_RATE_MAG_ORIENT:
        assert p.M is not None
        fields += list(np.asarray(p.M, dtype=float).reshape(9))
    body = struct.pack(DATA_FORMATS[p.cmd][:-1], p.cmd, *fields, p.timer_ticks % TIMER_WRAP)
    return seal(body)


def parse_packet(packet: bytes) -> RawPacket:
    """bytes -> RawPacket, checking the command byte, the length and the checksum."""
    cmd = packet[0] if packet else -1
    if cmd not in DATA_FORMATS:
        raise ProtocolError(f"not a data packet (first byte {packet[:1].hex()})")
    _check(packet, cmd)
    v = struct.unpack(DATA_FORMATS[cmd], packet)
    f = np.array(v[1:-2], dtype=float)
    M = f[9:18].reshape(3, 3) if cmd == ACCEL_RATE_MAG_ORIENT else None
    return RawPacket(cmd, f[0:3], f[3:6], f[6:9], int(v[-2]), M)


def to_sample(p: RawPacket, t_s: float, frame_id: str = "foot_imu") -> ImuSample:
    """A device packet -> ImuSample in FLU, SI, orientation in ENU (module docstring)."""
    q = None
    if p.M is not None:
        q = q_from_matrix(R_enu_flu_from_ned_frd(p.M.T))  # R_ned_frd = M^T
    return ImuSample(
        t_s=t_s,
        accel_m_s2=frd_to_flu(p.accel_g * G),
        gyro_rad_s=frd_to_flu(p.gyro_rad_s),
        mag_t=frd_to_flu(p.mag_gauss * GAUSS_T),
        quaternion=q,
        frame_id=frame_id,
    )


class TimerUnwrapper:
    """The 32-bit tick counter made monotonic (wraps every 19.1 h at 62,500 ticks/s)."""

    def __init__(self) -> None:
        self.last: int | None = None
        self.wraps = 0

    def __call__(self, ticks: int) -> int:
        if self.last is not None and ticks < self.last - TIMER_WRAP // 2:
            self.wraps += 1
        self.last = ticks
        return ticks + self.wraps * TIMER_WRAP


@dataclass(frozen=True, eq=False)
class PacketBatch:
    """Many data packets decoded at once (columns), already in FLU and SI units."""

    accel_m_s2: NDArray[np.float64]  # (k, 3)
    gyro_rad_s: NDArray[np.float64]  # (k, 3)
    mag_t: NDArray[np.float64]  # (k, 3)
    timer_ticks: NDArray[np.int64]  # (k,)
    R_enu_flu: NDArray[np.float64] | None = None  # (k, 3, 3), 0xCC only

    def __len__(self) -> int:
        return int(self.timer_ticks.shape[0])


_FLU = np.array([1.0, -1.0, -1.0])  # FRD -> FLU on body vectors: (x, -y, -z)
_P = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def decode_batch(rows: NDArray[np.uint8]) -> PacketBatch:
    """(k, size) valid packets -> PacketBatch (vectorised form of parse_packet + to_sample)."""
    k, size = rows.shape
    n_floats = (size - 7) // 4
    f = (
        np.frombuffer(np.ascontiguousarray(rows[:, 1 : 1 + 4 * n_floats]).tobytes(), dtype=">f4")
        .astype(np.float64)
        .reshape(k, n_floats)
    )
    ticks = np.frombuffer(
        np.ascontiguousarray(rows[:, size - 6 : size - 2]).tobytes(), dtype=">u4"
    ).astype(np.int64)
    R = None
    if n_floats == 18:  # R_enu_flu = P M^T diag(1, -1, -1)
        M = f[:, 9:18].reshape(k, 3, 3)
        R = np.einsum("ij,nkj->nik", _P, M) * _FLU
    return PacketBatch(
        accel_m_s2=f[:, 0:3] * (G * _FLU),
        gyro_rad_s=f[:, 3:6] * _FLU,
        mag_t=f[:, 6:9] * (GAUSS_T * _FLU),
        timer_ticks=ticks,
        R_enu_flu=R,
    )


MAX_RUN = 1024  # packets checked in one numpy step
MAX_ABS_VALUE = 1e4  # g, rad/s, gauss or a matrix entry: no GX3 field comes near this


class PacketStream:
    """Bytes in, valid data packets out; resynchronises after garbage, counts what it drops.

    In sync (the last packet ended here), a failed checksum is a corrupt packet when the next
    valid packet starts right after it, else a truncated one (the stream jumps to the next valid
    packet); out of sync, skipped bytes are garbage.  Runs of aligned packets are checked in
    one numpy step (the 1 kHz stream costs little CPU this way).
    """

    def __init__(self, data_cmd: int, stats: object) -> None:
        self.cmd = data_cmd
        self.size = REPLY_LEN[data_cmd]
        self.stats = stats  # a LinkStats (packets, checksum_errors, truncated, garbage_bytes)
        self._buf = bytearray()
        self._in_sync = True
        self._weights = np.ones(self.size - 2, dtype=np.int64)

    def feed(self, data: bytes) -> list[bytes]:
        return [bytes(r) for r in self.feed_rows(data)]

    def feed_rows(self, data: bytes) -> NDArray[np.uint8]:
        """The valid packets completed by data, as a (k, size) uint8 array."""
        buf = self._buf
        buf += data
        chunks: list[NDArray[np.uint8]] = []
        pos, size = 0, self.size
        while len(buf) - pos >= size:
            m = self._aligned_run(pos)
            if m:
                chunks.append(
                    np.frombuffer(bytes(buf[pos : pos + m * size]), dtype=np.uint8).reshape(m, size)
                )
                pos += m * size
                self._in_sync = True
                continue
            nxt = self._skip_bad(pos)
            if nxt is None:
                break
            pos = nxt
        del buf[:pos]
        if not chunks:
            return np.zeros((0, size), dtype=np.uint8)
        return self._plausible(chunks[0] if len(chunks) == 1 else np.concatenate(chunks))

    def _plausible(self, rows: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """Rows whose float fields are finite and below MAX_ABS_VALUE (the rest counted)."""
        n_floats = (self.size - 7) // 4
        f = np.frombuffer(
            np.ascontiguousarray(rows[:, 1 : 1 + 4 * n_floats]).tobytes(), dtype=">f4"
        ).reshape(len(rows), n_floats)
        with np.errstate(invalid="ignore"):
            ok = np.all(np.isfinite(f) & (np.abs(f) <= MAX_ABS_VALUE), axis=1)
        if not np.all(ok):
            self.stats.bad_values += int((~ok).sum())  # type: ignore[attr-defined]
            rows = rows[ok]
        return rows

    def _aligned_run(self, pos: int) -> int:
        """How many valid packets follow one another from pos (at most MAX_RUN per call).

        The first packet is checked alone first: over garbage this is the common case, and
        it keeps a resynchronisation linear in the bytes skipped.
        """
        size, buf = self.size, self._buf
        if buf[pos] != self.cmd or not valid(bytes(buf[pos : pos + size])):
            return 0
        k = min((len(buf) - pos) // size, MAX_RUN)
        rows = np.frombuffer(bytes(self._buf[pos : pos + k * size]), dtype=np.uint8).reshape(
            k, size
        )
        sums = (rows[:, :-2].astype(np.int64) @ self._weights) & 0xFFFF
        ok = (rows[:, 0] == self.cmd) & (sums == rows[:, -2].astype(np.int64) * 256 + rows[:, -1])
        bad = np.flatnonzero(~ok)
        return int(k if bad.size == 0 else bad[0])

    def _skip_bad(self, pos: int) -> int | None:
        """Step over a bad packet or garbage at pos; None = wait for more bytes."""
        buf, size, n = self._buf, self.size, len(self._buf)
        if buf[pos] == self.cmd and self._in_sync:
            if n - pos < 2 * size:
                return None  # decide corrupt vs truncated once the next packet is here
            nxt = self._next_valid(pos + 1, pos + 2 * size)
            if nxt is None or nxt == pos + size:
                self.stats.checksum_errors += 1  # type: ignore[attr-defined]
                self._in_sync = nxt is not None
                return pos + size
            self.stats.truncated += 1  # type: ignore[attr-defined]
            return nxt
        # Garbage: skip to the next byte that could start a packet, all of it counted.
        nxt = buf.find(bytes([self.cmd]), pos + 1)
        end = n if nxt < 0 else nxt
        self.stats.garbage_bytes += end - pos  # type: ignore[attr-defined]
        self._in_sync = False
        return end

    def _next_valid(self, lo: int, hi: int) -> int | None:
        """The first offset in [lo, hi) where a complete valid packet starts."""
        buf, size = self._buf, self.size
        i = buf.find(bytes([self.cmd]), lo, hi)
        while i >= 0:
            if i + size <= len(buf) and valid(bytes(buf[i : i + size])):
                return i
            i = buf.find(bytes([self.cmd]), i + 1, hi)
        return None
