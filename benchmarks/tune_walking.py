"""How the smooth walking's settings were chosen: on training walks, reported on others.

Candidates (``freewalk.locomotion.smooth.SmoothConfig``): the foot alone or the foot with
the head's acceleration, and how far past a footprint the body may go before the next
toe-off (``stop_lead``).  Each is scored on the TRAINING walks only -- the synthetic walks
of ``freewalk.sim.imu_walks`` (random, mixed-steps, turn-in-place; seeds 1-2) and one
closed-loop session (rect-8x12, potential-field, seed 21) -- by the sum of the walking
figures over their targets (walking frames without virtual motion / 0.05, virtual over
true speed p99 / 1.5, latency / 0.3 s, |virtual / true distance - 1| / 0.05; lower is
better); the lowest is the default.  The same figures on HELD-OUT walks (seeds 3-4, and a
closed-loop session in square-10, seed 22) are printed beside them; the closed-loop
benchmark (``benchmarks/runtime.py``, seed 1) reports the chosen one.

    .venv/bin/python benchmarks/tune_walking.py      # walking_tuning.json
    .venv/bin/python benchmarks/tune_walking.py --no-closed-loop   # the synthetic walks only
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from freewalk.locomotion.interface import LocomotionConfig, LocomotionInterface, run_locomotion
from freewalk.locomotion.smooth import SmoothConfig
from freewalk.logs.atomic import write_text_atomic
from freewalk.logs.rooms import load_room
from freewalk.runtime.outputs import SessionRun, latency_s, summarize
from freewalk.runtime.simsource import ClosedLoopSource
from freewalk.runtime.spec import SessionSpec, build_session, room_map
from freewalk.sim.imu_walks import simulate_walk

RESULTS = Path(__file__).resolve().parent / "results"
WALKS = ("random", "mixed-steps", "turn-in-place")
TRAIN_SEEDS, TEST_SEEDS = (1, 2), (3, 4)
TRAIN_LOOP, TEST_LOOP = ("rect-8x12", 21), ("square-10", 22)
CANDIDATES: dict[str, SmoothConfig] = {
    "foot, stop_lead 0.2": SmoothConfig(use_head=False, stop_lead=0.2),
    "foot, stop_lead 0.3": SmoothConfig(use_head=False, stop_lead=0.3),
    "foot+head, stop_lead 0.2": SmoothConfig(use_head=True, stop_lead=0.2),
    "foot+head, stop_lead 0.3": SmoothConfig(use_head=True, stop_lead=0.3),
}


def score(f: dict[str, float]) -> float:
    return (
        f["no_motion"] / 0.05
        + f["speed_p99_ratio"] / 1.5
        + f["latency_s"] / 0.3
        + abs(f["distance_ratio"] - 1.0) / 0.05
    )


def open_loop(name: str, seed: int, cfg: SmoothConfig) -> dict[str, float]:
    w = simulate_walk(name, seed=seed)
    t = np.arange(0.0, w.foot.t_s[-1] + 1e-9, 1.0 / 60.0)
    fr = run_locomotion(w.foot, w.head, t, LocomotionConfig(smooth=cfg))
    bx = np.interp(t, w.foot.t_s, w.truth.body_pose[:, 0])
    by = np.interp(t, w.foot.t_s, w.truth.body_pose[:, 1])
    tv = np.hypot(np.diff(bx), np.diff(by)) * 60.0
    vv = np.array([math.hypot(*f.delta_world_xy_m) for f in fr])[1:] * 60.0
    walking = tv > 0.2
    return {
        "no_motion": float((walking & (vv < 0.05)).sum() / max(1, walking.sum())),
        "speed_p99_ratio": float(np.percentile(vv, 99) / np.percentile(tv, 99)),
        "latency_s": latency_s(tv, vv, 1.0 / 60.0),
        "distance_ratio": float(vv.sum() / tv.sum()),
    }


def closed_loop(room: str, seed: int, cfg: SmoothConfig) -> dict[str, float]:
    plan = load_room(room)
    start = (float(plan.center[0]), float(plan.center[1]), 0.0)
    spec = SessionSpec(
        controller="potential-field",
        limits="imperceptible",
        room=plan.name,
        seed=seed,
        minutes=1.0,
        start_pose=start,
        localizer="inline",
        latency_frames=0,
    )
    session = build_session(spec, plan, room_map(plan), [])
    session.locomotion = LocomotionInterface(LocomotionConfig(smooth=cfg))
    source = ClosedLoopSource(plan, start, 60.0, seed=seed)
    try:
        poses = session.run(source, 60.0)
    finally:
        session.close()
    tt, tp = source.truth()
    s = summarize(SessionRun(poses, session, 1.0, tt, tp), plan, spec)
    return {
        "no_motion": float(s["walking_frames_without_virtual_motion"]),
        "speed_p99_ratio": float(s["virtual_speed_m_s_p99"] / s["true_speed_m_s_p99"]),
        "latency_s": float(s["virtual_walk_latency_s"]),
        "distance_ratio": float(s["virtual_distance_m"] / s["real_distance_m"]),
    }


def evaluate(
    cfg: SmoothConfig, seeds: tuple[int, ...], loop: tuple[str, int] | None
) -> dict[str, Any]:
    figs = [open_loop(n, s, cfg) for n in WALKS for s in seeds]
    if loop is not None:
        figs.append(closed_loop(loop[0], loop[1], cfg))
    mean = {k: float(np.mean([f[k] for f in figs])) for k in figs[0]}
    return {"score": float(np.mean([score(f) for f in figs])), "mean": mean, "runs": figs}


def main() -> None:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--no-closed-loop", action="store_true", help="the synthetic walks only (faster)"
    )
    parser.add_argument("--only", default="", help="these candidates (separated by ;)")
    parser.add_argument("--out", default="walking_tuning.json", help="result file name")
    args = parser.parse_args()
    only = [c.strip() for c in args.only.split(";") if c.strip()]
    train_loop = None if args.no_closed_loop else TRAIN_LOOP
    test_loop = None if args.no_closed_loop else TEST_LOOP
    rows = []
    for name, cfg in CANDIDATES.items():
        if only and name not in only:
            continue
        rows.append(
            {
                "candidate": name,
                "config": {k: v for k, v in vars(replace(cfg)).items()},
                "train": evaluate(cfg, TRAIN_SEEDS, train_loop),
                "test": evaluate(cfg, TEST_SEEDS, test_loop),
            }
        )
        r = rows[-1]
        print(f"{name}: train {r['train']['score']:.2f}  test {r['test']['score']:.2f}", flush=True)
    best = min(rows, key=lambda r: r["train"]["score"])
    doc = {
        "benchmark": "smooth walking settings (chosen on training walks)",
        "rule": "lowest mean training score; held-out figures printed beside",
        "chosen": best["candidate"],
        "train": {"walks": WALKS, "seeds": TRAIN_SEEDS, "closed_loop": train_loop},
        "test": {"walks": WALKS, "seeds": TEST_SEEDS, "closed_loop": test_loop},
        "load_average": os.getloadavg(),
        "candidates": rows,
    }
    write_text_atomic(RESULTS / args.out, json.dumps(doc, indent=1) + "\n")
    print(
        "| candidate | train score | test score | test no motion | test v p99 ratio "
        "| test latency s | test distance ratio |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        m = r["test"]["mean"]
        print(
            f"| {r['candidate']} | {r['train']['score']:.2f} | {r['test']['score']:.2f} "
            f"| {100 * m['no_motion']:.1f} % | {m['speed_p99_ratio']:.2f} "
            f"| {m['latency_s']:.2f} | {m['distance_ratio']:.3f} |"
        )
    print(f"chosen (on training): {best['candidate']}")


if __name__ == "__main__":
    main()
