"""Benchmark of the serial drivers against the pty emulators.

Target: the drivers keep up with 40 Hz x 1081 beams (Hokuyo, SCIP 2.0 MD, 3-char ranges) and
with 1 kHz IMU packets (3DM-GX3-25, 0xCB, 43 bytes), each using <= 5% of a core.

Method: each emulator runs in its own process (``freewalk emulate``), so only the driver's
work is measured here: this process has no threads, and its CPU time (time.process_time:
user + system) over a wall-clock window is the driver's share of a core.  The driver loop is
the one ``freewalk record`` uses: wait for input with select, read what is there, decode; with
a minimum wake-up period (0 ms = wake on every byte that arrives; 5 ms = the default of the
drivers' ``scans()`` / ``samples()`` and of ``record``, which lets bytes gather into fewer,
larger reads).  "Keeps up" = the received rate is >= 98% of the
emulator's rate with nothing dropped.  Side by side on the same stream: the SCIP decoder as
vectorised numpy (ours) vs a per-character pure-Python loop (as simple drivers do), per scan.
Finally the whole ``record`` pipeline (both devices + MCAP writing) is measured the same way.

Usage: .venv/bin/python benchmarks/drivers.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import select
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from freewalk.apps.record import RecordConfig, record  # noqa: E402
from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from freewalk.sensors import scip  # noqa: E402
from freewalk.sensors.hokuyo import HokuyoConfig, HokuyoDriver  # noqa: E402
from freewalk.sensors.microstrain import MicrostrainConfig, MicrostrainDriver  # noqa: E402

TARGET_CPU_PCT = 5.0


def _emulator(kind: str, link: Path) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "from freewalk.cli import main; main()",
            "emulate",
            kind,
            "--link",
            str(link),
        ],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO / "src")},
    )
    assert proc.stdout is not None
    proc.stdout.readline()  # the pty path: the emulator is serving
    return proc


def _drive(driver: Any, seconds: float, min_period_s: float) -> dict[str, float]:
    """Run one driver thread-less for `seconds`; its CPU share and received rate."""
    driver.open()
    for _ in range(3):
        driver.poll(0.1)  # settle: the stream has started
    n, fd = 0, driver.fileno()
    c0, w0 = time.process_time(), time.monotonic()
    last = w0
    while (now := time.monotonic()) - w0 < seconds:
        if now - last < min_period_s:
            time.sleep(min_period_s - (now - last))
        last = time.monotonic()
        select.select([fd], [], [], 0.2)
        n += len(driver.poll(0.0))
    cpu, wall = time.process_time() - c0, time.monotonic() - w0
    stats = driver.stats.as_dict()
    driver.close()
    dropped = sum(v for k, v in stats.items() if k not in ("packets", "reconnects"))
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "cpu_pct_of_core": 100.0 * cpu / wall,
        "received": n,
        "rate_hz": n / wall,
        "dropped": dropped,
    }


def _py_decode(data: bytes, n_chars: int) -> list[int]:
    """The per-character reference decoder (the peer)."""
    out = []
    for i in range(0, len(data), n_chars):
        v = 0
        for c in data[i : i + n_chars]:
            v = (v << 6) | (c - 0x30)
        out.append(v)
    return out


def _decode_peers(repeats: int) -> dict[str, float]:
    rng = np.random.default_rng(0)
    codes = rng.integers(100, 30000, 1081)
    lines = scip.encode_array(codes, 3).rstrip(b"\n").split(b"\n")
    payload = scip.data_payload(lines)
    assert list(scip.decode_array(payload, 3)) == _py_decode(payload, 3) == list(codes)
    res = {}
    for name, fn in (
        ("numpy (ours)", lambda: scip.decode_array(scip.data_payload(lines), 3)),
        ("pure Python", lambda: _py_decode(scip.data_payload(lines), 3)),
    ):
        t0 = time.process_time()
        for _ in range(repeats):
            fn()
        res[name] = 1e6 * (time.process_time() - t0) / repeats
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 s per run instead of 10 s")
    args = ap.parse_args()
    seconds = 3.0 if args.quick else 10.0
    load0 = os.getloadavg()
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        hok_link, ms_link = Path(tmp) / "ttyHOKUYO", Path(tmp) / "ttyGX3"
        procs = [_emulator("hokuyo", hok_link), _emulator("microstrain", ms_link)]
        try:
            for period in (0.0, 0.005):
                r = _drive(HokuyoDriver(HokuyoConfig(port=str(hok_link))), seconds, period)
                rows.append(
                    {
                        "driver": "hokuyo",
                        "stream": "40 Hz x 1081 beams",
                        "target_hz": 40.0,
                        "min_period_ms": 1000 * period,
                        **r,
                    }
                )
                r = _drive(MicrostrainDriver(MicrostrainConfig(port=str(ms_link))), seconds, period)
                rows.append(
                    {
                        "driver": "microstrain",
                        "stream": "1 kHz 0xCB packets",
                        "target_hz": 1000.0,
                        "min_period_ms": 1000 * period,
                        **r,
                    }
                )
            c0, w0 = time.process_time(), time.monotonic()
            res = record(
                RecordConfig(
                    out=Path(tmp) / "run",
                    laser=str(hok_link),
                    foot_imu=str(ms_link),
                    duration_s=seconds,
                )
            )
            cpu, wall = time.process_time() - c0, time.monotonic() - w0
            rec = {
                "wall_s": wall,
                "cpu_s": cpu,
                "cpu_pct_of_core": 100 * cpu / wall,
                "scans": res.counts.get("/scan", 0),
                "imu": res.counts.get("/imu/foot", 0),
                "stopped_by": res.stopped_by,
            }
        finally:
            for p in procs:
                p.terminate()
                p.wait(timeout=10)
    for r in rows:
        r["keeps_up"] = bool(r["rate_hz"] >= 0.98 * r["target_hz"] and r["dropped"] == 0)
        r["meets_cpu_target"] = bool(r["cpu_pct_of_core"] <= TARGET_CPU_PCT)
    decode = _decode_peers(50 if args.quick else 300)

    print(
        f"\nDriver CPU against the pty emulators ({seconds:g} s per run; target <= "
        f"{TARGET_CPU_PCT:g}% of a core)"
    )
    print(
        f"{'driver':<12} {'stream':<20} {'wake':>7} {'rate Hz':>9} {'dropped':>8} "
        f"{'CPU %core':>10} {'keeps up':>9} {'<=5%':>5}"
    )
    for r in rows:
        up, cpu_ok = ("yes" if r[k] else "NO" for k in ("keeps_up", "meets_cpu_target"))
        print(
            f"{r['driver']:<12} {r['stream']:<20} {r['min_period_ms']:>5.0f}ms "
            f"{r['rate_hz']:>9.1f} {r['dropped']:>8d} {r['cpu_pct_of_core']:>10.2f} "
            f"{up:>9} {cpu_ok:>5}"
        )
    print(
        f"\nrecord (both devices + MCAP bag): {rec['cpu_pct_of_core']:.1f}% of a core, "
        f"{rec['scans']} scans + {rec['imu']} IMU samples in {rec['wall_s']:.1f} s"
    )
    print("\nSCIP decode of one 1081-beam scan (checksums + 3-char values), us CPU:")
    for name, us in decode.items():
        print(f"  {name:<14} {us:8.1f}")
    load1 = os.getloadavg()
    out = {
        "benchmark": "drivers",
        "quick": args.quick,
        "seconds_per_run": seconds,
        "target_cpu_pct_of_core": TARGET_CPU_PCT,
        "drivers": rows,
        "record": rec,
        "scip_decode_us_per_scan": decode,
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "loadavg_start": load0,
            "loadavg_end": load1,
            "note": "2 cores shared with other processes (other helpers' tests and "
            "benchmarks) while this ran; the emulators run in their own "
            "processes and are not counted",
        },
    }
    name = "drivers_quick.json" if args.quick else "drivers.json"  # quick runs: ignored by git
    path = REPO / "benchmarks" / "results" / name
    write_text_atomic(path, json.dumps(out, indent=2) + "\n")
    print(f"\nwrote {path.relative_to(REPO)}")


if __name__ == "__main__":
    main()
