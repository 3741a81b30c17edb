"""Linearity of every reader and decoder: the time to read a 1x and a 10x input.

Each input is synthetic (made here, well formed; the fuzz tests cover malformed ones):
CARMEN FLASER logs, TUM files, map and room JSON (the room's self-intersection check is
the part that was O(n^2)), both IMU CSVs, ROS 1 and ROS 2 bags (indexed, and the
index-free linear scan of a bag cut short), a SCIP scan stream through the Hokuyo
driver's decoder, and GX3-25 packet streams through the MicroStrain decoder, clean and
as pure garbage (the resynchronisation that was quadratic).  The best of ``--repeat``
runs is kept; the ratio t(10x) / t(1x) should be about 10 (below 10 when fixed costs,
such as opening a bag, dominate the 1x input).

    .venv/bin/python benchmarks/readers.py [--quick]

Writes benchmarks/results/readers.json (``--quick``: readers_quick.json, 1x and 10x of a
smaller base).  The machine is shared: the load average is recorded beside the times.
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import os
import shutil
import struct
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from freewalk.core.messages import ImuSample, LaserScan  # noqa: E402
from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from mdtable import md_table  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
XIO_HEADER = (
    "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),"
    "Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)"
)
SC_HEADER = (
    "Time,inertial-1.2:scaledAccelX,inertial-1.2:scaledAccelY,inertial-1.2:scaledAccelZ,"
    "inertial-1.2:scaledGyroX,inertial-1.2:scaledGyroY,inertial-1.2:scaledGyroZ"
)


# ------------------------------------------------------------------------------ inputs
def carmen(tmp: Path, n: int) -> Callable[[], Any]:
    from freewalk.logs.carmen import read_carmen

    beams = " ".join(f"{2.0 + 0.01 * k:.2f}" for k in range(181))
    lines = ["PARAM robot_frontlaser_offset 0.1 nohost 0"]
    lines += [
        f"FLASER 181 {beams} {0.01 * i:.3f} 0 0 0 0 0 {0.1 * i:.3f} h {0.1 * i:.3f}"
        for i in range(n)
    ]
    p = tmp / f"c{n}.log.gz"
    p.write_bytes(gzip.compress(("\n".join(lines) + "\n").encode()))
    return lambda: read_carmen(p)


def tum(tmp: Path, n: int) -> Callable[[], Any]:
    from freewalk.logs.tum import read_tum

    p = tmp / f"t{n}.tum"
    p.write_text("".join(f"{0.01 * i:.3f} {0.1 * i:.3f} 0 0 0 0 0 1\n" for i in range(n)))
    return lambda: read_tum(p)


def map_json(tmp: Path, n: int) -> Callable[[], Any]:
    from freewalk.logs.mapfile import read_map

    segs = [[i, 0.0, i + 0.5, 1.0] for i in range(n)]
    doc = {"format": "freewalk-linemap", "version": 1, "segments": segs, "points": None}
    p = tmp / f"m{n}.json"
    p.write_text(json.dumps(doc))
    return lambda: read_map(p)


def room_json(tmp: Path, n: int) -> Callable[[], Any]:
    from freewalk.logs.rooms import load_room

    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 10 + np.sin(7 * t)
    walls = np.c_[r * np.cos(t), r * np.sin(t)] + 20
    p = tmp / f"r{n}.json"
    p.write_text(json.dumps({"walls": walls.tolist()}))
    return lambda: load_room(str(p))


def xio(tmp: Path, n: int) -> Callable[[], Any]:
    from freewalk.logs.imu_xio import read_xio

    p = tmp / f"x{n}.csv"
    rows = (f"{0.01 * i:.3f},1.5,-2.0,0.5,0.01,0.02,1.0\n" for i in range(n))
    p.write_text(XIO_HEADER + "\n" + "".join(rows))
    return lambda: read_xio(p)


def sensorconnect(tmp: Path, n: int) -> Callable[[], Any]:
    from freewalk.logs.imu_sensorconnect import read_sensorconnect

    p = tmp / f"s{n}.csv"
    rows = (f"{0.005 * i:.4f},0.0,0.0,-1.0,0.01,0.02,0.03\n" for i in range(n))
    p.write_text(SC_HEADER + "\n" + "".join(rows))
    return lambda: read_sensorconnect(p)


def _bag_items(n: int) -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for i in range(n):
        out.append(
            (
                "/scan",
                LaserScan(
                    t_s=1.0 + 0.025 * i,
                    angle_min_rad=-2.0,
                    angle_increment_rad=0.004,
                    ranges_m=np.full(1081, 3.0),
                    range_min_m=0.1,
                    range_max_m=30.0,
                ),
            )
        )
        out += [
            (
                "/imu",
                ImuSample(
                    t_s=1.0 + 0.025 * i + 0.005 * k,
                    accel_m_s2=np.array([0.0, 0.0, 9.8]),
                    gyro_rad_s=np.zeros(3),
                ),
            )
            for k in range(5)
        ]
    return out


def ros1(tmp: Path, n: int) -> Callable[[], Any]:
    from freewalk.logs.rosbag import read_bag_scans, write_ros1_bag

    p = tmp / f"b{n}.bag"
    write_ros1_bag(p, _bag_items(n))
    return lambda: read_bag_scans(p, "/scan")


def ros1_scan(tmp: Path, n: int) -> Callable[[], Any]:
    """The index-free fallback: the bag cut 100 bytes short (no index)."""
    from freewalk.logs.rosbag import read_bag_scans, write_ros1_bag

    p = tmp / f"bc{n}.bag"
    write_ros1_bag(p, _bag_items(n))
    data = p.read_bytes()
    p.write_bytes(data[:-100])  # the index at the end is cut: rosbags refuses the file
    return lambda: read_bag_scans(p, "/scan")


def ros2(tmp: Path, n: int) -> Callable[[], Any]:
    from freewalk.logs.rosbag import BagWriter, read_bag_scans

    p = tmp / f"r2_{n}"
    with BagWriter(p, flush_interval_s=1e9) as w:
        for topic, item in _bag_items(n):
            if isinstance(item, LaserScan):
                w.write_scan(topic, item)
            else:
                w.write_imu(topic, item)
    return lambda: read_bag_scans(p, "/scan")


class _Link:
    def __init__(self, data: bytes) -> None:
        self.data, self.is_open = data, True

    def read(self, timeout_s: float = 0.0) -> bytes:
        data, self.data = self.data, b""
        return data


def scip_stream(tmp: Path, n: int) -> Callable[[], Any]:
    from freewalk.sensors import scip
    from freewalk.sensors.hokuyo import HokuyoConfig, HokuyoDriver, HokuyoInfo

    g = scip.ScanGeometry()
    cmd = scip.md_command(0, 1080, 1, 0, 0)[:-1]
    body = scip.encode_array(g.codes(np.linspace(0.5, 20.0, 1081)), 3)
    data = b"".join(
        cmd
        + b"\n"
        + scip.with_checksum(b"99")
        + b"\n"
        + scip.with_checksum(scip.encode(25 * i % (1 << 24), 4))
        + b"\n"
        + body
        + b"\n"
        for i in range(n)
    )

    def run() -> Any:
        d = HokuyoDriver(HokuyoConfig(port="bench"))
        d.link = _Link(data)  # type: ignore[assignment]
        d.info = HokuyoInfo(port="bench", baudrate=115200)
        scans = d.poll(0.0)
        assert len(scans) == n
        return scans

    return run


def gx3_stream(tmp: Path, n: int) -> Callable[[], Any]:
    from freewalk.sensors import microstrain_protocol as mp
    from freewalk.sensors.microstrain import MicrostrainConfig, MicrostrainDriver

    data = b"".join(
        mp.seal(struct.pack(">B9fI", mp.ACCEL_RATE_MAG, *([0.1] * 9), 62 * i)) for i in range(n)
    )

    def run() -> Any:
        d = MicrostrainDriver(MicrostrainConfig(port="bench"))
        d.link = _Link(data)  # type: ignore[assignment]
        out = d.poll(0.0)
        assert len(out) == n
        return out

    return run


def gx3_garbage(tmp: Path, n: int) -> Callable[[], Any]:
    """n bytes of garbage that keep offering the packet's first byte (the worst case)."""
    from freewalk.sensors import microstrain_protocol as mp
    from freewalk.sensors.serial_link import LinkStats

    rng = np.random.default_rng(0)
    data = bytes(np.where(rng.random(n) < 0.5, mp.ACCEL_RATE_MAG, 7).astype(np.uint8))

    def run() -> Any:
        stats = LinkStats()
        mp.PacketStream(mp.ACCEL_RATE_MAG, stats).feed(data)
        assert stats.garbage_bytes + 43 * stats.checksum_errors >= n - 86
        return stats

    return run


# (name, make, base size, unit)
READERS: list[tuple[str, Callable[[Path, int], Callable[[], Any]], int, str]] = [
    ("CARMEN FLASER (.gz)", carmen, 300, "scans"),
    ("TUM", tum, 3000, "poses"),
    ("map JSON", map_json, 3000, "segments"),
    ("room JSON (self-intersection)", room_json, 1000, "vertices"),
    ("x-io CSV", xio, 5000, "rows"),
    ("SensorConnect CSV", sensorconnect, 5000, "rows"),
    ("ROS 1 bag (indexed)", ros1, 100, "scans + 5 IMU each"),
    ("ROS 1 bag (linear scan)", ros1_scan, 100, "scans + 5 IMU each"),
    ("ROS 2 MCAP bag", ros2, 100, "scans + 5 IMU each"),
    ("SCIP MD stream", scip_stream, 200, "scans of 1081 steps"),
    ("GX3-25 0xCB stream", gx3_stream, 5000, "packets"),
    ("GX3-25 resync over garbage", gx3_garbage, 65536, "bytes"),
]


def best_time(fn: Callable[[], Any], repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def markdown_tables(doc: dict[str, Any]) -> str:
    """Time for the 1x and the 10x input of every reader, in Markdown."""
    rows = [
        [
            r["reader"],
            f"{r['n_1x']} -> {r['n_10x']} {r['unit']}",
            f"{r['t_1x_ms']:.1f}",
            f"{r['t_10x_ms']:.1f}",
            f"{r['ratio']:.1f}",
        ]
        for r in doc["rows"]
    ]
    head = ["reader", "input 1x -> 10x", "1x (ms)", "10x (ms)", "10x / 1x"]
    return (
        md_table(head, rows) + f"\n\nload average {doc['loadavg'][0]:.1f}, best of {doc['repeat']}"
    )


def main() -> None:
    import logging

    logging.getLogger("freewalk").setLevel(logging.ERROR)  # the fallback's warning, each read
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a tenth of the base sizes")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    scale = 0.1 if args.quick else 1.0
    rows: list[dict[str, Any]] = []
    tmp = Path(tempfile.mkdtemp(prefix="freewalk-readers-"))
    try:
        for name, make, base, unit in READERS:
            n1 = max(2, int(base * scale))
            t1 = best_time(make(tmp, n1), args.repeat)
            t10 = best_time(make(tmp, 10 * n1), args.repeat)
            rows.append(
                {
                    "reader": name,
                    "unit": unit,
                    "n_1x": n1,
                    "n_10x": 10 * n1,
                    "t_1x_ms": 1e3 * t1,
                    "t_10x_ms": 1e3 * t10,
                    "ratio": t10 / t1,
                }
            )
            r = rows[-1]
            print(
                f"{name:32s} {n1:>7d} -> {10 * n1:>8d} {unit:22s} "
                f"{r['t_1x_ms']:9.2f} ms {r['t_10x_ms']:10.2f} ms  x{r['ratio']:.1f}",
                flush=True,
            )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result = {
        "benchmark": "readers",
        "quick": args.quick,
        "repeat": args.repeat,
        "loadavg": os.getloadavg(),
        "cpus": os.cpu_count(),
        "note": "machine shared with other jobs; times are the best of --repeat runs",
        "rows": rows,
    }
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / ("readers_quick.json" if args.quick else "readers.json")
    write_text_atomic(path, json.dumps(result, indent=1) + "\n")
    print(f"wrote {path} (load average {result['loadavg'][0]:.1f})")


if __name__ == "__main__":
    main()
