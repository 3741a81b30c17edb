"""The session recording: a ROS 2 bag (MCAP) written as the session runs.

Layout (REP 103/105 frames; ``freewalk.logs.rosbag.BagWriter`` flushes it at
least every second, so it stays readable up to the last flush if the process is
killed):

==========================  ==============================  ===============================
topic                       type                            content
==========================  ==============================  ===============================
/scan                       sensor_msgs/LaserScan           every scan, frame ``laser``
/imu/foot, /imu/foot/mag    sensor_msgs/Imu, MagneticField  every foot sample, ``foot_imu``
/imu/head, /imu/head/mag    sensor_msgs/Imu, MagneticField  every head sample, ``head_imu``
/tf                         tf2_msgs/TFMessage              every ``tf_every`` frames:
                                                            virtual_world -> map,
                                                            map -> base_link (estimate),
                                                            virtual_world -> base_link_virtual,
                                                            map -> base_link_truth (sim only)
/freewalk/session           std_msgs/String (JSON)          the run's settings, once
/freewalk/virtual_pose      std_msgs/String (JSON)          VirtualPose (pose.py schema),
                                                            every ``tf_every`` frames
==========================  ==============================  ===============================

Only the sensor topics are inputs of a replay; the rest is for evo, Foxglove and
rviz (e.g. ``evo_traj bag2 session /tf:map.base_link``) and for the viewer.

Two recorders write the same bag: :class:`BagRecorder` in the session's process, and
:class:`BagRecorderProcess`, which hands each frame's messages to a writer
subprocess (``python -m freewalk.runtime.recorder``) as packed binary records over a
pipe (struct-packed numbers; no pickle), so the ROS serialisation runs on the second
core.  A pipe that is full holds the loop back (nothing is dropped); if the session
process is killed the writer still drains the pipe and closes the bag.
"""

from __future__ import annotations

import json
import math
import struct
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from freewalk.core.messages import ImuSample, LaserScan
from freewalk.core.pose import VirtualPose
from freewalk.core.types import FloatArray
from freewalk.errors import DeviceError, InputError
from freewalk.logsetup import get_logger
from freewalk.runtime.child import spawn_ignoring_signals
from freewalk.runtime.session import SensorEvent

log = get_logger(__name__)
TOPICS = {"laser": "/scan", "foot": "/imu/foot", "head": "/imu/head"}
STREAM_OF_TOPIC = {v: k for k, v in TOPICS.items()}
SESSION_TOPIC = "/freewalk/session"
POSE_TOPIC = "/freewalk/virtual_pose"


def _tf(x: float, y: float, yaw: float, z: float = 0.0) -> list[float]:
    """[x, y, z, qw, qx, qy, qz] of a planar pose."""
    return [x, y, z, math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]


# ---- the writer subprocess: packed records over a pipe ---------------------------------------

_HEAD = struct.Struct("<BI")  # record kind, payload length
_SCAN = struct.Struct("<7dI")  # t, angle_min, step, range min/max, time_increment, scan_time, n
_IMU = struct.Struct("<7d?3d?4d")  # t, accel, gyro, has_mag, mag, has_q, q
_TF = struct.Struct("<8d")  # t, x, y, z, qw, qx, qy, qz
_KIND_SCAN, _KIND_IMU, _KIND_TF, _KIND_JSON = 1, 2, 3, 4


def _text(value: str) -> bytes:
    raw = value.encode("utf-8")
    return struct.pack("<H", len(raw)) + raw


def _read_text(buf: memoryview, at: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<H", buf, at)
    return bytes(buf[at + 2 : at + 2 + n]).decode("utf-8"), at + 2 + n


def pack_scan(topic: str, scan: LaserScan) -> bytes:
    """A LaserScan record; ranges as float32 (what the bag stores)."""
    body = (
        _text(topic)
        + _text(scan.frame_id)
        + _SCAN.pack(
            scan.t_s,
            scan.angle_min_rad,
            scan.angle_increment_rad,
            scan.range_min_m,
            scan.range_max_m,
            scan.time_increment_s,
            scan.scan_time_s,
            scan.n_beams,
        )
        + np.asarray(scan.ranges_m, dtype="<f4").tobytes()
    )
    return _HEAD.pack(_KIND_SCAN, len(body)) + body


def pack_imu(topic: str, s: ImuSample) -> bytes:
    mag = (0.0, 0.0, 0.0) if s.mag_t is None else tuple(s.mag_t.tolist())
    q = (1.0, 0.0, 0.0, 0.0) if s.quaternion is None else tuple(s.quaternion.tolist())
    body = (
        _text(topic)
        + _text(s.frame_id)
        + _IMU.pack(
            s.t_s,
            *s.accel_m_s2.tolist(),
            *s.gyro_rad_s.tolist(),
            s.mag_t is not None,
            *mag,
            s.quaternion is not None,
            *q,
        )
    )
    return _HEAD.pack(_KIND_IMU, len(body)) + body


def pack_tf(t_s: float, parent: str, child: str, T_xyz_q: Sequence[float]) -> bytes:
    body = _text(parent) + _text(child) + _TF.pack(t_s, *T_xyz_q)
    return _HEAD.pack(_KIND_TF, len(body)) + body


def pack_json(topic: str, t_s: float, data: dict[str, Any]) -> bytes:
    raw = json.dumps(data).encode("utf-8")
    body = _text(topic) + struct.pack("<dI", t_s, len(raw)) + raw
    return _HEAD.pack(_KIND_JSON, len(body)) + body


def _records(stream: IO[bytes]) -> Iterator[tuple[int, memoryview]]:
    """(kind, payload) records until EOF (a torn last record is dropped)."""
    while True:
        head = stream.read(_HEAD.size)
        if len(head) < _HEAD.size:
            return
        kind, n = _HEAD.unpack(head)
        body = stream.read(n)
        if len(body) < n:
            return
        yield kind, memoryview(body)


def _write_record(writer: Any, kind: int, buf: memoryview) -> None:
    if kind == _KIND_JSON:
        topic, at = _read_text(buf, 0)
        t, n = struct.unpack_from("<dI", buf, at)
        writer.write_json(topic, t, json.loads(bytes(buf[at + 12 : at + 12 + n])))
        return
    a, at = _read_text(buf, 0)
    b, at = _read_text(buf, at)
    if kind == _KIND_SCAN:
        v = _SCAN.unpack_from(buf, at)
        ranges = np.frombuffer(buf[at + _SCAN.size :], dtype="<f4", count=v[7])
        writer.write_scan(
            a,
            LaserScan(
                t_s=v[0],
                angle_min_rad=v[1],
                angle_increment_rad=v[2],
                ranges_m=ranges.astype(np.float64),
                range_min_m=v[3],
                range_max_m=v[4],
                time_increment_s=v[5],
                scan_time_s=v[6],
                frame_id=b,
            ),
            frame_id=b,
        )
    elif kind == _KIND_IMU:
        v = _IMU.unpack_from(buf, at)
        writer.write_imu(
            a,
            ImuSample(
                t_s=v[0],
                accel_m_s2=np.array(v[1:4]),
                gyro_rad_s=np.array(v[4:7]),
                mag_t=np.array(v[8:11]) if v[7] else None,
                quaternion=np.array(v[12:16]) if v[11] else None,
                frame_id=b,
            ),
        )
    elif kind == _KIND_TF:
        v = _TF.unpack_from(buf, at)
        writer.write_tf(v[0], a, b, v[1:8])


def writer_main(path: str) -> int:
    """The writer subprocess: records from stdin into the bag at path, until EOF.

    Ctrl-C and SIGTERM reach the whole process group; the writer ignores both and ends
    when the session closes the pipe (after its last message), so it never stops mid-record
    or prints a traceback of its own.  A SIGKILL leaves the bag's closed files readable.
    """
    import signal

    from freewalk.logs.rosbag import BagWriter

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    with BagWriter(Path(path), flush_interval_s=1.0) as writer:
        for kind, buf in _records(sys.stdin.buffer):
            _write_record(writer, kind, buf)
    return 0


class BagRecorderProcess:
    """A session sink that records through a writer subprocess (see the module docstring)."""

    stats_key = "recorder"  # its counts in summary.json

    def __init__(
        self,
        path: str | Path,
        meta: dict[str, Any],
        tf_every: int = 3,
        truth: Callable[[], FloatArray | None] | None = None,
    ) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise InputError("exists already; give a new output folder", path=self.path)
        self.tf_every = max(1, tf_every)
        self.truth = truth
        self._proc = spawn_ignoring_signals(
            [sys.executable, "-m", "freewalk.runtime.recorder", str(self.path)]
        )
        self._buf = bytearray(pack_json(SESSION_TOPIC, 0.0, meta))
        self.lost = False

    def on_events(self, events: Sequence[SensorEvent]) -> None:
        buf = self._buf
        for stream, msg in events:
            topic = TOPICS.get(stream)
            if topic is None:
                continue
            buf += pack_scan(topic, msg) if isinstance(msg, LaserScan) else pack_imu(topic, msg)

    def on_frame(self, pose: VirtualPose) -> None:
        if pose.frame % self.tf_every == 0:
            buf, t = self._buf, pose.t_s
            buf += pack_tf(t, "virtual_world", "map", _tf(*pose.T_virtual_world_map.tolist()))
            if pose.T_map_base is not None:
                buf += pack_tf(t, "map", "base_link", _tf(*pose.T_map_base.tolist()))
            p = pose.position_m
            buf += pack_tf(
                t, "virtual_world", "base_link_virtual", _tf(float(p[0]), float(p[1]), pose.yaw_rad)
            )
            truth = self.truth() if self.truth is not None else None
            if truth is not None:
                buf += pack_tf(t, "map", "base_link_truth", _tf(*truth.tolist()))
            buf += pack_json(POSE_TOPIC, t, pose.to_dict())
        self._send()

    def _send(self) -> None:
        if self.lost or not self._buf or self._proc.stdin is None:
            self._buf.clear()
            return
        try:
            self._proc.stdin.write(self._buf)
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError):
            self.lost = True
            log.warning("the bag writer process stopped; the recording ends here")
        self._buf.clear()

    def close(self) -> None:
        self._send()
        if self._proc.stdin is not None:
            try:
                self._proc.stdin.close()
            except OSError:
                pass
        code = self._proc.wait(timeout=120)
        if code != 0:
            raise DeviceError(f"the bag writer for {self.path} failed (exit status {code})")

    def stats(self) -> dict[str, int]:
        return {"recorder_lost": int(self.lost)}


class BagRecorder:
    """A session sink writing the sensor events and the poses to a ROS 2 bag folder."""

    def __init__(
        self,
        path: str | Path,
        meta: dict[str, Any],
        tf_every: int = 3,
        truth: Callable[[], FloatArray | None] | None = None,
    ) -> None:
        from freewalk.logs.rosbag import BagWriter

        self.path = Path(path)
        self.writer = BagWriter(self.path, flush_interval_s=1.0)
        self.tf_every = max(1, tf_every)
        self.truth = truth
        self.writer.write_json(SESSION_TOPIC, 0.0, meta)

    def on_events(self, events: Sequence[SensorEvent]) -> None:
        w = self.writer
        for stream, msg in events:
            topic = TOPICS.get(stream)
            if topic is None:
                continue
            if isinstance(msg, LaserScan):
                w.write_scan(topic, msg, frame_id=msg.frame_id)
            elif isinstance(msg, ImuSample):
                w.write_imu(topic, msg)

    def on_frame(self, pose: VirtualPose) -> None:
        if pose.frame % self.tf_every:
            return
        w, t = self.writer, pose.t_s
        vm = pose.T_virtual_world_map
        w.write_tf(t, "virtual_world", "map", _tf(*(float(v) for v in vm)))
        if pose.T_map_base is not None:
            w.write_tf(t, "map", "base_link", _tf(*(float(v) for v in pose.T_map_base)))
        p = pose.position_m
        w.write_tf(
            t, "virtual_world", "base_link_virtual", _tf(float(p[0]), float(p[1]), pose.yaw_rad)
        )
        truth = self.truth() if self.truth is not None else None
        if truth is not None:
            w.write_tf(t, "map", "base_link_truth", _tf(*(float(v) for v in truth)))
        w.write_json(POSE_TOPIC, t, pose.to_dict())

    def close(self) -> None:
        self.writer.close()


if __name__ == "__main__":
    raise SystemExit(writer_main(sys.argv[1]))
