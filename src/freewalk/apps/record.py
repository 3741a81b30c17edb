"""Record the live sensors into a ROS 2 bag (MCAP): /scan, /imu/foot, /imu/head.

One select loop serves every device (no threads): the Hokuyo (SCIP 2.0) on ``laser``, a
MicroStrain 3DM-GX3-25 on ``foot_imu`` and on ``head_imu`` (or the InterSense library when
``head_imu == "isense"``, polled at its rate).  Each message is written as it is decoded, with
the device's own time stamp (mapped onto the host clock by each driver) in its header and the
host receive time as the bag's log time.  The bag is flushed every ``flush_interval_s``
(:class:`freewalk.logs.rosbag.BagWriter`); the recording ends at ``duration_s``, on Ctrl-C, on
``stop`` being set, or when a device is unplugged (then ``stopped_by`` names it) — in every
case the bag is closed with everything received.

Bag layout (REP 103): /scan sensor_msgs/LaserScan (frame laser), /imu/foot and /imu/head
sensor_msgs/Imu (frames foot_imu, head_imu; FLU, m/s^2, rad/s; head orientation in ENU), their
sensor_msgs/MagneticField on /imu/foot/mag and /imu/head/mag, and the devices' identities as
JSON (std_msgs/String) on /freewalk/devices.
"""

from __future__ import annotations

import select
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from freewalk.errors import ConfigError, DeviceError
from freewalk.logs.rosbag import BagWriter
from freewalk.logsetup import get_logger
from freewalk.sensors.hokuyo import HokuyoConfig, HokuyoDriver
from freewalk.sensors.isense import IsenseConfig, IsenseTracker
from freewalk.sensors.microstrain import MicrostrainConfig, MicrostrainDriver

log = get_logger(__name__)
ProgressFn = Callable[[int, int], None]
MIN_PERIOD_S = 0.005  # at most 200 wake-ups per second


@dataclass(frozen=True)
class RecordConfig:
    """What to record; rates default to the devices' maxima (40 Hz laser, 1 kHz foot IMU)."""

    out: Path
    laser: str | None = None
    foot_imu: str | None = None
    head_imu: str | None = None  # a serial port (3DM-GX3) or "isense"
    duration_s: float | None = None
    foot_rate_hz: float = 1000.0
    head_rate_hz: float = 100.0
    flush_interval_s: float = 1.0


@dataclass
class RecordResult:
    out: Path
    duration_s: float
    counts: dict[str, int]
    stopped_by: str
    device_stats: dict[str, dict[str, int]] = field(default_factory=dict)


@dataclass
class _Source:
    topic: str
    name: str
    driver: Any
    kind: str  # "scan" | "imu" | "isense"


def _open_sources(c: RecordConfig) -> list[_Source]:
    sources: list[_Source] = []
    try:
        if c.laser:
            d: Any = HokuyoDriver(HokuyoConfig(port=c.laser, reconnect=False))
            d.open()
            sources.append(_Source("/scan", "laser", d, "scan"))
        if c.foot_imu:
            d = MicrostrainDriver(
                MicrostrainConfig(
                    port=c.foot_imu, rate_hz=c.foot_rate_hz, reconnect=False, frame_id="foot_imu"
                )
            )
            d.open()
            sources.append(_Source("/imu/foot", "foot_imu", d, "imu"))
        if c.head_imu == "isense":
            t = IsenseTracker(IsenseConfig(frame_id="head_imu"))
            t.open()
            sources.append(_Source("/imu/head", "head_imu", t, "isense"))
        elif c.head_imu:
            d = MicrostrainDriver(
                MicrostrainConfig(
                    port=c.head_imu,
                    rate_hz=c.head_rate_hz,
                    orientation=True,
                    reconnect=False,
                    frame_id="head_imu",
                )
            )
            d.open()
            sources.append(_Source("/imu/head", "head_imu", d, "imu"))
    except BaseException:
        for s in sources:
            s.driver.close()
        raise
    return sources


def _identity(s: _Source) -> dict[str, object]:
    info = getattr(s.driver, "info", None)
    out: dict[str, object] = {"topic": s.topic, "port": getattr(s.driver.config, "port", "isense")}
    if info is not None:
        out.update({k: v for k, v in vars(info).items() if isinstance(v, str | int | float | dict)})
    return out


def record(
    config: RecordConfig, stop: threading.Event | None = None, progress: ProgressFn | None = None
) -> RecordResult:
    """Record until duration, Ctrl-C, ``stop`` or an unplug; the bag is always closed."""
    if not (config.laser or config.foot_imu or config.head_imu):
        raise ConfigError("nothing to record: give --laser, --foot-imu and/or --head-imu")
    if config.out.exists():
        raise ConfigError(f"{config.out} exists already; give a new --out")
    sources = _open_sources(config)
    stop = stop or threading.Event()
    t0 = time.monotonic()
    stopped_by = "duration"
    try:
        with BagWriter(config.out, flush_interval_s=config.flush_interval_s) as bag:
            bag.write_json(
                "/freewalk/devices", time.time(), {"devices": [_identity(s) for s in sources]}
            )
            stopped_by = _loop(sources, bag, config, stop, t0, progress)
            counts = dict(bag.counts)
    finally:
        for s in sources:
            s.driver.close()
    return RecordResult(
        out=config.out,
        duration_s=time.monotonic() - t0,
        counts=counts,
        stopped_by=stopped_by,
        device_stats={
            s.name: s.driver.stats.as_dict() for s in sources if hasattr(s.driver, "stats")
        },
    )


def _loop(
    sources: list[_Source],
    bag: BagWriter,
    c: RecordConfig,
    stop: threading.Event,
    t0: float,
    progress: ProgressFn | None,
) -> str:
    serial = {s.driver.fileno(): s for s in sources if s.kind != "isense"}
    polled = [s for s in sources if s.kind == "isense"]
    period = 1.0 / 180.0 if polled else 0.2
    last_flush = last_wake = time.monotonic()
    try:
        while not stop.is_set():
            now = time.monotonic()
            if c.duration_s is not None and now - t0 >= c.duration_s:
                return "duration"
            if now - last_wake < MIN_PERIOD_S:  # let bytes gather: fewer, larger reads
                time.sleep(MIN_PERIOD_S - (now - last_wake))
            last_wake = time.monotonic()
            ready, _, _ = select.select(list(serial), [], [], period)
            for fd in ready:
                s = serial[fd]
                for msg in s.driver.poll(0.0):
                    _write(bag, s, msg)
            for s in polled:
                sample = s.driver.read()
                if sample is not None:
                    _write(bag, s, sample)
            if now - last_flush >= c.flush_interval_s:
                bag.flush()  # also when no message arrived since the last one
                last_flush = now
                if progress is not None:
                    progress(int(now - t0), int(c.duration_s or 0))
        return "stop requested (Ctrl-C or SIGTERM)"
    except KeyboardInterrupt:
        return "interrupt"
    except DeviceError as exc:
        log.warning("recording stopped: %s", exc)
        return f"device lost: {exc}"


def _write(bag: BagWriter, s: _Source, msg: Any) -> None:
    t_recv = time.time()
    if s.kind == "scan":
        bag.write_scan(s.topic, msg, frame_id="laser", log_time_s=t_recv)
    else:
        bag.write_imu(s.topic, msg, frame_id=s.name, log_time_s=t_recv)
