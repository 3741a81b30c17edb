"""Property-based fuzzing of the device decoders: SCIP 2.0 (Hokuyo) and the 3DM-GX3-25.

A byte stream of valid packets is mutated (tests/fuzzing.py) at least 200 times and fed
to the driver's own decoding path (``poll`` over a fake link): it yields only messages
whose numbers are finite (laser ranges aside: inf and nan mean no return / invalid,
REP 117), counts what it drops, and never raises -- a stream drops and counts corrupt
packets and goes on.  The PP (parameter) reply is fuzzed too: the geometry comes out
usable or the handshake fails with a ProtocolError.
"""

from __future__ import annotations

import struct

import numpy as np
from hypothesis import given

from freewalk.errors import ProtocolError
from freewalk.sensors import microstrain_protocol as mp
from freewalk.sensors import scip
from freewalk.sensors.hokuyo import HokuyoConfig, HokuyoDriver, HokuyoInfo
from freewalk.sensors.microstrain import MicrostrainConfig, MicrostrainDriver
from tests.fuzzing import FUZZ, all_finite, mutate, mutations

N_STEPS = 41  # steps 0..40: a small scan keeps each example fast


class FakeLink:
    """Hands the driver one byte string, then nothing."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.is_open = True

    def read(self, timeout_s: float = 0.0) -> bytes:
        data, self.data = self.data, b""
        return data


def md_stream(n_scans: int = 4) -> bytes:
    cmd = scip.md_command(0, N_STEPS - 1, 1, 0, 0)[:-1]
    out = cmd + b"\n" + scip.with_checksum(b"00") + b"\n\n"
    g = scip.ScanGeometry()
    for k in range(n_scans):
        ranges = np.linspace(0.5, 40.0, N_STEPS) + 0.01 * k
        ranges[3] = np.nan
        ts = scip.with_checksum(scip.encode(1000 + 25 * k, 4)) + b"\n"
        body = ts + scip.encode_array(g.codes(ranges), 3)
        out += cmd + b"\n" + scip.with_checksum(b"99") + b"\n" + body + b"\n"
    return out


def pp_reply() -> bytes:
    params = {
        "MODL": "UTM-30LX",
        "DMIN": "23",
        "DMAX": "60000",
        "ARES": "1440",
        "AMIN": "0",
        "AMAX": "1080",
        "AFRT": "540",
        "SCAN": "2400",
    }
    lines = b""
    for k, v in params.items():
        body = f"{k}:{v}".encode()
        lines += body + b";" + bytes([scip.checksum(body)]) + b"\n"
    return b"PP\n" + scip.with_checksum(b"00") + b"\n" + lines


def hokuyo(data: bytes) -> HokuyoDriver:
    d = HokuyoDriver(HokuyoConfig(port="fuzz", start_step=0, end_step=N_STEPS - 1))
    d.link = FakeLink(data)  # type: ignore[assignment]
    d.info = HokuyoInfo(port="fuzz", baudrate=115200)
    return d


@FUZZ
@given(m=mutations(text=False))
def test_fuzz_scip_scan_stream(m: tuple[int, int]) -> None:
    d = hokuyo(mutate(md_stream(), *m, text=False))
    scans = d.poll(0.0)
    for s in scans:
        assert s.n_beams == N_STEPS
        assert all_finite(s.t_s, s.angle_min_rad, s.angle_increment_rad, s.time_increment_s)
        r = s.ranges_m
        assert np.all(r[np.isfinite(r)] >= 0)  # -inf (too close) aside, never negative
    assert d.stats.packets == len(scans) <= 8  # a duplicated span may repeat scans


@FUZZ
@given(m=mutations())
def test_fuzz_scip_parameter_reply(m: tuple[int, int]) -> None:
    block = mutate(pp_reply(), *m)
    try:
        g = scip.ScanGeometry.from_pp(scip.parse_params(scip.parse_block(block).lines))
    except ProtocolError:
        return
    assert g.ares > 0 and g.scan_rpm > 0 and g.dmin_mm < g.dmax_mm
    assert all_finite(g.step_angle_rad(g.amin), g.scan_time_s, g.time_increment_s)


def test_pp_reply_with_zero_ares_or_scan_is_refused() -> None:
    good = scip.parse_params(scip.parse_block(pp_reply()).lines)
    assert scip.ScanGeometry.from_pp(good).ares == 1440
    for key in ("ARES", "SCAN"):
        bad = {**good, key: "0"}
        try:
            scip.ScanGeometry.from_pp(bad)
        except ProtocolError as exc:
            assert key in str(exc)
        else:
            raise AssertionError(f"{key}:0 was accepted")


def gx3_stream(cmd: int, n: int = 12) -> bytes:
    out = b""
    for k in range(n):
        M = np.eye(3).reshape(9).tolist() if cmd == mp.ACCEL_RATE_MAG_ORIENT else []
        vals = [0.01 * k, 0.0, -1.0, 0.1, 0.0, 0.0, 0.2, 0.0, 0.4, *M]
        fmt = mp.DATA_FORMATS[cmd][:-1]
        out += mp.seal(struct.pack(fmt, cmd, *vals, 1000 + 62 * k))
    return out


def _fuzz_gx3(cmd: int, m: tuple[int, int]) -> None:
    d = MicrostrainDriver(
        MicrostrainConfig(port="fuzz", orientation=cmd == mp.ACCEL_RATE_MAG_ORIENT)
    )
    d.link = FakeLink(mutate(gx3_stream(cmd), *m, text=False))  # type: ignore[assignment]
    samples = d.poll(0.0)
    for s in samples:
        assert all_finite(s.t_s, s.accel_m_s2, s.gyro_rad_s, s.mag_t, s.quaternion)
    st = d.stats
    assert st.packets == len(samples) <= 24  # a duplicated span may repeat packets


@FUZZ
@given(m=mutations(text=False))
def test_fuzz_gx3_25_accel_rate_mag(m: tuple[int, int]) -> None:
    _fuzz_gx3(mp.ACCEL_RATE_MAG, m)


@FUZZ
@given(m=mutations(text=False))
def test_fuzz_gx3_25_with_orientation(m: tuple[int, int]) -> None:
    _fuzz_gx3(mp.ACCEL_RATE_MAG_ORIENT, m)


def test_gx3_packet_with_nan_values_is_dropped_and_counted() -> None:
    cmd = mp.ACCEL_RATE_MAG
    nan_packet = mp.seal(struct.pack(">B9fI", cmd, *([float("nan")] * 9), 5000))
    huge = mp.seal(struct.pack(">B9fI", cmd, *([1e30] * 9), 5062))
    d = MicrostrainDriver(MicrostrainConfig(port="fuzz"))
    d.link = FakeLink(gx3_stream(cmd, 2) + nan_packet + huge + gx3_stream(cmd, 2))  # type: ignore[assignment]
    assert len(d.poll(0.0)) == 4
    assert d.stats.bad_values == 2


def test_seed_streams_decode() -> None:
    assert len(hokuyo(md_stream()).poll(0.0)) == 4
    d = MicrostrainDriver(MicrostrainConfig(port="fuzz"))
    d.link = FakeLink(gx3_stream(mp.ACCEL_RATE_MAG))  # type: ignore[assignment]
    assert len(d.poll(0.0)) == 12
