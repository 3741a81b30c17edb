"""Benchmark of inertial/: orientation, dead reckoning, locomotion, speed.

Prints tables and writes benchmarks/results/inertial.json (atomically).

1. Orientation error (roll, pitch, yaw RMS, deg) of our adaptive complementary filter and of
   ahrs Madgwick, Mahony and FQA on the same synthetic foot IMU (freewalk.sim walks with
   truth, 3DM-GX3-25 noise and bias, no magnetic disturbance).  FQA alone (ours or ahrs) is
   the static branch: it is exact at rest and wrong in swing, where the foot accelerates.
   Each estimate is compared after removing one constant yaw offset (the peers' earth frames
   differ: NED, NWU, ENU); roll and pitch are compared as they are.  Peers are fed the
   convention their code expects: Madgwick/Mahony z-up specific force (checked on a static
   case), FQA NED/FRD (its docstring), and their quaternions are converted back.
2. Dead reckoning: error as % of distance on synthetic walks (footprints from the
   simulator's step truth).
3. Every estimator (strapdown + de-drift, ESKF) x detector (gait, zupt, shoe, adaptive) on
   every shared real walk -- SensorConnect footprints, the 42 PyShoe Vicon walks (the
   authors' per-walk best side by side), the xio loop -- with leave-one-out for every
   setting chosen from data, in-sample and out-of-sample side by side
   (benchmarks/inertial_real.py).
4. The locomotion mapping (freewalk.locomotion, foot only) on the motion-capture walks:
   the virtual body's path against the true path (position and heading).
5. Locomotion fidelity: benchmarks/locomotion_fidelity.py's run(quick) (helper I2).
6. Time per sample: the streaming forms (median us per sample: complementary filter + gait
   detector; adaptive detector + ESKF step) and the batch pipeline on a 10-minute 200 Hz
   recording (a real walk tiled to 10 minutes).

Usage: .venv/bin/python benchmarks/inertial.py [--quick]   (--quick writes inertial_quick.json)
       .venv/bin/python benchmarks/inertial.py --sections real_walks,speed
(reruns only those sections and keeps the others of the existing inertial.json; the
JSON's ``machine.sections_rerun`` says which sections were rerun, when, at what load)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))
sys.path.insert(0, str(REPO / "benchmarks"))

from freewalk.core.messages import ImuSeries  # noqa: E402
from freewalk.geometry.quaternion import q_mul, q_to_euler  # noqa: E402
from freewalk.inertial.complementary import (  # noqa: E402
    ComplementaryConfig,
    ComplementaryFilter,
    complementary_batch,
)
from freewalk.inertial.fqa import fqa_batch  # noqa: E402
from freewalk.inertial.gait import GaitPhaseDetector, detect_stance  # noqa: E402
from freewalk.inertial.pipeline import (  # noqa: E402
    FootTrackConfig,
    footprint_error,
    track_foot,
)
from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from freewalk.logs.imu_sensorconnect import Q_ENU_NED, Q_FRD_FLU  # noqa: E402
from freewalk.logs.sources import load_imu_log  # noqa: E402
from inertial_real import load_walks, locomotion_on_mocap  # noqa: E402
from inertial_real import run as run_real  # noqa: E402
from mdtable import md_table  # noqa: E402

DATA = REPO.parent / "shared" / "data" / "imu"
OUT = REPO / "benchmarks" / "results" / "inertial.json"
OUT_QUICK = REPO / "benchmarks" / "results" / "inertial_quick.json"


# ---------------------------------------------------------------- orientation
def euler_errors_deg(q_est: np.ndarray, q_true: np.ndarray) -> dict[str, float]:
    """RMS roll/pitch/yaw error (deg) after one constant yaw offset; NaN rows skipped."""
    ok = np.all(np.isfinite(q_est), axis=1)
    e, t = q_est[ok], q_true[ok]
    dyaw = q_to_euler(t)[:, 2] - q_to_euler(e)[:, 2]
    off = float(np.angle(np.mean(np.exp(1j * dyaw))))
    qz = np.array([math.cos(off / 2), 0.0, 0.0, math.sin(off / 2)])
    d = q_to_euler(q_mul(qz, e)) - q_to_euler(t)
    d = np.degrees(np.angle(np.exp(1j * d)))
    rms = np.sqrt(np.mean(d**2, axis=0))
    return {
        "roll": float(rms[0]),
        "pitch": float(rms[1]),
        "yaw": float(rms[2]),
        "samples": int(ok.sum()),
        "failed": int((~ok).sum()),
    }


def _ned_to_ours(q_ned_frd: np.ndarray) -> np.ndarray:
    return np.asarray(q_mul(q_mul(Q_ENU_NED, q_ned_frd), Q_FRD_FLU), dtype=float)


def peers(imu: ImuSeries) -> dict[str, np.ndarray]:
    """ahrs Madgwick, Mahony (z-up input) and FQA (NED/FRD input), as q ENU <- FLU."""
    from ahrs.filters import FQA, Madgwick, Mahony

    fs = imu.rate_hz
    out: dict[str, np.ndarray] = {}
    mag_ut = imu.mag_t * 1e6 if imu.mag_t is not None else None
    out["ahrs Madgwick"] = Madgwick(
        gyr=imu.gyro_rad_s, acc=imu.accel_m_s2, mag=mag_ut, frequency=fs
    ).Q
    out["ahrs Mahony"] = Mahony(gyr=imu.gyro_rad_s, acc=imu.accel_m_s2, mag=mag_ut, frequency=fs).Q
    frd = np.array([1.0, -1.0, -1.0])
    fqa_ = FQA(mag_ref=np.array([22.0, 0.0, 42.0]))  # the simulator's field in NED (uT)
    q = np.full((len(imu), 4), np.nan)
    for i in range(len(imu)):
        try:
            m = None if mag_ut is None else mag_ut[i] * frd
            q[i] = fqa_.estimate(imu.accel_m_s2[i] * frd, m)
        except (ValueError, ZeroDivisionError, FloatingPointError):
            pass  # ahrs FQA fails at exactly 180 deg yaw: counted as failed
    ok = np.all(np.isfinite(q), axis=1)
    q[ok] = _ned_to_ours(q[ok])
    out["ahrs FQA"] = q
    return out


def orientation_bench(quick: bool) -> list[dict[str, Any]]:
    from freewalk.sim.imu_walks import simulate_walk

    rows: list[dict[str, Any]] = []
    scripts = (
        ["straight", "turns90"] if quick else ["straight", "turns90", "random", "turn-in-place"]
    )
    for name in scripts:
        w = simulate_walk(name, seed=0)
        imu, q_true = w.foot, w.truth.foot_q
        stance = detect_stance(imu)
        ours = {
            "ours (mag)": complementary_batch(imu, stance, ComplementaryConfig()),
            "ours (no mag)": complementary_batch(imu, stance, ComplementaryConfig(use_mag=False)),
            "ours FQA alone": fqa_batch(imu.accel_m_s2, imu.mag_t),
        }
        for method, q in {**ours, **peers(imu)}.items():
            rows.append(
                {"data": f"sim walk {name}", "method": method, **euler_errors_deg(q, q_true)}
            )
    return rows


# ---------------------------------------------------------------- dead reckoning
def synthetic_dr(quick: bool) -> list[dict[str, Any]]:
    from freewalk.sim.imu_walks import simulate_walk

    rows: list[dict[str, Any]] = []
    scripts = ["straight", "turns90"] if quick else ["straight", "turns90", "random", "mixed-steps"]
    for name in scripts:
        for seed in [0] if quick else [0, 1, 2]:
            w = simulate_walk(name, seed=seed)
            fp = np.array([w.steps[0].start_xy_m] + [s.end_xy_m for s in w.steps])
            fp = fp - fp[0]
            for label, mag in (("mag", True), ("no mag", False)):
                cfg = FootTrackConfig(filter=ComplementaryConfig(use_mag=mag))
                tr = track_foot(w.foot, cfg)
                e = footprint_error(tr, fp, np.arange(len(fp)))
                rows.append(
                    {
                        "data": f"sim {name} seed {seed}",
                        "config": f"zupt, {label}",
                        "distance_m": e["distance_truth_m"],
                        "strides": f"{e['strides_detected']}/{e['strides_truth']}",
                        "error_pct": e["mean_error_pct"],
                        "end_error_pct": 100.0 * e["end_error_m"] / e["distance_truth_m"],
                    }
                )
    return rows


# ---------------------------------------------------------------- speed
def speed_bench(quick: bool) -> dict[str, Any]:
    log = load_imu_log(DATA / "gait-driven" / "SensorConnectData_32.csv.gz")
    imu = log.imu
    samples = [imu.sample(i) for i in range(min(len(imu), 5000 if quick else 20000))]
    filt = ComplementaryFilter(ComplementaryConfig())
    det = GaitPhaseDetector()
    per: list[int] = []
    clock = time.perf_counter_ns
    for s in samples:
        t0 = clock()
        filt.update_tuple(s, det.update(s))
        per.append(clock() - t0)
    stream_us = float(np.median(per)) / 1000.0
    # the ESKF path in streaming form: adaptive detector + one filter step per sample
    from freewalk.inertial.adaptive import AdaptiveDetector
    from freewalk.inertial.eskf import ZuptEskf, initial_state

    q0, g = initial_state(imu, FootTrackConfig().eskf)
    kf = ZuptEskf(q0, g, FootTrackConfig().eskf)
    adet = AdaptiveDetector(imu.rate_hz, FootTrackConfig().adaptive)
    per_e: list[int] = []
    prev = samples[0].t_s
    for s in samples[1:]:
        t0 = clock()
        kf.step(s.t_s - prev, s.accel_m_s2, s.gyro_rad_s, adet.update(s))
        per_e.append(clock() - t0)
        prev = s.t_s
    # CPU time (process_time) over whole loops, per sample: less inflated by other jobs
    cpu: dict[str, float] = {}
    adet = AdaptiveDetector(imu.rate_hz, FootTrackConfig().adaptive)
    c0 = time.process_time()
    flags = [adet.update(s) for s in samples]
    cpu["adaptive_detector"] = (time.process_time() - c0) / len(samples) * 1e6
    kf = ZuptEskf(q0, g, FootTrackConfig().eskf)
    prev = samples[0].t_s
    c0 = time.process_time()
    for s, f in zip(samples[1:], flags[1:], strict=True):
        kf.step(s.t_s - prev, s.accel_m_s2, s.gyro_rad_s, f)
        prev = s.t_s
    cpu["eskf_step"] = (time.process_time() - c0) / (len(samples) - 1) * 1e6
    filt = ComplementaryFilter(ComplementaryConfig())
    det = GaitPhaseDetector()
    c0 = time.process_time()
    for s in samples:
        filt.update_tuple(s, det.update(s))
    cpu["gait_and_complementary"] = (time.process_time() - c0) / len(samples) * 1e6
    cpu["adaptive_plus_eskf"] = cpu["adaptive_detector"] + cpu["eskf_step"]
    # batch: the walk tiled to 10 minutes at 200 Hz
    n_target = 200 * (60 if quick else 600)
    reps = math.ceil(n_target / len(imu))
    dt = float(np.median(np.diff(imu.t_s)))
    span = float(imu.t_s[-1] - imu.t_s[0]) + dt
    t = np.concatenate([imu.t_s + k * span for k in range(reps)])[:n_target]
    big = ImuSeries(
        t,
        np.tile(imu.accel_m_s2, (reps, 1))[:n_target],
        np.tile(imu.gyro_rad_s, (reps, 1))[:n_target],
        None if imu.mag_t is None else np.tile(imu.mag_t, (reps, 1))[:n_target],
    )
    times = []
    for _ in range(1 if quick else 3):
        t0 = time.perf_counter()
        track_foot(big, FootTrackConfig())
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    track_foot(big, replace(FootTrackConfig(), estimator="eskf"))
    eskf_batch_s = time.perf_counter() - t0
    return {
        "streaming_median_us_per_sample": stream_us,
        "streaming_p90_us_per_sample": float(np.percentile(per, 90)) / 1000.0,
        "streaming_samples": len(per),
        "eskf_streaming_median_us_per_sample": float(np.median(per_e)) / 1000.0,
        "eskf_streaming_p90_us_per_sample": float(np.percentile(per_e, 90)) / 1000.0,
        "cpu_us_per_sample": cpu,
        "load_avg_1min": os.getloadavg()[0],
        "batch_samples": n_target,
        "batch_duration_s_of_data": n_target / 200.0,
        "batch_s_best": min(times),
        "batch_s_all": times,
        "batch_default_config": f"{FootTrackConfig().detector} + {FootTrackConfig().estimator}",
        "batch_eskf_s": eskf_batch_s,
    }


# ---------------------------------------------------------------- locomotion (I2)
def locomotion(quick: bool) -> dict[str, Any]:
    try:
        import locomotion_fidelity  # type: ignore[import-not-found]
    except ImportError as exc:
        return {"available": False, "reason": f"benchmarks/locomotion_fidelity.py: {exc}"}
    try:
        return {"available": True, **locomotion_fidelity.run(quick)}
    except Exception as exc:  # a peer's failure is reported, not fatal
        return {"available": False, "reason": f"{type(exc).__name__}: {exc}"}


# ---------------------------------------------------------------- report
def table(title: str, rows: list[dict[str, Any]], cols: list[str]) -> str:
    def fmt(v: Any) -> str:
        return f"{v:.3f}" if isinstance(v, float) else str(v)

    cells = [[fmt(r.get(c, "")) for c in cols] for r in rows]
    width = [
        max(len(c), *(len(x[i]) for x in cells)) if cells else len(c) for i, c in enumerate(cols)
    ]
    lines = [title, "  ".join(c.ljust(w) for c, w in zip(cols, width, strict=True))]
    lines += ["  ".join(x.ljust(w) for x, w in zip(row, width, strict=True)) for row in cells]
    return "\n".join(lines)


def _json(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.integer | np.bool_):
        return x.item()
    return float(x)


def _f(v: Any, nd: int = 3) -> str:
    return f"{v:.{nd}f}" if isinstance(v, float) else str(v)


def markdown_tables(doc: dict[str, Any]) -> str:
    """Every estimator x detector on the real walks, in-sample beside out-of-sample (Markdown)."""
    cols = [
        ("sc_footprint_pct_max", 2),
        ("sc_strides_exact", 0),
        ("ps_armse_median_m", 3),
        ("ps_ratio_max", 1),
        ("ps_over_3x", 0),
        ("xio_loop_pct", 2),
        ("gmean_ratio", 2),
    ]
    rows = [
        [m["method"], which.replace("_", "-"), *[_f(m[which].get(k, ""), nd) for k, nd in cols]]
        for m in doc["real_walks"]["methods"]
        for which in ("in_sample", "out_of_sample")
    ]
    head = ["method", "figures", "SC footprint % (max)", "SC strides exact"]
    head += ["PyShoe median ARMSE m", "PyShoe worst × authors' best", "PyShoe walks > 3×"]
    sp = doc["speed"]
    return (
        md_table([*head, "xio loop %", "geo-mean ratio to target"], rows)
        + "\n\nstreaming cost: "
        + ", ".join(
            f"{k} {_f(v, 2)}"
            for k, v in sp.items()
            if k.endswith("us_per_sample") and not isinstance(v, dict)
        )
        + "; CPU time per sample (process_time over the loop): "
        + ", ".join(f"{k} {_f(v, 1)} us" for k, v in sp.get("cpu_us_per_sample", {}).items())
        + f"; load average {_f(doc['machine'].get('load_avg_1min'), 1)} -> "
        + f"{_f(doc['machine'].get('load_avg_1min_end'), 1)}"
        + "".join(
            f"; {', '.join(r['sections'])} rerun on {r['started']} at load average "
            f"{_f(r.get('load_avg_1min'), 1)} -> {_f(r.get('load_avg_1min_end'), 1)}"
            for r in doc["machine"].get("sections_rerun", [])
        )
    )


def print_real(real: dict[str, Any]) -> None:
    """The in-sample / out-of-sample table and the per-walk table of the default method."""
    for u in real["unreadable"]:
        print(f"UNREADABLE {u['kind']} {u['walk']}: {u['error']}")
    cols = [
        ("sc_footprint_pct_max", "SC fp% max", 2),
        ("sc_strides_exact", "SC strides exact", 0),
        ("ps_armse_median_m", "PS median m", 3),
        ("ps_ratio_max", "PS worst x best", 1),
        ("ps_over_3x", "PS >3x", 0),
        ("xio_loop_pct", "xio loop %", 2),
        ("gmean_ratio", "gmean ratio", 2),
    ]
    rows = []
    for m in real["methods"]:
        for which in ("in_sample", "out_of_sample"):
            r = {"method": m["method"], "figures": which.replace("_", "-")}
            r.update({lab: _f(m[which].get(k, ""), nd) for k, lab, nd in cols})
            rows.append(r)
    title = (
        "Real walks: every estimator x detector (in-sample: one setting picked on all walks; "
        "out-of-sample: leave-one-out)"
    )
    print(table(title, rows, ["method", "figures", *[lab for _, lab, _ in cols]]))
    ps_med = next((m["in_sample"].get("ps_authors_median_m") for m in real["methods"]), None)
    print(f"  PyShoe authors' per-walk best (in-sample optimum per walk): median {_f(ps_med)} m")
    default = f"{FootTrackConfig().detector} + {FootTrackConfig().estimator}"
    best = min(real["methods"], key=lambda m: m["out_of_sample"]["gmean_ratio"])["method"]
    why = {best: "best out-of-sample", "zupt + strapdown": "the previous default"}
    why[default] = "default"
    for name in dict.fromkeys([default, best, "zupt + strapdown"]):
        print_per_walk(real, name, why[name])


def print_per_walk(real: dict[str, Any], default: str, why: str) -> None:
    pw = real["per_walk"].get(default)
    if pw:
        rows = []
        for ri, ro in zip(pw["in_sample"], pw["out_of_sample"], strict=True):
            rows.append(
                {
                    "walk": ri["walk"],
                    "unit": ri.get("unit", ""),
                    "in-sample": _f(ri.get("error")),
                    "out-of-sample": _f(ro.get("error")),
                    "authors best": _f(ri.get("authors_best", "")),
                    "x best (oos)": _f(ro.get("ratio"), 2),
                    "strides": f"{ro.get('strides')}/{ro.get('strides_truth', '?')}",
                    "oos setting": ro.get("setting", ""),
                }
            )
        print()
        print(table(f"Per walk, {why} ({default})", rows, list(rows[0])))


def print_loco(loco: dict[str, Any]) -> None:
    print()
    rows = [{"variant": k, **{c: _f(v) for c, v in o.items()}} for k, o in loco["overall"].items()]
    if rows:
        print(
            table("Locomotion (foot only) on the PyShoe mocap walks, overall", rows, list(rows[0]))
        )
    rows = [{k: _f(v, 2) for k, v in r.items() if k not in ("cpu_s",)} for r in loco["per_walk"]]
    if rows:
        print(table("Locomotion on mocap, per walk", rows, list(rows[0])))


SECTIONS = (
    "orientation",
    "dead_reckoning_synthetic",
    "real_walks",
    "locomotion_on_mocap",
    "speed",
    "locomotion_fidelity",
)


def run_section(name: str, quick: bool) -> Any:
    if name == "orientation":
        return orientation_bench(quick)
    if name == "dead_reckoning_synthetic":
        return synthetic_dr(quick)
    if name == "real_walks":
        return run_real(DATA, quick)
    if name == "locomotion_on_mocap":
        return locomotion_on_mocap(load_walks(DATA, quick))
    if name == "speed":
        return speed_bench(quick)
    return locomotion(quick)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a fast smoke run")
    ap.add_argument(
        "--sections",
        default="",
        help=f"comma-separated subset of {','.join(SECTIONS)}: rerun only these and keep "
        "the rest of the existing results file",
    )
    args = ap.parse_args()
    quick = args.quick
    only = [x for x in args.sections.split(",") if x]
    unknown = sorted(set(only) - set(SECTIONS))
    if unknown:
        ap.error(f"unknown section(s) {', '.join(unknown)}; choose from {', '.join(SECTIONS)}")
    out = OUT_QUICK if quick else OUT
    load = os.getloadavg()[0]
    machine = {
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "load_avg_1min": load,
        "note": "shared machine: other processes were running"
        if load > 0.5
        else "machine mostly idle",
    }
    res: dict[str, Any] = {"benchmark": "inertial", "quick": quick, "machine": machine}
    if only:
        if not out.exists():
            ap.error(f"--sections needs an existing {out} to keep the other sections")
        res = json.loads(out.read_text(encoding="utf-8"))
        reruns = res["machine"].setdefault("sections_rerun", [])
        reruns.append(
            {
                "sections": only,
                "started": time.strftime("%Y-%m-%d %H:%M:%S"),
                "load_avg_1min": load,
            }
        )
    for name in SECTIONS:
        if not only or name in only:
            res[name] = run_section(name, quick)
    print(
        table(
            "Orientation RMS error (deg), synthetic foot IMU, no disturbance",
            res["orientation"],
            ["data", "method", "roll", "pitch", "yaw", "failed"],
        )
    )
    print()
    print(
        table(
            "Dead reckoning, synthetic walks (mean footprint error, % of distance)",
            res["dead_reckoning_synthetic"],
            ["data", "config", "distance_m", "strides", "error_pct", "end_error_pct"],
        )
    )
    print()
    print_real(res["real_walks"])
    print_loco(res["locomotion_on_mocap"])
    sp = res["speed"]
    print(
        f"Speed: streaming median {sp['streaming_median_us_per_sample']:.2f} us/sample "
        f"(p90 {sp['streaming_p90_us_per_sample']:.2f}); batch "
        f"{sp['batch_duration_s_of_data'] / 60:.0f} min at 200 Hz in {sp['batch_s_best']:.2f} s "
        f"({sp['batch_default_config']}; eskf {sp['batch_eskf_s']:.2f} s); adaptive + ESKF "
        f"streaming median {sp['eskf_streaming_median_us_per_sample']:.1f} us/sample "
        f"(p90 {sp['eskf_streaming_p90_us_per_sample']:.1f}); CPU time per sample "
        + ", ".join(f"{k} {v:.1f} us" for k, v in sp["cpu_us_per_sample"].items())
        + f" (load {sp['load_avg_1min']:.1f})"
    )
    loco = res["locomotion_fidelity"]
    if loco.get("available") and isinstance(loco.get("summary"), dict):
        keys = [
            "distance_error_pct_mean_abs",
            "distance_error_pct_worst",
            "turn90_yaw_error_deg_max",
            "signed_share",
            "head_yaw_rms_deg_mean",
        ]
        lrows = [
            {"variant": k, **{c: v.get(c, "") for c in keys}}
            for k, v in loco["summary"].items()
            if isinstance(v, dict)
        ]
        print(
            table(
                "Locomotion fidelity (benchmarks/locomotion_fidelity.py, helper I2)",
                lrows,
                ["variant", *keys],
            )
        )
        print(
            f"  locomotion streaming cost: {loco.get('streaming_cost')}; "
            f"10-min session: {loco.get('session')}"
        )
    else:
        print(f"Locomotion fidelity: not available ({loco.get('reason')})")
    if only:
        res["machine"]["sections_rerun"][-1]["load_avg_1min_end"] = os.getloadavg()[0]
    else:
        res["machine"]["load_avg_1min_end"] = os.getloadavg()[0]
    print(f"Machine: {res['machine']}")
    write_text_atomic(out, json.dumps(res, indent=2, default=_json) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
