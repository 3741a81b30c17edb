"""Index-free readers for bags that rosbags' indexed readers reject.

Two cases come up in practice:

- a ROS 2 MCAP recording whose process was killed: the file ends after the last flushed chunk,
  with no summary or footer (freewalk's BagWriter closes a chunk every flush so the data up to
  the last flush is complete records);
- a ROS 1 bag whose index is malformed (``../shared/data/rosbag/scan_tools-demo.bag``): its
  chunks and connection records are intact, but its index-data records (op 0x04, version 1)
  give a data length of 20 bytes per entry where the format has 12 (u64 time + u32 offset),
  so a reader that trusts the length lands in the middle of the next chunk.  The scan takes
  the length from the entry count instead, and counts such records.

Both formats are a flat sequence of length-prefixed records, so a linear scan recovers every
complete record and stops at the first incomplete one.  The scan yields raw (serialized)
messages; rosbag.py deserializes them.
"""

from __future__ import annotations

import bz2
import struct
from dataclasses import dataclass, field
from pathlib import Path

from freewalk.errors import FormatError

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS1_MAGIC = b"#ROSBAG V2.0\n"


@dataclass
class RawBag:
    """Connections (id -> (topic, msgtype)) and messages (log time ns, connection id, bytes)."""

    connections: dict[int, tuple[str, str]] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)
    truncated: bool = False  # the file ended inside a record
    serialization: str = "cdr"  # "cdr" (ROS 2) or "ros1"
    bad_index_records: int = 0  # ROS 1 index records whose length disagrees with their count


# ---------------------------------------------------------------------------------- MCAP


def _mcap_str(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    return buf[pos + 4 : pos + 4 + n].decode("utf-8", errors="replace"), pos + 4 + n


def _mcap_records(buf: bytes, pos: int, bag: RawBag, schemas: dict[int, str]) -> bool:
    """Parse records from buf[pos:]; False when the buffer ends inside a record."""
    while pos < len(buf):
        if pos + 9 > len(buf):
            return False
        op = buf[pos]
        (size,) = struct.unpack_from("<Q", buf, pos + 1)
        body_start, body_end = pos + 9, pos + 9 + size
        if body_end > len(buf):
            return False
        body = buf[body_start:body_end]
        if op == 0x03:  # Schema: id u16, name, encoding, data
            (sid,) = struct.unpack_from("<H", body, 0)
            schemas[sid], _ = _mcap_str(body, 2)
        elif op == 0x04:  # Channel: id u16, schema id u16, topic, encoding, metadata
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, _ = _mcap_str(body, 4)
            bag.connections[cid] = (topic, schemas.get(sid, ""))
        elif op == 0x05:  # Message: channel u16, sequence u32, log time u64, publish u64, data
            cid, _seq, log_ns = struct.unpack_from("<HIQ", body, 0)
            bag.messages.append((log_ns, cid, bytes(body[22:])))
        elif op == 0x06:  # Chunk: start, end, uncompressed size, crc, compression, records
            _parse_chunk(body, bag, schemas)
        elif op == 0x02:  # Footer: the end of the data
            return True
        pos = body_end
    return True


def _parse_chunk(body: bytes, bag: RawBag, schemas: dict[int, str]) -> None:
    _start, _end, usize, crc = struct.unpack_from("<QQQI", body, 0)
    compression, pos = _mcap_str(body, 28)
    (csize,) = struct.unpack_from("<Q", body, pos)
    data = body[pos + 8 : pos + 8 + csize]
    if compression:
        from rosbags.rosbag2.storage_mcap import decompress

        data = decompress(data, compression, usize, crc)
    _mcap_records(bytes(data), 0, bag, schemas)


def scan_mcap(path: Path) -> RawBag:
    """Every complete record of an MCAP file, with or without its summary and footer."""
    buf = path.read_bytes()
    if not buf.startswith(MCAP_MAGIC):
        raise FormatError("not an MCAP file (bad magic bytes)", path=path)
    bag = RawBag(serialization="cdr")
    bag.truncated = not _mcap_records(buf, len(MCAP_MAGIC), bag, {})
    bag.messages.sort(key=lambda m: m[0])
    return bag


# ---------------------------------------------------------------------------------- ROS 1


def _ros1_fields(buf: bytes) -> dict[str, bytes]:
    """A ROS 1 record header: repeated (u32 length, b"name=value")."""
    out: dict[str, bytes] = {}
    pos = 0
    while pos + 4 <= len(buf):
        (n,) = struct.unpack_from("<I", buf, pos)
        name, _, value = buf[pos + 4 : pos + 4 + n].partition(b"=")
        out[name.decode("ascii", errors="replace")] = value
        pos += 4 + n
    return out


def _ros1_records(buf: bytes, pos: int, bag: RawBag) -> bool:
    """Parse records from buf[pos:]; False when the buffer ends inside a record."""
    while pos < len(buf):
        if pos + 4 > len(buf):
            return False
        (hlen,) = struct.unpack_from("<I", buf, pos)
        if pos + 8 + hlen > len(buf):
            return False
        hdr = _ros1_fields(buf[pos + 4 : pos + 4 + hlen])
        (dlen,) = struct.unpack_from("<I", buf, pos + 4 + hlen)
        op = hdr.get("op", b"\x00")[:1]
        if op == b"\x04" and hdr.get("ver") == b"\x01\x00\x00\x00" and "count" in hdr:
            expected = 12 * struct.unpack("<I", hdr["count"])[0]  # (time u64, offset u32) each
            if dlen != expected:  # the malformed index of scan_tools-demo.bag (20 per entry)
                bag.bad_index_records += 1
                dlen = expected
        data_start = pos + 8 + hlen
        if data_start + dlen > len(buf):  # the file ends here; an uncompressed chunk's
            if op == b"\x05" and hdr.get("compression", b"none") == b"none":  # records survive
                _ros1_records(buf[data_start:], 0, bag)
            return False
        data = buf[data_start : data_start + dlen]
        if op == b"\x05":  # chunk
            _ros1_chunk(hdr, data, bag)
        elif op == b"\x07":  # connection: data is a header with topic, type, md5sum, ...
            (conn,) = struct.unpack("<I", hdr["conn"])
            info = _ros1_fields(data)
            msgtype = info.get("type", b"").decode("ascii", errors="replace")
            if "/msg/" not in msgtype:
                msgtype = msgtype.replace("/", "/msg/", 1)
            bag.connections[conn] = (hdr.get("topic", b"").decode("utf-8", "replace"), msgtype)
        elif op == b"\x02":  # message data
            (conn,) = struct.unpack("<I", hdr["conn"])
            sec, nsec = struct.unpack("<II", hdr["time"])
            bag.messages.append((sec * 1_000_000_000 + nsec, conn, bytes(data)))
        pos = data_start + dlen
    return True


def _ros1_chunk(hdr: dict[str, bytes], data: bytes, bag: RawBag) -> None:
    compression = hdr.get("compression", b"none").decode("ascii", errors="replace")
    if compression == "bz2":
        data = bz2.decompress(data)
    elif compression == "lz4":
        import lz4.frame

        data = lz4.frame.decompress(data)
    elif compression != "none":
        raise FormatError(f"unknown ROS 1 chunk compression '{compression}'")
    if not _ros1_records(data, 0, bag):
        bag.truncated = True


def scan_ros1(path: Path) -> RawBag:
    """Every complete record of a ROS 1 (v2.0) bag, ignoring its index."""
    buf = path.read_bytes()
    if not buf.startswith(ROS1_MAGIC):
        raise FormatError("not a ROS 1 bag (no '#ROSBAG V2.0' line)", path=path)
    bag = RawBag(serialization="ros1")
    bag.truncated = not _ros1_records(buf, len(ROS1_MAGIC), bag) or bag.truncated
    bag.messages.sort(key=lambda m: m[0])
    return bag
