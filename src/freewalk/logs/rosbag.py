"""ROS bags in and out: ROS 1 (.bag), ROS 2 (rosbag2 folders, sqlite3 or MCAP), via rosbags.

Reading: :func:`iter_bag` yields ``(topic, t_s, item)`` in log-time order, where item is a
LaserScan, an ImuSample (its sensor_msgs/MagneticField on ``<topic>/mag`` folded in), a
TfSample, a PoseSample or a dict (std_msgs/String holding JSON); t_s is the message's header
stamp.  :func:`read_bag_scans` / :func:`read_bag_imu` collect one topic into a LaserLog /
ImuLog for the commands that take a recording (``--laser-topic`` / ``--imu-topic``).

rosbags' indexed readers come first.  When they reject a file, an index-free linear scan
(:mod:`freewalk.logs.rosbag_scan`) recovers every complete record: this reads an MCAP
recording whose process was killed (no footer) and a ROS 1 bag with a malformed index (the
real ``scan_tools-demo.bag``).  Only when that also fails is the bag rejected, with one
message saying what is wrong and how to repair it.

Writing: :class:`BagWriter` writes a ROS 2 bag folder (MCAP, rosbag2 format 9) and keeps it
readable up to the last flush even if the process is killed: every ``flush_interval_s`` it
closes the pending MCAP chunk, flushes it to the OS, and atomically rewrites metadata.yaml.
:func:`write_ros1_bag` writes a ROS 1 bag (for round-trip tests and for ROS 1 users).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from freewalk.core.messages import ImuSample, ImuSeries, LaserScan
from freewalk.errors import FormatError, InputError, require
from freewalk.logs import rosbag_codec as codec
from freewalk.logs.rosbag_bagmeta import metadata_yaml
from freewalk.logs.rosbag_codec import OdomSample, PoseSample, TfSample
from freewalk.logs.rosbag_scan import RawBag, scan_mcap, scan_ros1
from freewalk.logs.sources import ImuLog, LaserLog
from freewalk.logsetup import get_logger

log = get_logger(__name__)
BagObject = LaserScan | ImuSample | TfSample | PoseSample | OdomSample | dict[str, object] | str
BagItem = tuple[str, float, BagObject]
REPAIR_HINT = (
    "repair it with `rosbag reindex FILE` (ROS 1) or `ros2 bag reindex FOLDER` "
    "(ROS 2), or re-record it"
)
KNOWN_TYPES = {
    codec.SCAN_TYPE,
    codec.IMU_TYPE,
    codec.MAG_TYPE,
    codec.TF_TYPE,
    codec.POSE_TYPE,
    codec.STRING_TYPE,
    codec.ODOM_TYPE,
}

# --------------------------------------------------------------------------- raw messages
RawMsg = tuple[str, str, int, Any]  # topic, msgtype, log time ns, deserialized message


def _typestore(ros1: bool) -> Any:
    typesys = require("rosbags.typesys", "ros")
    stores = typesys.Stores  # type: ignore[attr-defined]
    return typesys.get_typestore(stores.ROS1_NOETIC if ros1 else stores.ROS2_HUMBLE)  # type: ignore[attr-defined]


def _bag_parts(path: Path) -> tuple[Path, bool]:
    """(path rosbags should open, is ROS 1); a bare .mcap/.db3 inside a bag folder -> the folder."""
    if path.suffix == ".bag":
        return path, True
    if path.is_file() and (path.parent / "metadata.yaml").is_file():
        return path.parent, False
    return path, False


def _iter_anyreader(path: Path) -> Iterator[RawMsg]:
    anyreader = require("rosbags.highlevel", "ros")
    with anyreader.AnyReader([path], default_typestore=_typestore(path.suffix == ".bag")) as r:  # type: ignore[attr-defined]
        conns = [c for c in r.connections if c.msgtype in KNOWN_TYPES]
        for conn, log_ns, raw in r.messages(connections=conns):
            yield conn.topic, conn.msgtype, int(log_ns), r.deserialize(raw, conn.msgtype)


def _raw_scan(path: Path) -> RawBag:
    """The index-free scan of a ROS 1 bag, an MCAP file, or the MCAP files of a bag folder."""
    if path.suffix == ".bag":
        return scan_ros1(path)
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    if not files or any(f.suffix != ".mcap" for f in files):
        raise FormatError(
            "rosbags cannot read this bag and it holds no MCAP file to scan; " + REPAIR_HINT,
            path=path,
        )
    merged = RawBag()
    for i, f in enumerate(files):  # connection ids are per file: offset them apart
        part, base = scan_mcap(f), 100_000 * i
        merged.connections.update({base + k: v for k, v in part.connections.items()})
        merged.messages += [(t, base + c, d) for t, c, d in part.messages]
        merged.truncated |= part.truncated
    merged.messages.sort(key=lambda m: m[0])
    return merged


def _iter_scanned(bag: RawBag, counts: dict[str, int]) -> Iterator[RawMsg]:
    """Deserialised messages of a scanned bag; one that fails to decode is dropped, counted."""
    ts = _typestore(bag.serialization == "ros1")
    deser = ts.deserialize_ros1 if bag.serialization == "ros1" else ts.deserialize_cdr
    for log_ns, cid, data in bag.messages:
        topic, msgtype = bag.connections.get(cid, ("", ""))
        if msgtype in KNOWN_TYPES:
            try:
                msg = deser(data, msgtype)
            except Exception:  # rosbags raises struct, index, value, unicode... errors here
                counts["corrupt_messages"] = counts.get("corrupt_messages", 0) + 1
                continue
            yield topic, msgtype, log_ns, msg


def _iter_raw(path: Path) -> tuple[Iterator[RawMsg], dict[str, object]]:
    """Messages of a bag and how they were read (meta: reader, truncated)."""
    p, _ = _bag_parts(path)
    if not p.exists():
        raise InputError("no such bag", path=path)
    try:
        msgs = list(_iter_anyreader(p))
        return iter(msgs), {"reader": "rosbags"}
    except Exception as first:  # rosbags raises many types here (even AssertionError)
        reason = (
            f"{type(first).__name__}: {first}"
            if str(first)
            else f"{type(first).__name__} in rosbags' indexed reader"
        )
    try:
        bag = _raw_scan(p)
    except FormatError:
        raise
    except Exception as exc:  # a file broken beyond the record structure
        raise FormatError(
            f"unreadable bag ({reason}; a linear scan failed too: {exc}); " + REPAIR_HINT, path=path
        ) from None
    if not bag.messages:
        raise FormatError(
            f"unreadable bag ({reason}) and a linear scan found no messages; " + REPAIR_HINT,
            path=path,
        )
    if bag.bad_index_records:
        reason = (
            f"its index is malformed: {bag.bad_index_records} index records with a wrong "
            f"length; {REPAIR_HINT}"
        )
    log.warning(
        "%s: rosbags rejected the bag (%s); read %d messages by a linear scan%s",
        path,
        reason,
        len(bag.messages),
        " (the file ends inside a record: data after it is lost)" if bag.truncated else "",
    )
    counts: dict[str, int] = {}
    return _iter_scanned(bag, counts), {
        "counts": counts,
        "reader": "linear-scan",
        "index_error": reason,
        "truncated": bag.truncated,
        "bad_index_records": bag.bad_index_records,
    }


# --------------------------------------------------------------------------- public reading


def _finite_scan(s: LaserScan) -> bool:
    v = (s.t_s, s.angle_min_rad, s.angle_increment_rad, s.range_min_m, s.range_max_m)
    return all(np.isfinite(v)) and s.n_beams > 0


MAX_ABS_IMU = 1e6  # m/s^2, rad/s or tesla: beyond this a value is corrupt, not a motion


def _finite_imu(s: ImuSample) -> bool:
    """A finite stamp; each vector finite and bounded, or all NaN ("not measured", as the
    InterSense head tracker's accel and gyro), and at least one measured."""
    parts = [s.accel_m_s2, s.gyro_rad_s]
    parts += [p for p in (s.mag_t, s.quaternion) if p is not None]
    measured = 0
    for v in parts:
        if np.all(np.isnan(v)):
            continue
        if not np.all(np.isfinite(v) & (np.abs(v) <= MAX_ABS_IMU)):
            return False
        measured += 1
    return bool(np.isfinite(s.t_s)) and measured > 0


def _convert(raw: Iterable[RawMsg], counts: dict[str, int] | None = None) -> Iterator[BagItem]:
    """RawMsg -> BagItem, folding each MagneticField into the Imu of the same stamp.

    With ``counts`` (the readers of one topic), a scan or IMU sample with a non-finite
    stamp, angle or reading (ranges aside: REP 117 gives inf and nan a meaning) is dropped
    and counted in ``counts["non_finite"]``.  Without (iter_bag, the replay), every message
    is passed on as recorded: the session drops and counts corrupt samples itself, as it
    did when they were recorded.
    """
    pending: dict[str, tuple[float, Any]] = {}  # imu topic -> (log time, Imu msg)
    checked = counts is not None
    counts = {} if counts is None else counts

    def bad() -> None:
        counts["non_finite"] = counts.get("non_finite", 0) + 1

    def flush() -> Iterator[BagItem]:
        for topic, (_, msg) in pending.items():
            s = codec.msg_to_imu(msg)
            if not checked or _finite_imu(s):
                yield topic, s.t_s, s
            else:
                bad()
        pending.clear()

    for topic, msgtype, _log_ns, msg in raw:
        if msgtype == codec.MAG_TYPE:
            imu_topic = topic.removesuffix("/mag")
            held = pending.pop(imu_topic, None)
            if held is not None and held[1].header.stamp == msg.header.stamp:
                s = codec.msg_to_imu(held[1], msg)
                if not checked or _finite_imu(s):
                    yield imu_topic, s.t_s, s
                else:
                    bad()
            elif held is not None:
                pending[imu_topic] = held
            continue
        yield from flush()
        if msgtype == codec.IMU_TYPE:
            pending[topic] = (_log_ns, msg)
        elif msgtype == codec.SCAN_TYPE:
            scan = codec.msg_to_scan(msg)
            if not checked or _finite_scan(scan):
                yield topic, scan.t_s, scan
            else:
                bad()
        elif msgtype == codec.TF_TYPE:
            for tf in codec.msg_to_tfs(msg):
                yield topic, tf.t_s, tf
        elif msgtype == codec.POSE_TYPE:
            pose = codec.msg_to_pose(msg)
            yield topic, pose.t_s, pose
        elif msgtype == codec.STRING_TYPE:
            yield topic, _log_ns * 1e-9, codec.msg_to_json(msg)
        elif msgtype == codec.ODOM_TYPE:
            odom = codec.msg_to_odom(msg)
            yield topic, odom.t_s, odom
    yield from flush()


def iter_bag(path: str | Path) -> Iterator[BagItem]:
    """Every known message of a bag: (topic, t_s, LaserScan|ImuSample|TfSample|PoseSample|dict)."""
    raw, _ = _iter_raw(Path(path))
    yield from _convert(raw)


def _pick_topic(path: Path, found: dict[str, int], topic: str | None, kind: str) -> str:
    if topic is not None:
        if topic not in found:
            raise FormatError(
                f"no {kind} messages on topic '{topic}'; {kind} topics here: "
                f"{', '.join(sorted(found)) or 'none'}",
                path=path,
            )
        return topic
    if len(found) != 1:
        what = "no" if not found else "several"
        raise FormatError(
            f"{what} {kind} topics ({', '.join(sorted(found)) or 'none'}); "
            f"choose one with --{'laser' if kind == 'LaserScan' else 'imu'}-topic",
            path=path,
        )
    return next(iter(found))


def _collect(
    path: Path, cls: type, kind: str, topic: str | None, extras: list[BagItem] | None = None
) -> tuple[str, list[Any], dict[str, object]]:
    """One topic's items of type cls; odometry and static transforms go to ``extras``."""
    raw, meta = _iter_raw(path)
    counts: dict[str, int] = meta.setdefault("counts", {})  # type: ignore[assignment]
    by_topic: dict[str, list[Any]] = {}
    for item in _convert(raw, counts):
        if isinstance(item[2], cls):
            by_topic.setdefault(item[0], []).append(item[2])
        elif extras is not None and (
            isinstance(item[2], OdomSample)
            or (isinstance(item[2], TfSample) and item[0] == "/tf_static")
        ):
            extras.append(item)
    chosen = _pick_topic(path, {k: len(v) for k, v in by_topic.items()}, topic, kind)
    items = _increasing(by_topic[chosen], counts)
    if not items:
        raise FormatError(f"no usable {kind} messages on {chosen}", path=path)
    if any(counts.values()):
        log.warning("%s: dropped messages on reading: %s", path, counts)
    return chosen, items, meta


def _increasing(items: list[Any], counts: dict[str, int]) -> list[Any]:
    """Messages whose stamp is later than every earlier one (the rest counted as dropped)."""
    out: list[Any] = []
    for item in items:
        if out and not item.t_s > out[-1].t_s:
            counts["out_of_order"] = counts.get("out_of_order", 0) + 1
            continue
        out.append(item)
    return out


def read_bag_scans(path: str | Path, topic: str | None = None) -> LaserLog:
    """The sensor_msgs/LaserScan messages of one topic (the only one when topic is None).

    The bag's wheel odometry (nav_msgs/Odometry, :mod:`freewalk.logs.odometry`) and the
    laser's mounting on the robot (tf_static) come along in ``odometry`` / ``T_base_laser``.
    """
    from freewalk.logs.odometry import odometry_of_bag

    p = Path(path)
    extras: list[BagItem] = []
    chosen, scans, meta = _collect(p, LaserScan, "LaserScan", topic, extras)
    frame = scans[0].frame_id if scans else "laser"
    odometry, T_base_laser, odo_meta = odometry_of_bag(p, extras, frame)
    return LaserLog(
        scans=scans,
        source=str(p),
        meta={**meta, **odo_meta, "topic": chosen},
        odometry=odometry,
        T_base_laser=T_base_laser,
    )


def read_bag_imu(path: str | Path, topic: str | None = None) -> ImuLog:
    """The sensor_msgs/Imu messages of one topic, with <topic>/mag folded in."""
    p = Path(path)
    chosen, samples, meta = _collect(p, ImuSample, "Imu", topic)
    if len(samples) < 2:
        raise FormatError(
            f"{len(samples)} usable Imu message(s) on {chosen}: at least 2 are needed", path=p
        )
    return ImuLog(
        imu=ImuSeries.from_samples(samples),
        source=str(p),
        format="rosbag",
        meta={**meta, "topic": chosen},
    )


# --------------------------------------------------------------------------- writing


@dataclass
class _ClosedFile:
    """One finished MCAP file of a split bag: its name, time span and message counts."""

    name: str
    start_ns: int
    end_ns: int
    counts: dict[int, int]  # connection id -> messages


class BagWriter:
    """A ROS 2 bag folder (MCAP) written as messages arrive, split into closed files.

    Every ``flush_interval_s`` (and at :meth:`flush`) the MCAP file being written is
    finished -- summary, footer -- renamed ``<name>_<k>.mcap`` and listed in
    metadata.yaml (rewritten atomically), and a new file is begun, as rosbag2's
    ``--max-bag-duration`` does.  So at any moment the folder is a complete rosbag2 bag
    of the closed files: after a SIGKILL, rosbags and every ROS tool read it as it is,
    and only what came after the last split (at most ``flush_interval_s``) is lost.

    Log times: ``log_time_s`` when given (the recorder passes the host receive time), else
    the message's own stamp.  Use as a context manager; leaving the block (also by an
    exception or Ctrl-C) closes the bag with everything written so far.
    """

    def __init__(
        self,
        path: str | Path,
        flush_interval_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        rosbag2 = require("rosbags.rosbag2", "ros")
        self.path = Path(path)
        if self.path.exists():
            raise InputError("exists already; give a new output folder", path=self.path)
        self.flush_interval_s = flush_interval_s
        self._clock = clock
        self._ts = _typestore(False)
        self._w = rosbag2.Writer(  # type: ignore[attr-defined]
            self.path,
            version=9,
            storage_plugin=rosbag2.StoragePlugin.MCAP,  # type: ignore[attr-defined]
        )
        self._w.open()
        self._conns: dict[tuple[str, str], Any] = {}
        self.counts: dict[str, int] = {}
        self.files: list[_ClosedFile] = []
        self._open = _ClosedFile("", 2**63 - 1, 0, {})  # what the open file holds
        self._last_flush = clock()
        self._closed = False
        self._write_metadata()

    # -- context manager
    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- messages
    def write_scan(
        self, topic: str, scan: LaserScan, frame_id: str = "laser", log_time_s: float | None = None
    ) -> None:
        self._write(
            topic,
            codec.SCAN_TYPE,
            codec.scan_to_msg(self._ts, scan, frame_id),
            scan.t_s if log_time_s is None else log_time_s,
        )

    def write_imu(
        self,
        topic: str,
        sample: ImuSample,
        frame_id: str | None = None,
        log_time_s: float | None = None,
    ) -> None:
        imu, mag = codec.imu_to_msgs(self._ts, sample, frame_id)
        t_log = sample.t_s if log_time_s is None else log_time_s
        self._write(topic, codec.IMU_TYPE, imu, t_log)
        if mag is not None:
            self._write(topic.rstrip("/") + "/mag", codec.MAG_TYPE, mag, t_log)

    def write_tf(
        self, t_s: float, parent: str, child: str, T_xyz_q: Sequence[float], topic: str = "/tf"
    ) -> None:
        """T_parent_child as (x, y, z, qw, qx, qy, qz) on /tf (tf2_msgs/TFMessage)."""
        v = np.asarray(T_xyz_q, dtype=float)
        tf = TfSample(t_s, parent, child, v[:3], v[3:7])
        self._write(topic, codec.TF_TYPE, codec.tf_to_msg(self._ts, tf), t_s)

    def write_pose(
        self,
        topic: str,
        t_s: float,
        position_m: Sequence[float],
        quaternion: Sequence[float],
        frame_id: str = "map",
    ) -> None:
        """A geometry_msgs/PoseStamped; quaternion [w, x, y, z]."""
        pose = PoseSample(
            t_s, frame_id, np.asarray(position_m, float), np.asarray(quaternion, float)
        )
        self._write(topic, codec.POSE_TYPE, codec.pose_to_msg(self._ts, pose), t_s)

    def write_json(self, topic: str, t_s: float, data: dict[str, object]) -> None:
        """Run metadata as std_msgs/String holding one JSON object."""
        self._write(topic, codec.STRING_TYPE, codec.json_to_msg(self._ts, data), t_s)

    # -- plumbing
    def _write(self, topic: str, msgtype: str, msg: Any, log_time_s: float) -> None:
        if self._closed:
            raise InputError("bag is closed", path=self.path)
        conn = self._conns.get((topic, msgtype))
        if conn is None:
            conn = self._w.add_connection(topic, msgtype, typestore=self._ts)
            self._conns[(topic, msgtype)] = conn
        data = self._ts.serialize_cdr(msg, msgtype)
        t_ns = max(0, codec.stamp_ns(log_time_s))
        self._w.write(conn, t_ns, data)
        f = self._open
        f.start_ns, f.end_ns = min(f.start_ns, t_ns), max(f.end_ns, t_ns)
        f.counts[conn.id] = f.counts.get(conn.id, 0) + 1
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if self._clock() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def flush(self) -> None:
        """Make everything written so far durable: finish the open file and begin a new one."""
        self._last_flush = self._clock()
        if self._w.storage is None or not self._open.counts:
            return
        self._finish_file()
        from rosbags.rosbag2.enums import CompressionMode
        from rosbags.rosbag2.storage_mcap import McapWriter

        storage = McapWriter(self.path, CompressionMode.NONE)
        for msgtype in dict.fromkeys(c.msgtype for c in self._w.connections):
            storage.add_msgtype(next(c for c in self._w.connections if c.msgtype == msgtype))
        for c in self._w.connections:
            storage.add_connection(c, _qos_text(c))
        self._w.storage = storage
        self._write_metadata()

    def _finish_file(self) -> None:
        """Summary and footer on the open file, fsync, rename it to the next split name."""
        storage = self._w.storage
        storage.close(9, metadata_yaml(self._w, self.files))
        fd = os.open(storage.path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        name = f"{self.path.name}_{len(self.files)}.mcap"
        os.replace(storage.path, self.path / name)
        self._open.name = name
        self.files.append(self._open)
        self._open = _ClosedFile("", 2**63 - 1, 0, {})
        self._w.storage = None

    def _write_metadata(self) -> None:
        from freewalk.logs.atomic import write_text_atomic

        write_text_atomic(self.path / "metadata.yaml", metadata_yaml(self._w, self.files))

    def close(self) -> None:
        """Finish the open file and metadata.yaml; idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._w.storage is None:
            return
        if self._open.counts or not self.files:
            self._finish_file()
        else:  # nothing since the last split: drop the empty file
            live = self._w.storage.path
            self._w.storage.close(9, "")
            live.unlink()
            self._w.storage = None
        self._write_metadata()


def _qos_text(conn: Any) -> str:
    """The offered_qos_profiles text rosbags' Writer gives a connection (format 9)."""
    from io import StringIO

    from rosbags.rosbag2.metadata import dump_qos_v9
    from ruamel.yaml import YAML

    dumped = dump_qos_v9(list(conn.ext.offered_qos_profiles))
    if isinstance(dumped, str):
        return dumped
    out = StringIO()
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    yaml.dump(dumped, out)
    return out.getvalue().strip()


def write_ros1_bag(path: str | Path, items: Iterable[tuple[str, BagObject]]) -> Path:
    """Write (topic, LaserScan | ImuSample | TfSample | OdomSample) items to a ROS 1 bag."""
    rosbag1 = require("rosbags.rosbag1", "ros")
    ts = _typestore(True)
    if codec.TF_TYPE not in ts.types:  # ROS 1 Noetic's store lacks tf2_msgs: add it
        typesys = require("rosbags.typesys", "ros")
        ts.register(
            typesys.get_types_from_msg(  # type: ignore[attr-defined]
                "geometry_msgs/TransformStamped[] transforms", codec.TF_TYPE
            )
        )
    p = Path(path)
    if p.exists():
        raise InputError("exists already", path=p)
    conns: dict[tuple[str, str], Any] = {}
    with rosbag1.Writer(p) as w:  # type: ignore[attr-defined]

        def put(topic: str, msgtype: str, msg: Any, t_s: float) -> None:
            if (topic, msgtype) not in conns:
                conns[(topic, msgtype)] = w.add_connection(topic, msgtype, typestore=ts)
            w.write(
                conns[(topic, msgtype)],
                max(0, codec.stamp_ns(t_s)),
                ts.serialize_ros1(msg, msgtype),
            )

        for topic, obj in items:
            if isinstance(obj, LaserScan):
                put(topic, codec.SCAN_TYPE, codec.scan_to_msg(ts, obj), obj.t_s)
            elif isinstance(obj, ImuSample):
                imu, mag = codec.imu_to_msgs(ts, obj)
                put(topic, codec.IMU_TYPE, imu, obj.t_s)
                if mag is not None:
                    put(topic + "/mag", codec.MAG_TYPE, mag, obj.t_s)
            elif isinstance(obj, TfSample):
                put(topic, codec.TF_TYPE, codec.tf_to_msg(ts, obj), obj.t_s)
            elif isinstance(obj, OdomSample):
                put(topic, codec.ODOM_TYPE, codec.odom_to_msg(ts, obj), obj.t_s)
            else:
                raise InputError(
                    f"write_ros1_bag writes scans, IMU samples, transforms and odometry, "
                    f"not {type(obj).__name__}",
                    path=p,
                )
    return p
