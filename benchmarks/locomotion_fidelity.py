"""Locomotion fidelity: the foot/head interface (Ch. V) on synthetic walks against the truth.

For every named walk script and seed, the simulated walker's foot IMU (3DM-GX3-25 model,
200 Hz) and head IMU (InertiaCube2+ model, 100 Hz) go through ``run_locomotion`` at 60
display frames per second.  Measured, per interface variant on the same walks:

* virtual distance (summed per-frame moves) against the true distance (the instrumented
  foot's footprint-to-footprint moves, and the body's path length);
* body yaw error after each 90-degree turn (the virtual yaw change across the turn
  segment against the true one);
* the share of correctly signed forward / backward / left / right steps (in-place steps
  of a turn on the spot carry no direction and are not counted);
* head yaw relative to the body: RMS error against the truth;
* time per IMU sample of the streaming API (median, per feed call), and the batch time
  and synthesis time of a 10-minute session (200 Hz foot + 100 Hz head).

Variants: ``freewalk`` (defaults), ``literal`` (the dissertation read literally: the
current foot yaw in eq. 5.5 and the 600 deg/s clamp dropping the excess), ``no-drift-rm``
(without the opposite-sign removal), ``drift-learn`` (our optional causal swing-drift
estimate, FootConfig.drift_learning_rate = 0.5), and ``foot-only`` / ``literal-foot`` (the
same without the head IMU, so without the head/body discrepancy correction of eq. 5.16-5.20).
The real recordings run the dissertation's defaults and drift-learn.

    .venv/bin/python benchmarks/locomotion_fidelity.py           # 5 seeds per script
    .venv/bin/python benchmarks/locomotion_fidelity.py --quick   # 1 seed, short timing
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from freewalk.geometry.quaternion import q_to_euler  # noqa: E402
from freewalk.inertial.complementary import ComplementaryConfig  # noqa: E402
from freewalk.locomotion.foot import FootConfig  # noqa: E402
from freewalk.locomotion.interface import (  # noqa: E402
    LocomotionConfig,
    LocomotionFrame,
    LocomotionInterface,
    run_locomotion,
)
from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from freewalk.sim.gait import WalkingPerson  # noqa: E402
from freewalk.sim.imu import MagneticDisturbance  # noqa: E402
from freewalk.sim.imu_walks import SCRIPT_NAMES, SyntheticWalk, simulate_walk  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "locomotion_fidelity.json"
FRAME_HZ = 60.0
DRIFT_RATE = 0.5  # chosen on the real recordings below: tuned, not held out
LITERAL = LocomotionConfig(foot=FootConfig(swing_yaw="current", yaw_clamp="drop"))
VARIANTS: dict[str, tuple[LocomotionConfig, bool]] = {  # config, feed the head IMU
    "freewalk": (LocomotionConfig(), True),
    "literal": (LITERAL, True),
    "no-drift-rm": (LocomotionConfig(foot=FootConfig(constrain_signs=False)), True),
    "drift-learn": (LocomotionConfig(foot=FootConfig(drift_learning_rate=DRIFT_RATE)), True),
    "foot-only": (LocomotionConfig(), False),
    "literal-foot": (LITERAL, False),
}


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def evaluate(w: SyntheticWalk, frames: list[LocomotionFrame]) -> dict[str, Any]:
    """Fidelity figures of one walk."""
    t = np.array([f.t_s for f in frames])
    virt = float(sum(math.hypot(*f.delta_world_xy_m) for f in frames))
    foot_true = w.footprint_length_m()
    body_true = w.body_path_length_m()
    # step signs: the final direction the interface gave each swing
    by_step: dict[int, str] = {}
    for f in frames:
        if f.n_steps:
            by_step[f.n_steps] = f.step_direction
    got = [by_step[k] for k in sorted(by_step)]
    signed = [
        (s.direction, g) for s, g in zip(w.steps, got, strict=False) if s.direction != "in_place"
    ]
    # yaw change across each turn (consecutive turn segments merged), from 0.5 s before
    # it to the end of the standing segment after it (or 1.5 s into the walk after it) ...
    yaw_v = np.unwrap([f.body_yaw_rad for f in frames])
    yaw_t = np.unwrap(w.truth.body_pose[:, 2])
    turn_err, turn_true = [], []
    st = w.truth.in_stance
    tt = w.truth.t_foot_s
    edges = np.flatnonzero(np.diff(np.r_[0, st.astype(np.int8), 0]))
    runs = tt[np.minimum(edges, len(tt) - 1)].reshape(-1, 2)  # [start, end) of stances
    for t0, t1 in _turns(w.truth.segments):
        # ... evaluated in the middle of the stance that contains or follows t1: a foot in
        # the air has not reported its new yaw yet
        later = runs[runs[:, 1] > t1]
        if later.size:
            t1 = max(t1, 0.5 * (later[0, 0] + later[0, 1]))
        a, b = np.searchsorted(t, [t0 - 0.5, min(t1, t[-1])])
        b = min(b, len(t) - 1)
        ta, tb = np.searchsorted(w.truth.t_foot_s, [t[a], t[b]])
        tb = min(tb, len(yaw_t) - 1)
        turn_true.append(math.degrees(yaw_t[tb] - yaw_t[ta]))
        turn_err.append(math.degrees(abs((yaw_v[b] - yaw_v[a]) - (yaw_t[tb] - yaw_t[ta]))))
    # head yaw: relative to the (continuous) true body, relative to the true foot (the
    # dissertation's stand-in for the body), and the world yaw the user sees (D + Y)
    skip = int(FRAME_HZ)
    hy = np.array([f.head_yaw_rel_body_rad for f in frames])
    truth_hy = np.interp(t, w.truth.t_head_s, w.truth.head_yaw_rel_body_rad)
    herr = np.degrees([_wrap(v) for v in (hy - truth_hy)[skip:]])
    head_yaw = np.unwrap(q_to_euler(w.truth.head_q)[:, 2])
    foot_yaw = np.unwrap(q_to_euler(w.truth.foot_q)[:, 2])
    h_t = np.interp(t, w.truth.t_head_s, head_yaw)
    f_t = np.interp(t, w.truth.t_foot_s, foot_yaw)
    ferr = np.degrees([_wrap(v) for v in (hy - (h_t - f_t))[skip:]])
    world_v = np.unwrap([f.body_yaw_rad + f.head_yaw_rel_body_rad for f in frames])
    werr = np.degrees([_wrap(v) for v in ((world_v - world_v[0]) - (h_t - h_t[0]))[skip:]])
    return {
        "script": w.script.name,
        "seed": w.seed,
        "true_footprint_distance_m": foot_true,
        "true_body_distance_m": body_true,
        "virtual_distance_m": virt,
        "distance_error_pct_footprints": 100.0 * (virt / foot_true - 1.0) if foot_true else 0.0,
        "distance_error_pct_body": 100.0 * (virt / body_true - 1.0) if body_true else 0.0,
        "steps_true": len(w.steps),
        "steps_detected": len(got),
        "signed_steps": len(signed),
        "signed_correct": sum(a == b for a, b in signed),
        "turn_yaw_errors_deg": turn_err,
        "turn_true_deg": turn_true,
        "head_yaw_rms_deg": _rms(herr),
        "head_yaw_vs_foot_rms_deg": _rms(ferr),
        "head_world_yaw_rms_deg": _rms(werr),
    }


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if np.size(x) else 0.0


def _turns(segments: tuple[tuple[float, float, str], ...]) -> list[tuple[float, float]]:
    """(start, evaluation time) of each run of consecutive "turn" segments: the end of a
    standing segment that follows (the foot has settled), else 1.5 s after the turn."""
    out: list[tuple[float, float]] = []
    prev_turn = False
    for k, (t0, t1, label) in enumerate(segments):
        if label == "turn":
            nxt = segments[k + 1] if k + 1 < len(segments) else None
            t_eval = nxt[1] - 1e-6 if nxt is not None and nxt[2] == "stand" else t1 + 1.5
            out[-1:] = [(out[-1][0], t_eval)] if prev_turn else [*out[-1:], (t0, t_eval)]
        prev_turn = label == "turn"
    return out


def streaming_cost_us(w: SyntheticWalk) -> dict[str, float]:
    """Median and 95th percentile cost of one feed call, per sensor (µs)."""
    loco = LocomotionInterface()
    foot = [w.foot.sample(i) for i in range(len(w.foot))]
    head = [w.head.sample(i) for i in range(len(w.head))]
    tf: list[float] = []
    th: list[float] = []
    clock = time.perf_counter_ns
    j = 0
    for s in foot:
        while j < len(head) and head[j].t_s <= s.t_s:
            c0 = clock()
            loco.feed_head(head[j])
            th.append((clock() - c0) / 1e3)
            j += 1
        c0 = clock()
        loco.feed_foot(s)
        tf.append((clock() - c0) / 1e3)
    both = tf + th
    return {
        "foot_median_us": statistics.median(tf),
        "head_median_us": statistics.median(th),
        "all_median_us": statistics.median(both),
        "all_p95_us": float(np.percentile(both, 95)),
    }


def session_timing(minutes: float, seed: int = 0) -> dict[str, float]:
    """Closed-loop synthesis of a session with changing commands, then the batch pass."""
    rng = np.random.default_rng(seed)
    person = WalkingPerson(seed, 200.0, 100.0)
    n = int(minutes * 60 * FRAME_HZ)
    foot, head = [], []
    p0 = time.process_time()
    c0 = time.perf_counter()
    speed = turn = look = 0.0
    for k in range(n):
        if k % int(3 * FRAME_HZ) == 0:  # a new command every 3 s
            speed = float(rng.choice([0.0, 0.8, 1.2, 1.4]))
            turn = float(rng.uniform(-0.6, 0.6)) if rng.uniform() < 0.5 else 0.0
            look = float(rng.uniform(-0.5, 0.5))
        st = person.advance(1.0 / FRAME_HZ, speed, turn, look)
        foot.extend(st.foot)
        head.extend(st.head)
    synth_s = time.perf_counter() - c0
    synth_cpu = time.process_time() - p0
    from freewalk.core.messages import ImuSeries

    fs, hs = ImuSeries.from_samples(foot), ImuSeries.from_samples(head)
    frames_t = np.arange(0.0, fs.t_s[-1], 1.0 / FRAME_HZ)
    p0, c0 = time.process_time(), time.perf_counter()
    run_locomotion(fs, hs, frames_t)
    batch_s, batch_cpu = time.perf_counter() - c0, time.process_time() - p0
    p0, c0 = time.process_time(), time.perf_counter()
    run_locomotion(fs, None, frames_t)
    foot_s, foot_cpu = time.perf_counter() - c0, time.process_time() - p0
    return {
        "minutes": minutes,
        "foot_samples": len(foot),
        "head_samples": len(head),
        "synthesis_s": synth_s,
        "synthesis_cpu_s": synth_cpu,
        "batch_locomotion_s": batch_s,
        "batch_locomotion_cpu_s": batch_cpu,
        "batch_foot_only_s": foot_s,
        "batch_foot_only_cpu_s": foot_cpu,
    }


def disturbance_study(seeds: list[int]) -> list[dict[str, Any]]:
    """turns90 with and without a local magnetic disturbance (a 30 uT steel-like source
    beside the first straight), the foot filter with and without the magnetometer."""
    dist = (MagneticDisturbance((3.0, 0.6), 1.0, (30e-6, 0.0, 0.0)),)
    out = []
    for disturbed in (False, True):
        walks = [
            simulate_walk("turns90", seed=s, disturbances=dist if disturbed else ()) for s in seeds
        ]
        for use_mag in (True, False):
            cfg = LocomotionConfig(orientation=ComplementaryConfig(use_mag=use_mag))
            rows = [
                evaluate(
                    w,
                    run_locomotion(
                        w.foot, w.head, np.arange(0.0, w.foot.t_s[-1] + 1e-9, 1.0 / FRAME_HZ), cfg
                    ),
                )
                for w in walks
            ]
            s_ = summarize(rows)
            out.append(
                {
                    "disturbance": disturbed,
                    "magnetometer": use_mag,
                    "turn90_yaw_error_deg_max": s_["turn90_yaw_error_deg_max"],
                    "turn_yaw_error_deg_mean": s_["turn_yaw_error_deg_mean"],
                    "distance_error_pct_worst": s_["distance_error_pct_worst"],
                    "head_world_yaw_rms_deg_mean": s_["head_world_yaw_rms_deg_mean"],
                }
            )
    return out


SHARED = ROOT.parent / "shared" / "data" / "imu"


def real_recordings() -> list[dict[str, Any]]:
    """The foot mechanism (dissertation defaults, no magnetometer) on the real foot-IMU
    walks: virtual distance against the measured footprints (gait-driven GX5 walks, strapped
    with x to the heel: mounting 180 deg) and loop closure (the xio loop, ends at its start).
    Only swings count as steps; the walks are all forward."""
    if not SHARED.is_dir():
        return []
    from freewalk.logs.imu_sensorconnect import read_sensorconnect
    from freewalk.logs.imu_xio import read_xio

    files: list[tuple[str, Any, float]] = [
        (
            f"SensorConnectData_{n}",
            lambda n=n: read_sensorconnect(
                SHARED / "gait-driven" / f"SensorConnectData_{n}.csv.gz"
            ),
            180.0,
        )
        for n in ("31", "32", "34", "35")
    ]
    files.append(
        (
            "xio short_walk",
            lambda: read_xio(SHARED / "xio-gait-tracking" / "short_walk.csv.gz"),
            0.0,
        )
    )
    out = []
    for (name, load, mount), rate in itertools.product(files, (0.0, DRIFT_RATE)):
        log = load()
        imu = log.imu
        cfg = LocomotionConfig(
            orientation=ComplementaryConfig(use_mag=False),
            foot=FootConfig(drift_learning_rate=rate),
            foot_mount_yaw_deg=mount,
        )
        frames = run_locomotion(imu, None, np.arange(imu.t_s[0], imu.t_s[-1], 1.0 / FRAME_HZ), cfg)
        virt = float(sum(math.hypot(*f.delta_world_xy_m) for f in frames))
        by_step: dict[int, str] = {}
        for f in frames:
            if f.n_steps:
                by_step[f.n_steps] = f.step_direction
        row: dict[str, Any] = {
            "recording": name,
            "mount_yaw_deg": mount,
            "samples": len(imu),
            "variant": "drift-learn" if rate else "dissertation",
            "virtual_distance_m": virt,
            "swings": frames[-1].n_steps,
            "forward_swings": sum(v == "forward" for v in by_step.values()),
        }
        fp = log.meta.get("footprints_m")
        if fp is not None:
            fp = np.asarray(fp, dtype=float)
            true = float(np.sum(np.linalg.norm(np.diff(fp, axis=0), axis=1)))
            row.update(
                true_distance_m=true,
                strides_true=log.meta.get("n_strides_truth"),
                distance_error_pct=100.0 * (virt / true - 1.0),
            )
        else:
            end = np.hypot(*frames[-1].position_xy_m)
            row.update(loop_closure_m=float(end), loop_closure_pct=100.0 * end / virt)
        out.append(row)
    return out


def run(quick: bool = False) -> dict[str, Any]:
    """Every script x seed x variant; returns the results (also for benchmarks/inertial.py)."""
    seeds = [1] if quick else [1, 2, 3, 4, 5]
    rows: dict[str, list[dict[str, Any]]] = {v: [] for v in VARIANTS}
    walks = [simulate_walk(name, seed=s) for name in SCRIPT_NAMES for s in seeds]
    for w in walks:
        t = np.arange(0.0, w.foot.t_s[-1] + 1e-9, 1.0 / FRAME_HZ)
        for v, (cfg, use_head) in VARIANTS.items():
            head = w.head if use_head else None
            rows[v].append(evaluate(w, run_locomotion(w.foot, head, t, cfg)))
    summary = {v: {**summarize(r), "head_fed": VARIANTS[v][1]} for v, r in rows.items()}
    cost = streaming_cost_us(walks[0])
    magnetic = disturbance_study(seeds)
    real = real_recordings()
    timing = session_timing(1.0 if quick else 10.0)
    load = os.getloadavg()
    return {
        "benchmark": "locomotion_fidelity",
        "quick": quick,
        "seeds": seeds,
        "scripts": list(SCRIPT_NAMES),
        "frame_rate_hz": FRAME_HZ,
        "summary": summary,
        "walks": rows,
        "streaming_cost": cost,
        "session": timing,
        "magnetic_disturbance": magnetic,
        "real_recordings": real,
        "targets": {
            "distance_error_pct_abs_max": 3.0,
            "signed_steps_share": 1.0,
            "turn_yaw_error_deg_max": 3.0,
            "streaming_median_us_max": 20.0,
            "batch_10min_s_max": 2.0,
        },
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "loadavg_1_5_15": list(load),
            "note": "shared machine: other helpers' processes ran at the same time",
        },
    }


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    d = [r["distance_error_pct_footprints"] for r in rows]
    db = [r["distance_error_pct_body"] for r in rows]
    turns = [e for r in rows for e in r["turn_yaw_errors_deg"]]
    t90 = [
        e
        for r in rows
        for e, tt in zip(r["turn_yaw_errors_deg"], r["turn_true_deg"], strict=True)
        if abs(abs(tt) - 90.0) < 10.0
    ]
    n_signed = sum(r["signed_steps"] for r in rows)
    ok = sum(r["signed_correct"] for r in rows)
    head = [r["head_yaw_rms_deg"] for r in rows]
    return {
        "walks": len(rows),
        "distance_error_pct_mean_abs": float(np.mean(np.abs(d))),
        "distance_error_pct_worst": float(max(d, key=abs)),
        "distance_error_pct_body_worst": float(max(db, key=abs)),
        "turns": len(turns),
        "turn_yaw_error_deg_mean": float(np.mean(turns)) if turns else 0.0,
        "turn_yaw_error_deg_max": float(np.max(turns)) if turns else 0.0,
        "turns_90": len(t90),
        "turn90_yaw_error_deg_max": float(np.max(t90)) if t90 else 0.0,
        "signed_steps": n_signed,
        "signed_correct": ok,
        "signed_share": ok / n_signed if n_signed else 1.0,
        "steps_detected_minus_true": sum(r["steps_detected"] - r["steps_true"] for r in rows),
        "head_yaw_rms_deg_mean": float(np.mean(head)),
        "head_yaw_rms_deg_max": float(np.max(head)),
        "head_yaw_vs_foot_rms_deg_mean": float(
            np.mean([r["head_yaw_vs_foot_rms_deg"] for r in rows])
        ),
        "head_world_yaw_rms_deg_mean": float(np.mean([r["head_world_yaw_rms_deg"] for r in rows])),
    }


def print_table(res: dict[str, Any]) -> None:
    print(
        f"locomotion fidelity ({'quick' if res['quick'] else 'full'}; seeds {res['seeds']}; "
        f"{len(res['scripts'])} scripts, {res['frame_rate_hz']:.0f} Hz frames)"
    )
    hdr = (
        f"{'variant':<12} {'walks':>5} {'dist err % |mean| worst':>24} {'vs body worst':>13} "
        f"{'90-deg turn err max':>19} {'all turns mean|max':>19} {'signed steps':>13} "
        f"{'head yaw RMS rel body|rel foot|world':>37}"
    )
    print(hdr)
    print("-" * len(hdr))
    for v, s in res["summary"].items():
        print(
            f"{v:<12} {s['walks']:>5} "
            f"{s['distance_error_pct_mean_abs']:>12.2f} {s['distance_error_pct_worst']:>+11.2f} "
            f"{s['distance_error_pct_body_worst']:>+13.2f} "
            f"{s['turn90_yaw_error_deg_max']:>12.2f} ({s['turns_90']:>3}) "
            f"{s['turn_yaw_error_deg_mean']:>9.2f} |{s['turn_yaw_error_deg_max']:>7.2f} "
            f"{s['signed_correct']:>6}/{s['signed_steps']:<6} "
            + (
                f"{s['head_yaw_rms_deg_mean']:>15.2f} |"
                f"{s['head_yaw_vs_foot_rms_deg_mean']:>7.2f} |"
                f"{s['head_world_yaw_rms_deg_mean']:>6.2f}"
                if s["head_fed"]
                else f"{'(no head IMU)':>31}"
            )
        )
    print("turns90, magnetic disturbance (30 uT beside the first straight):")
    for m in res["magnetic_disturbance"]:
        print(
            f"  disturbance {'yes' if m['disturbance'] else 'no ':<4} magnetometer "
            f"{'on ' if m['magnetometer'] else 'off'}: 90-deg turn err max "
            f"{m['turn90_yaw_error_deg_max']:.2f} deg, dist err worst "
            f"{m['distance_error_pct_worst']:+.2f} %, head world yaw RMS "
            f"{m['head_world_yaw_rms_deg_mean']:.2f} deg"
        )
    print("real recordings (dissertation defaults, gyro-only yaw):")
    for r in res["real_recordings"]:
        if "true_distance_m" in r:
            extra = (
                f"true {r['true_distance_m']:.1f} m, error {r['distance_error_pct']:+.1f} %, "
                f"strides true {r['strides_true']}"
            )
        else:
            extra = f"loop closure {r['loop_closure_m']:.2f} m ({r['loop_closure_pct']:.1f} %)"
        print(
            f"  {r['recording']:<20} {r['variant']:<12} virtual {r['virtual_distance_m']:6.1f}"
            f" m, {extra}, swings {r['swings']} ({r['forward_swings']} forward)"
        )
    c = res["streaming_cost"]
    ss = res["session"]
    print(
        f"streaming cost per sample: foot {c['foot_median_us']:.1f} us, head "
        f"{c['head_median_us']:.1f} us (median), all p95 {c['all_p95_us']:.1f} us"
    )
    print(
        f"{ss['minutes']:.0f}-minute session ({ss['foot_samples']} foot + "
        f"{ss['head_samples']} head samples), wall / CPU seconds: synthesis "
        f"{ss['synthesis_s']:.2f} / {ss['synthesis_cpu_s']:.2f}, batch locomotion "
        f"{ss['batch_locomotion_s']:.2f} / {ss['batch_locomotion_cpu_s']:.2f}, foot only "
        f"{ss['batch_foot_only_s']:.2f} / {ss['batch_foot_only_cpu_s']:.2f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one seed, a 1-minute session")
    args = ap.parse_args()
    res = run(quick=args.quick)
    print_table(res)
    out = OUT.with_name("locomotion_fidelity_quick.json") if args.quick else OUT  # git-ignored
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out, json.dumps(res, indent=1) + "\n")
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
