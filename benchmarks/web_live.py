"""The live page against the frame loop: a 60 Hz session at wall-clock pace, with and without
the page (served by the WebSink, shown in a real headless Chromium).

Each condition runs the demo's closed-loop session (court, potential-field, the bag
recorded, ``--realtime``) for the same simulated time and seed. Reported: the loop's
own frame work (p50/p99/max, ``Session.frame_s``), the same plus the time spent in
the extra sinks (the page's ``on_frame``, measured by probe sinks around it), the
updates per second the page received (counted in the page), the updates dropped,
and the load average. Target: >= 10 updates/s and the p99 unchanged.
Writes benchmarks/results/web_live.json (``--quick``: web_live_quick.json).

    .venv/bin/python benchmarks/web_live.py            # 2 x 60 s sessions
    .venv/bin/python benchmarks/web_live.py --quick    # 2 x 15 s
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from freewalk.apps.demo import DemoConfig, run_demo  # noqa: E402
from freewalk.core.pose import VirtualPose  # noqa: E402
from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from freewalk.logs.rooms import load_room  # noqa: E402
from freewalk.runtime.stream import RealtimePacer  # noqa: E402
from freewalk.viz.headless import CHROMIUM, CHROMIUM_ARGS  # noqa: E402
from freewalk.viz.web import web_sink_for  # noqa: E402
from mdtable import md_table  # noqa: E402


class Probe:
    """Two probe sinks around the measured ones: the time from the first's on_events to the
    second's on_frame is what the sinks between them cost the frame."""

    def __init__(self) -> None:
        self.t0 = 0.0
        self.sink_s: list[float] = []

    class Start:
        def __init__(self, probe: Probe) -> None:
            self.p = probe

        def on_events(self, events: object) -> None:
            self.p.t0 = time.perf_counter()

        def on_frame(self, pose: VirtualPose) -> None:
            """Nothing."""

        def close(self) -> None:
            """Nothing."""

    class End:
        def __init__(self, probe: Probe) -> None:
            self.p = probe

        def on_events(self, events: object) -> None:
            """Nothing."""

        def on_frame(self, pose: VirtualPose) -> None:
            self.p.sink_s.append(time.perf_counter() - self.p.t0)

        def close(self) -> None:
            """Nothing."""


def pct(v: list[float] | np.ndarray, q: float) -> float:
    return float(np.percentile(np.asarray(v) * 1e3, q))


def descendants_cpu_s(name_part: str) -> float:
    """CPU seconds (user + system) of this process's descendants whose name contains
    name_part (the browser's processes), from /proc: a cost the load does not inflate."""
    parent: dict[int, int] = {}
    cpu: dict[int, float] = {}
    tick = os.sysconf("SC_CLK_TCK")
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        name = stat[stat.index("(") + 1 : stat.rindex(")")]
        fields = stat[stat.rindex(")") + 2 :].split()
        parent[int(d.name)] = int(fields[1])
        if name_part in name:
            cpu[int(d.name)] = (int(fields[11]) + int(fields[12])) / tick
    me, total = os.getpid(), 0.0
    for pid, c in cpu.items():
        p = pid
        while p > 1 and p != me:
            p = parent.get(p, 0)
        total += c if p == me else 0.0
    return total


def _ms_per_fix(loc: dict[str, Any]) -> float | None:
    n = int(loc.get("ok", 0)) + int(loc.get("failed", 0))
    return 1e3 * float(loc["cpu_s"]) / n if n and "cpu_s" in loc else None


def one(seconds: float, with_page: bool, out: Path) -> dict[str, Any]:
    probe = Probe()
    middle: list[Any] = []
    pw = browser = page = None
    browser_cpu0 = 0.0
    if with_page:
        from playwright.sync_api import sync_playwright

        web = web_sink_for(
            "127.0.0.1:0", load_room("court").segments, out / "map.json", "dissertation"
        )
        middle.append(web)
        pw = sync_playwright().start()
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=list(CHROMIUM_ARGS))
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(web.url)
        page.wait_for_function("window.freewalkPage && window.freewalkPage.connected")
        browser_cpu0 = descendants_cpu_s("chrom")
    sinks = [Probe.Start(probe), *middle, Probe.End(probe), RealtimePacer()]
    cfg = DemoConfig(minutes=seconds / 60.0, mapping_length_m=20.0, seed=0)
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    summary = run_demo(cfg, out, extra_sinks=sinks)
    wall = time.perf_counter() - t0
    load1 = os.getloadavg()
    row: dict[str, Any] = {
        "page": with_page,
        "session_s": seconds,
        "frames": summary["frames"],
        "frame_ms_p50": summary["frame_ms_p50"],
        "frame_ms_p99": summary["frame_ms_p99"],
        "frame_ms_max": summary["frame_ms_max"],
        "frame_cpu_ms_p99": summary["frame_cpu_ms_p99"],
        "extra_sinks_ms_p50": pct(probe.sink_s, 50),
        "extra_sinks_ms_p99": pct(probe.sink_s, 99),
        "extra_sinks_ms_max": pct(probe.sink_s, 100),
        "realtime_factor": summary.get("realtime_factor"),
        # the frames that waited for a late localisation fix, and how long in all
        "localization_waits": summary.get("localization", {}).get("waits"),
        "localization_late": summary.get("localization", {}).get("late"),
        "localization_skipped_busy": summary.get("localization", {}).get("skipped_busy"),
        "localization_frame_wait_s": summary.get("localization", {}).get("frame_wait_s"),
        "localization_cpu_ms_per_fix": _ms_per_fix(summary.get("localization", {})),
        "wall_s_with_mapping": wall,
        "loadavg_before": load0,
        "loadavg_after": load1,
    }
    if with_page and page is not None:
        row["browser_cpu_s_per_session_s"] = (descendants_cpu_s("chrom") - browser_cpu0) / seconds
        shown = int(page.evaluate("window.freewalkPage.count"))
        row["page_updates_shown"] = shown
        row["page_updates_per_s"] = shown / seconds
        row["web_stats"] = middle[0].stats()
        browser.close()  # type: ignore[union-attr]
        pw.stop()  # type: ignore[union-attr]
    return row


def markdown_tables(doc: dict[str, Any]) -> str:
    """The session without and with the page, in Markdown."""
    rows = []
    for r in doc["rows"]:
        ws = r.get("web_stats", {})
        rows.append(
            [
                "yes" if r["page"] else "no",
                f"{r['frame_ms_p50']:.2f} / {r['frame_ms_p99']:.2f} / {r['frame_ms_max']:.1f}",
                f"{r['frame_cpu_ms_p99']:.2f}",
                f"{r['frame_ms_p99'] + r['extra_sinks_ms_p99']:.2f}",
                f"{r.get('page_updates_per_s', float('nan')):.1f}",
                ws.get("web_updates_dropped", "-"),
                _f2(r.get("browser_cpu_s_per_session_s")),
                f"{r['loadavg_before'][0]:.1f}-{r['loadavg_after'][0]:.1f}",
            ]
        )
    head = ["page", "frame wall p50 / p99 / max ms", "CPU p99 ms", "+ sinks p99 ms"]
    return md_table([*head, "updates/s", "dropped", "browser CPU s/s", "load"], rows)


def _f2(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seconds", type=float, default=60.0)
    args = ap.parse_args()
    seconds = 15.0 if args.quick else args.seconds
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for with_page in (False, True):
            rows.append(one(seconds, with_page, Path(tmp) / f"page-{with_page}"))
            print(json.dumps(rows[-1]), flush=True)
    result = {
        "benchmark": "web_live",
        "protocol": "demo session (court, potential-field, bag recorded) at 60 Hz wall-clock pace; "
        "the same seed and length with and without the live page in headless Chromium",
        "rows": rows,
        "target": ">= 10 updates/s on the page; frame p99 unchanged",
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "note": "2 cores shared with other agents' jobs (see the load averages)",
        },
    }
    name = "web_live_quick.json" if args.quick else "web_live.json"
    write_text_atomic(ROOT / "benchmarks/results" / name, json.dumps(result, indent=1) + "\n")
    print(markdown_tables(result))


if __name__ == "__main__":
    main()
