"""SCIP 2.0 codec: checksums against real replies, n-char values, blocks, geometry, the wrap."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from freewalk.errors import ProtocolError
from freewalk.sensors import scip


@pytest.mark.parametrize(
    "payload, char",
    [
        (b"00", "P"),
        (b"99", "b"),
        (b"DMIN:23", "7"),
        (b"SCAN:2400", "U"),
        (b"MODL:UTM-30LX-EW", "I"),
    ],
)
def test_checksum_matches_real_replies(payload: bytes, char: str) -> None:
    assert chr(scip.checksum(payload)) == char


def test_param_line_semicolon_is_not_summed_but_data_semicolon_is() -> None:
    assert scip.line_ok(b"DMIN:23;7", param=True)
    data = b"0;;"
    assert scip.line_ok(scip.with_checksum(data))
    assert not scip.line_ok(b"DMIN:23;8", param=True)


@given(st.integers(0, (1 << 18) - 1))
def test_three_char_round_trip(v: int) -> None:
    assert scip.decode(scip.encode(v, 3)) == v


def test_known_encodings() -> None:
    assert scip.decode(b"0") == 0
    assert scip.decode(b"1Dh") == (1 << 12) | (20 << 6) | 56  # urg_library's example chars
    with pytest.raises(ValueError):
        scip.encode(1 << 12, 2)


def test_array_round_trip_in_64_char_lines() -> None:
    v = np.random.default_rng(0).integers(0, 1 << 18, 1081)
    text = scip.encode_array(v, 3)
    lines = text.rstrip(b"\n").split(b"\n")
    assert all(len(line) == 65 for line in lines[:-1])
    assert len(lines) == math.ceil(1081 * 3 / 64)
    np.testing.assert_array_equal(scip.decode_array(scip.data_payload(lines), 3), v)


def test_corrupt_data_line_is_detected() -> None:
    lines = scip.encode_array(np.arange(100), 3).rstrip(b"\n").split(b"\n")
    lines[1] = lines[1][:5] + bytes([lines[1][5] ^ 1]) + lines[1][6:]
    with pytest.raises(ProtocolError, match="data line 2"):
        scip.data_payload(lines)
    with pytest.raises(ProtocolError, match="multiple"):
        scip.decode_array(b"0000", 3)


def test_parse_block_and_params() -> None:
    block = b"PP\n00P\nDMIN:23;7\nSCAN:2400;U"
    reply = scip.parse_block(block)
    assert (reply.echo, reply.status) == (b"PP", b"00")
    assert scip.parse_params(reply.lines) == {"DMIN": "23", "SCAN": "2400"}
    with pytest.raises(ProtocolError, match="status"):
        scip.parse_block(b"PP\n00Q\n")
    with pytest.raises(ProtocolError, match="checksum"):
        scip.parse_params([b"DMIN:23;8"])


def test_md_command_format() -> None:
    assert scip.md_command() == b"MD0000108001000\n"


def test_geometry_from_pp_and_angles() -> None:
    g = scip.ScanGeometry.from_pp(
        {
            "DMIN": "23",
            "DMAX": "60000",
            "ARES": "1440",
            "AMIN": "0",
            "AMAX": "1080",
            "AFRT": "540",
            "SCAN": "2400",
        }
    )
    assert g.step_angle_rad(540) == 0.0
    assert g.step_angle_rad(0) == pytest.approx(-math.radians(135))
    assert g.step_angle_rad(1080) == pytest.approx(math.radians(135))
    assert g.scan_time_s == pytest.approx(0.025)
    with pytest.raises(ProtocolError, match="PP"):
        scip.ScanGeometry.from_pp({"DMIN": "x"})


def test_range_codes_round_trip_with_rep117_specials() -> None:
    g = scip.ScanGeometry()
    r = np.array([1.234, np.inf, -np.inf, np.nan, 29.999, 0.1])
    back = g.ranges_m(g.codes(r))
    np.testing.assert_array_equal(back, r)
    assert np.isnan(g.ranges_m(np.array([5]))[0])  # an error code


def test_timestamp_wrap() -> None:
    u = scip.TimestampUnwrapper()
    raw = [(1 << 24) - 50, (1 << 24) - 25, 0, 25, 50]
    out = [u(x) for x in raw]
    assert np.all(np.diff(out) == 25)
    assert u.wraps == 1
