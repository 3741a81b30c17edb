"""The 3DM-GX3-25 codec: packet layout, checksums, frames and units, the timer, resync."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from freewalk.errors import ProtocolError
from freewalk.geometry.quaternion import q_from_matrix, q_rotate, q_to_matrix
from freewalk.sensors import microstrain_protocol as mp
from freewalk.sensors.serial_link import LinkStats


def _cb(i: int = 0) -> bytes:
    # the cgsn-parsers style test vector: struct.pack('>B9fI', ...) + the 16-bit sum
    body = struct.pack(">B9fI", 0xCB, 0.01, -0.02, -1.0, 0.1, -0.2, 0.3, 0.2, 0.0, 0.45, 1000 + i)
    return body + struct.pack(">H", sum(body) & 0xFFFF)


def test_cb_packet_layout_and_units() -> None:
    raw = mp.parse_packet(_cb())
    assert len(_cb()) == 43 and raw.timer_ticks == 1000
    s = mp.to_sample(raw, t_s=1.0)
    # FRD -> FLU: (x, -y, -z); the device's -1 g on z (down) at rest is +g up in FLU
    np.testing.assert_allclose(s.accel_m_s2, np.array([0.01, 0.02, 1.0]) * 9.80665, rtol=1e-6)
    np.testing.assert_allclose(s.gyro_rad_s, [0.1, 0.2, -0.3], rtol=1e-6)
    assert s.mag_t is not None
    np.testing.assert_allclose(s.mag_t, np.array([0.2e-4, 0.0, -0.45e-4]), rtol=1e-6)
    assert s.quaternion is None


def test_cc_orientation_matrix_to_enu_quaternion() -> None:
    # level, facing north: R_ned_frd = I, so M = I; in ENU/FLU the sensor faces +y (yaw 90 deg)
    p = mp.RawPacket(0xCC, np.array([0, 0, -1.0]), np.zeros(3), np.zeros(3), 5, np.eye(3))
    s = mp.to_sample(mp.parse_packet(mp.pack_packet(p)), 0.0)
    assert s.quaternion is not None
    np.testing.assert_allclose(q_rotate(s.quaternion, [1, 0, 0]), [0, 1, 0], atol=1e-9)
    # at rest, the specific force rotated into ENU points up
    np.testing.assert_allclose(q_rotate(s.quaternion, s.accel_m_s2), [0, 0, 9.80665], atol=1e-5)


def test_checksum_and_length_errors() -> None:
    bad = bytearray(_cb())
    bad[5] ^= 1
    with pytest.raises(ProtocolError, match="checksum"):
        mp.parse_packet(bytes(bad))
    with pytest.raises(ProtocolError, match="43-byte"):
        mp.parse_packet(_cb()[:40])
    with pytest.raises(ProtocolError, match="not a data packet"):
        mp.parse_packet(b"\x00" * 43)


def test_commands_and_replies() -> None:
    assert mp.cmd_stop() == b"\xfa\x75\xb4"
    assert mp.cmd_continuous(0xCB) == b"\xc4\xc1\x29\xcb"
    cmd = mp.cmd_sampling(4, orientation=True)
    assert len(cmd) == 20 and cmd[:4] == b"\xdb\xa8\xb9\x01"
    assert struct.unpack(">HH", cmd[4:8]) == (4, 3)
    reply = mp.seal(struct.pack(">BHHBB", 0xDB, 4, 3, 15, 17) + bytes(6) + b"\0\0\0\1")
    assert mp.parse_sampling(reply).rate_hz == 250.0
    ident = mp.seal(b"\xea\x02" + b"3DM-GX3-25".ljust(16))
    assert mp.parse_device_id(ident) == "3DM-GX3-25"
    bias = mp.seal(b"\xcd" + struct.pack(">3f", 0.5, 0.25, -1.0) + bytes(4))
    np.testing.assert_array_equal(mp.parse_gyro_bias(bias), [0.5, 0.25, -1.0])


def test_timer_wrap() -> None:
    u = mp.TimerUnwrapper()
    ticks = [(1 << 32) - 125, (1 << 32) - 62, 1, 63]
    out = [u(t) for t in ticks]
    assert np.all(np.diff(out) > 0) and u.wraps == 1


def test_stream_resynchronises_and_counts_each_fault() -> None:
    stats = LinkStats()
    s = mp.PacketStream(0xCB, stats)
    corrupt = bytearray(_cb(2))
    corrupt[20] ^= 0x10
    data = (
        _cb(0) + _cb(1) + bytes(corrupt) + _cb(3) + _cb(4)[:20] + _cb(5) + b"\x01\xcbjunk" + _cb(6)
    )
    got: list[bytes] = []
    for i in range(0, len(data), 7):  # arbitrary read boundaries
        got += s.feed(data[i : i + 7])
    ticks = [mp.parse_packet(p).timer_ticks - 1000 for p in got]
    assert ticks == [0, 1, 3, 5, 6]
    assert (stats.checksum_errors, stats.truncated, stats.garbage_bytes) == (1, 1, 6)


@pytest.mark.parametrize("cmd", [0xCB, 0xCC])
def test_batch_decoding_equals_the_per_packet_path(cmd: int) -> None:
    rng = np.random.default_rng(4)
    packets = []
    for i in range(20):
        q = rng.normal(size=4)
        M = q_to_matrix(q / np.linalg.norm(q)).T
        packets.append(
            mp.pack_packet(
                mp.RawPacket(
                    cmd,
                    rng.normal(size=3),
                    rng.normal(size=3),
                    rng.normal(size=3),
                    7 * i,
                    M if cmd == 0xCC else None,
                )
            )
        )
    rows = np.frombuffer(b"".join(packets), dtype=np.uint8).reshape(20, -1)
    b = mp.decode_batch(rows)
    for i, p in enumerate(packets):
        s = mp.to_sample(mp.parse_packet(p), 0.0)
        np.testing.assert_allclose(b.accel_m_s2[i], s.accel_m_s2, rtol=1e-12)
        np.testing.assert_allclose(b.gyro_rad_s[i], s.gyro_rad_s, rtol=1e-12)
        np.testing.assert_allclose(b.mag_t[i], s.mag_t, rtol=1e-12)  # type: ignore[arg-type]
        assert b.timer_ticks[i] == 7 * i
        if cmd == 0xCC:
            assert b.R_enu_flu is not None and s.quaternion is not None
            np.testing.assert_allclose(q_from_matrix(b.R_enu_flu[i]), s.quaternion, atol=1e-9)
