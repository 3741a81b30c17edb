"""One small interface for every recorded source, and a registry picked by file type.

``load_laser_log(path)`` and ``load_imu_log(path)`` look at the file's name (and,
for IMU files, its first lines) and hand it to the reader registered for it.
Readers are imported only when used, so an optional dependency (rosbags) is
needed only for the files that need it.  A reader module is registered here by
name; each reader is ``read(path, topic=None) -> LaserLog | ImuLog``.
"""

from __future__ import annotations

import gzip
import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from freewalk.core.messages import ImuSeries, LaserScan
from freewalk.core.types import FloatArray
from freewalk.errors import FormatError, InputError
from freewalk.geometry.trajectory import Trajectory2D


@dataclass(frozen=True, eq=False)
class LaserLog:
    """Scans from a recording, with the ground-truth scanner poses when the file has them.

    ``ground_truth`` holds T_world_laser at each scan's time (for example a
    CARMEN log's corrected poses), for evaluation only: never an input.
    ``odometry`` is a legal input: T_odom_base of the robot's own odometry (a bag's
    nav_msgs/Odometry, or a walker's foot-IMU dead reckoning) at its own stamps;
    ``T_base_laser`` the laser's mounting on that base (a bag's tf_static; None: unknown).
    """

    scans: list[LaserScan]
    source: str
    ground_truth: Trajectory2D | None = None
    meta: dict[str, object] = field(default_factory=dict)
    odometry: Trajectory2D | None = None
    T_base_laser: FloatArray | None = None


@dataclass(frozen=True, eq=False)
class ImuLog:
    """IMU samples from a recording (FLU, SI), with whatever ground truth it carries."""

    imu: ImuSeries
    source: str
    format: str
    meta: dict[str, object] = field(default_factory=dict)


# (suffixes, "module:function") — the first whose suffix matches the file name wins.
LASER_READERS: list[tuple[tuple[str, ...], str]] = [
    ((".log", ".log.gz", ".clf", ".clf.gz"), "freewalk.logs.carmen:read_carmen"),
    ((".bag", ".mcap", ".db3"), "freewalk.logs.rosbag:read_bag_scans"),
]

# IMU formats: name -> (module:sniff(head_text) -> bool, module:read(path, topic)).
IMU_FORMATS: dict[str, tuple[str, str]] = {
    "sensorconnect": (
        "freewalk.logs.imu_sensorconnect:sniff",
        "freewalk.logs.imu_sensorconnect:read_sensorconnect",
    ),
    "xio": ("freewalk.logs.imu_xio:sniff", "freewalk.logs.imu_xio:read_xio"),
    "pyshoe": ("freewalk.logs.imu_pyshoe:sniff", "freewalk.logs.imu_pyshoe:read_pyshoe"),
}
IMU_BAG_READER = "freewalk.logs.rosbag:read_bag_imu"
BAG_SUFFIXES = (".bag", ".mcap", ".db3")


def _resolve(ref: str) -> Callable[..., object]:
    module, _, name = ref.partition(":")
    fn = getattr(importlib.import_module(module), name)
    assert callable(fn)
    return fn


def is_bag(path: Path) -> bool:
    """A ROS 1 bag, a ROS 2 bag file, or a ROS 2 bag folder (metadata.yaml inside)."""
    if path.name.endswith(BAG_SUFFIXES):
        return True
    return path.is_dir() and (path / "metadata.yaml").is_file()


def load_laser_log(path: str | Path, topic: str | None = None) -> LaserLog:
    """Read the scans of a CARMEN log or a ROS bag."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such file", path=p)
    if p.is_dir() and is_bag(p):
        return _resolve(LASER_READERS[1][1])(p, topic)  # type: ignore[return-value]
    for suffixes, ref in LASER_READERS:
        if p.name.lower().endswith(suffixes):
            return _resolve(ref)(p, topic)  # type: ignore[return-value]
    raise FormatError(
        "unknown laser log type: expected a CARMEN log (.log, .log.gz, .clf) "
        "or a ROS bag (.bag, .mcap, a rosbag2 folder)",
        path=p,
    )


def read_head_text(path: Path, n_bytes: int = 8192) -> str:
    """The first bytes of a (possibly gzipped) text file, decoded leniently."""
    opener = gzip.open if path.name.endswith(".gz") else open
    try:
        with opener(path, "rb") as fh:
            return fh.read(n_bytes).decode("utf-8", errors="replace")
    except (OSError, EOFError) as exc:
        raise InputError(f"cannot read ({exc})", path=path) from exc


def detect_imu_format(path: str | Path) -> str:
    """The IMU format name of a file, from its header."""
    p = Path(path)
    if is_bag(p):
        return "rosbag"
    head = read_head_text(p)
    for name, (sniff, _) in IMU_FORMATS.items():
        if _resolve(sniff)(head):
            return name
    raise FormatError(
        "unknown IMU file format (not SensorConnect CSV, xio CSV, a PyShoe .mat walk "
        "or a ROS bag); "
        f"give --format one of {', '.join([*IMU_FORMATS, 'rosbag'])}",
        path=p,
    )


def load_imu_log(path: str | Path, fmt: str | None = None, topic: str | None = None) -> ImuLog:
    """Read an IMU recording; the format is detected from the header when not given."""
    p = Path(path)
    if not p.exists():
        raise InputError("no such file", path=p)
    name = fmt or detect_imu_format(p)
    if name == "rosbag":
        return _resolve(IMU_BAG_READER)(p, topic)  # type: ignore[return-value]
    if name not in IMU_FORMATS:
        raise FormatError(
            f"unknown IMU format '{name}'; choose one of {', '.join([*IMU_FORMATS, 'rosbag'])}",
            path=p,
        )
    return _resolve(IMU_FORMATS[name][1])(p, topic)  # type: ignore[return-value]
