"""Resets in the running system against the ideal-motion benchmark, on enough walking to tell.

``benchmarks/runtime.py`` runs each controller for 60 s (3-7 resets), where one reset more
or less is 15-35 %: its closed-loop / ideal comparison cannot judge the 15 % band. Here
each controller walks several seeded sessions of several minutes in square-10 (where
resets happen) through the whole chain (``runtime.closed_loop``: synthesized IMUs and
scans, locomotion, localisation, the controller, resets), and the ideal-motion run
(``freewalk.sim.rdw``, the redirection benchmark's protocol) walks the same virtual path,
cut to the virtual distance the closed loop covered. Reported per controller: resets and
virtual metres summed over the seeds both ways, resets per 100 m both ways, their ratio
with a 95 % interval (bootstrap over the seeds), and whether the ratio is within 15 %.

    .venv/bin/python benchmarks/runtime_resets.py          # 4 controllers x 3 seeds x 3 min
    .venv/bin/python benchmarks/runtime_resets.py --quick  # 2 controllers, 1 seed, 0.5 min
    .venv/bin/python benchmarks/runtime_resets.py --controllers s2c --seeds 5 --minutes 5
    .venv/bin/python benchmarks/runtime_resets.py --controllers lookahead --merge  # one anew

Writes benchmarks/results/runtime_resets.json (``--quick``: runtime_resets_quick.json).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))

from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from freewalk.redirect.registry import CONTROLLERS  # noqa: E402
from freewalk.runtime.spec import SessionSpec  # noqa: E402
from mdtable import md_table  # noqa: E402
from runtime import closed_loop  # noqa: E402

RESULTS = ROOT / "results"
DEFAULT_CONTROLLERS = ("s2c", "apf-messinger", "potential-field", "lookahead")
BAND = 0.15


def ratio_interval(rows: list[dict[str, Any]], n_boot: int = 2000) -> tuple[float, float, float]:
    """(ratio of the pooled resets per 100 m, closed / ideal, and its 95 % bootstrap interval
    over the seeds); nan where the ideal runs never reset."""
    c = np.array([[r["resets"], r["virtual_distance_m"]] for r in rows], dtype=float)
    i = np.array([[r["ideal"]["resets"], r["ideal"]["virtual_distance_m"]] for r in rows])

    def ratio(idx: np.ndarray) -> float:
        ci, ii = c[idx].sum(axis=0), i[idx].sum(axis=0)
        return float((ci[0] / ci[1]) / (ii[0] / ii[1])) if ii[0] > 0 else float("nan")

    whole = ratio(np.arange(len(rows)))
    rng = np.random.default_rng(0)
    boots = [ratio(rng.integers(0, len(rows), len(rows))) for _ in range(n_boot)]
    boots = [b for b in boots if np.isfinite(b)]
    if len(rows) < 2 or not boots:
        return whole, float("nan"), float("nan")
    return whole, float(np.percentile(boots, 2.5)), float(np.percentile(boots, 97.5))


def run(controllers: tuple[str, ...], seeds: tuple[int, ...], minutes: float) -> dict[str, Any]:
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    delay = SessionSpec().latency_frames
    rows = []
    for c in controllers:
        for seed in seeds:
            r = closed_loop(("square-10", c, "imperceptible", "stride", seed, minutes, delay))
            rows.append(r)
            if r.get("skipped"):
                print(f"  {c} seed {seed}: skipped ({r['skipped']})", flush=True)
                continue
            print(
                f"  {c} seed {seed}: {r['resets']} resets in {r['virtual_distance_m']:.0f} m "
                f"(ideal {r['ideal']['resets']} in {r['ideal']['virtual_distance_m']:.0f} m), "
                f"{r['elapsed_s']:.0f} s",
                flush=True,
            )
    return {
        "benchmark": "closed-loop resets against the ideal-motion run",
        "room": "square-10",
        "limits": "imperceptible",
        "seeds": list(seeds),
        "minutes": minutes,
        "band": BAND,
        "elapsed_s": time.perf_counter() - t0,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "measured_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "runs": rows,
    }


def markdown_tables(doc: dict[str, Any]) -> str:
    """One row per controller: resets and metres both ways, the ratio, within the band."""
    out = []
    names = list(dict.fromkeys(r["controller"] for r in doc["runs"]))
    for c in names:
        rows = [r for r in doc["runs"] if r["controller"] == c and not r.get("skipped")]
        if not rows:
            out.append([c, "skipped", "", "", "", ""])
            continue
        rc, mc = sum(r["resets"] for r in rows), sum(r["virtual_distance_m"] for r in rows)
        ri = sum(r["ideal"]["resets"] for r in rows)
        mi = sum(r["ideal"]["virtual_distance_m"] for r in rows)
        ratio, lo, hi = ratio_interval(rows)
        within = "yes" if abs(ratio - 1.0) <= doc["band"] else "no"
        viol = sum(int(r["limit_violations"]) for r in rows)
        out.append(
            [
                c,
                f"{rc} in {mc:.0f} m / {ri} in {mi:.0f} m",
                f"{100 * rc / mc:.2f} / {100 * ri / mi:.2f}",
                f"{ratio:.2f} [{lo:.2f}, {hi:.2f}]",
                within,
                str(viol),
            ]
        )
    head = [
        "controller",
        "resets closed / ideal (over the seeds)",
        "per 100 m closed / ideal",
        "ratio [95 % CI over seeds]",
        f"within {100 * doc['band']:.0f} %",
        "limit violations",
    ]
    lb, la = doc["load_average_before"], doc["load_average_after"]
    return (
        md_table(head, out)
        + f"\n\nsquare-10, imperceptible limits, seeds {doc['seeds']}, {doc['minutes']:g} min "
        f"sessions, measured {doc['measured_at']}, load average {lb[0]:.1f} -> {la[0]:.1f}"
        + (
            f" (the other controllers' rows kept from the run of {doc['merged_from']})"
            if doc.get("merged_from")
            else ""
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 controllers, 1 seed, 0.5 min")
    parser.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS))
    parser.add_argument("--seeds", type=int, default=3, help="seeds 1..N (default 3)")
    parser.add_argument("--minutes", type=float, default=3.0, help="per session (default 3)")
    parser.add_argument("--table", action="store_true", help="print the last run's table")
    parser.add_argument(
        "--merge", action="store_true", help="keep the last file's rows of other controllers"
    )
    args = parser.parse_args()
    out = RESULTS / ("runtime_resets_quick.json" if args.quick else "runtime_resets.json")
    if args.table:
        print(markdown_tables(json.loads(out.read_text())))
        return
    controllers = tuple(c for c in args.controllers.split(",") if c)
    bad = [c for c in controllers if c not in CONTROLLERS]
    if bad:
        parser.error(f"--controllers: {', '.join(bad)} not among {', '.join(CONTROLLERS)}")
    if args.seeds < 1 or not args.minutes > 0:
        parser.error("--seeds must be >= 1 and --minutes > 0")
    if args.quick:
        doc = run(controllers[:2], (1,), 0.5)
    else:
        doc = run(controllers, tuple(range(1, args.seeds + 1)), args.minutes)
    if args.merge and out.exists():
        last = json.loads(out.read_text())
        kept = [r for r in last["runs"] if r["controller"] not in controllers]
        doc["runs"] = kept + doc["runs"]
        doc["merged_from"] = last.get("measured_at")
    write_text_atomic(out, json.dumps(doc, indent=1, default=float) + "\n")
    print(markdown_tables(doc))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
