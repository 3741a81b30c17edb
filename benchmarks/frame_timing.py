"""The frame loop's time at wall-clock pace, per controller: what a live session costs a frame.

Each controller runs one closed-loop session (the same chain as ``benchmarks/runtime.py``:
synthesized foot IMU, head IMU and 1081-beam laser, locomotion, localisation of every scan
in its own process, the controller, resets) held to the wall clock at 60 Hz by the
``RealtimePacer``, as ``freewalk live`` and ``--realtime`` runs are: so the loop never
waits for a localisation fix, and what is measured is the frame's own work
(``Session.frame_s``), one session at a time.

Reported per controller: frame wall time p50 / p99 / max, frame CPU p99, the frames over
the 2 ms budget and why (``preempted``: the scheduler gave the core away during it, the
machine's load; ``waited for a fix``: never at wall-clock pace, so any is a fault;
``blocked``: it waited on a lock, the interpreter lock or I/O; ``own``: none of these),
the wall p99 of the frames that were not preempted, and the load average before
and after. Target (the whole chain's issue): wall p99 <= 2 ms for every controller on an
otherwise idle core; read the load column first.

    .venv/bin/python benchmarks/frame_timing.py              # every controller, square-10, 20 s
    .venv/bin/python benchmarks/frame_timing.py --quick      # two controllers, 5 s
    .venv/bin/python benchmarks/frame_timing.py --rooms square-10,court --seconds 30

SRL runs when ``FREEWALK_SRL_MODELS`` names OpenRDW's networks (else its row says why).
Writes benchmarks/results/frame_timing.json (``--quick``: frame_timing_quick.json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from freewalk.logs.rooms import load_room  # noqa: E402
from freewalk.redirect.registry import CONTROLLERS  # noqa: E402
from freewalk.runtime.spec import SessionSpec  # noqa: E402
from mdtable import md_table  # noqa: E402
from runtime import closed_loop  # noqa: E402

RESULTS = ROOT / "results"
BUDGET_MS = 2.0


def paced_session(room: str, controller: str, seconds: float, seed: int = 1) -> dict[str, Any]:
    """One closed-loop session at wall-clock pace (``benchmarks/runtime.py``'s, paced);
    its frame-time figures."""
    delay = SessionSpec().latency_frames  # what a session uses unless told
    task = (room, controller, "imperceptible", "stride", seed, seconds / 60.0, delay)
    r = closed_loop(task, paced=True, ideal_too=False)
    head = {"room": room, "controller": controller, "seconds": seconds}
    if r.get("skipped"):
        return {**head, "skipped": r["skipped"]}
    keys = ("frames", "frame_ms_p50", "frame_ms_p99", "frame_ms_max", "frame_cpu_ms_p99")
    keys += ("frames_over_budget", "frame_ms_p99_not_preempted", "elapsed_s", "load_average")
    loc = r.get("localization") or {}
    return {
        **head,
        **{k: r[k] for k in keys},
        "localization": {k: loc.get(k) for k in ("ok", "failed", "waits", "late", "skipped_busy")},
    }


def run(rooms: tuple[str, ...], controllers: tuple[str, ...], seconds: float) -> dict[str, Any]:
    load_before = os.getloadavg()
    rows = []
    for room in rooms:
        for c in controllers:
            row = paced_session(room, c, seconds)
            rows.append(row)
            if row.get("skipped"):
                print(f"  {room} {c}: skipped ({row['skipped']})", flush=True)
            else:
                print(
                    f"  {room} {c}: p99 {row['frame_ms_p99']:.2f} ms, "
                    f"load {row['load_average'][0]:.2f}",
                    flush=True,
                )
    return {
        "benchmark": "frame timing at wall-clock pace",
        "seconds": seconds,
        "budget_ms": BUDGET_MS,
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_average_before": load_before,
            "load_average_after": os.getloadavg(),
        },
        "measured_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "runs": rows,
    }


def _f(v: Any, digits: int = 3) -> str:
    return "-" if v is None else f"{v:.{digits}g}" if isinstance(v, float) else str(v)


def markdown_tables(doc: dict[str, Any]) -> str:
    """One row per session: the frame times, the slow frames by cause, the load."""
    rows = []
    for r in doc["runs"]:
        if r.get("skipped"):
            rows.append([r["room"], r["controller"], f"skipped: {r['skipped']}"] + [""] * 5)
            continue
        o = r["frames_over_budget"]
        loc = r["localization"]
        rows.append(
            [
                r["room"],
                r["controller"],
                f"{_f(r['frame_ms_p50'])} / **{_f(r['frame_ms_p99'])}** / {_f(r['frame_ms_max'])}",
                _f(r["frame_cpu_ms_p99"]),
                f"{o['total']} of {r['frames']}: {o['preempted']} / {o['waited_for_fix']} / "
                f"{o['blocked']} / {o['own']}",
                _f(r["frame_ms_p99_not_preempted"]),
                f"{loc.get('ok')}, {loc.get('late')} late, {loc.get('waits')} waits",
                " -> ".join(_f(v, 2) for v in r["load_average"]),
            ]
        )
    head = [
        "room",
        "controller",
        "frame wall ms p50 / p99 / max",
        "CPU p99 ms",
        f"frames > {doc['budget_ms']:g} ms: preempted / waited for a fix / blocked / own",
        "wall p99 not preempted ms",
        "fixes",
        "load",
    ]
    m = doc["machine"]
    return (
        md_table(head, rows)
        + f"\n\n{doc['seconds']:g} s per session at 60 Hz, one at a time, measured "
        f"{doc['measured_at']}; load average before / after: "
        f"{[round(v, 2) for v in m['load_average_before']]} / "
        f"{[round(v, 2) for v in m['load_average_after']]}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two controllers, 5 s")
    parser.add_argument("--rooms", default="square-10", help="comma-separated rooms")
    parser.add_argument("--controllers", default="", help="comma-separated (default: all)")
    parser.add_argument("--seconds", type=float, default=20.0, help="per session (default 20)")
    parser.add_argument("--table", action="store_true", help="print the last run's table")
    args = parser.parse_args()
    out = RESULTS / ("frame_timing_quick.json" if args.quick else "frame_timing.json")
    if args.table:
        print(markdown_tables(json.loads(out.read_text())))
        return
    controllers = tuple(c for c in args.controllers.split(",") if c) or tuple(CONTROLLERS)
    bad = [c for c in controllers if c not in CONTROLLERS]
    if bad:
        parser.error(f"--controllers: {', '.join(bad)} not among {', '.join(CONTROLLERS)}")
    if args.quick:
        controllers, seconds = controllers[:2] if args.controllers else ("none", "s2c"), 5.0
    else:
        seconds = args.seconds
    rooms = tuple(r for r in args.rooms.split(",") if r)
    for r in rooms:
        load_room(r)  # a bad name fails before the first session
    doc = run(rooms, controllers, seconds)
    write_text_atomic(out, json.dumps(doc, indent=2, default=float) + "\n")
    print(markdown_tables(doc))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
