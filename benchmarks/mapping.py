"""Mapping benchmark: freewalk's SLAM modes and the peers, side by side.

For each of the five real CARMEN logs and the simulated ballroom, court and corridor
walks (the simulated UTM-30LX carried around a loop), every method runs on the same
scans in the same process, and is scored against the ground truth:

- ATE RMSE after SE(2) alignment (and its along/across-track parts),
- relative translation / rotation error per step (per keyframe on the real logs) and
  per metre travelled (Kuemmerle-style, distance windows of 1 m), the end-point error,
- CPU ms per scan (p50, p95; one thread: BLAS/OpenMP pinned to 1 before numpy loads),
- peak traced memory (tracemalloc over the first scans; C++ peers' own heaps are not
  visible to tracemalloc and are therefore not counted: marked in the JSON).

Methods: freewalk point mode (the dissertation's three merge rules, and scan-to-scan),
freewalk line mode (``freewalk.mapping.slam_line``, when present), KISS-ICP (voxel
0.05 m, scan-matching.md 2.3) and small_gicp GICP chained scan to scan (the previous
step as the initial guess).  Plus the dissertation's Table 1 on a 1081-beam simulated
scan pair: brute force vs K-D tree vs K-D tree on the old scan down-sampled by 20.

    .venv/bin/python benchmarks/mapping.py            # full run
    .venv/bin/python benchmarks/mapping.py --quick    # a smoke run: few scans per log
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from collections.abc import Callable, Sequence  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from freewalk.core.messages import LaserScan  # noqa: E402
from freewalk.geometry.se2 import se2_compose, se2_inverse, se2_relative  # noqa: E402
from freewalk.logs.atomic import write_text_atomic  # noqa: E402
from freewalk.logs.carmen import read_carmen  # noqa: E402
from freewalk.logs.rooms import load_room  # noqa: E402
from freewalk.mapping.icp import IcpConfig, icp_point_to_point  # noqa: E402
from freewalk.mapping.merge import MergeConfig, merge_point_maps  # noqa: E402
from freewalk.mapping.metrics import evaluate  # noqa: E402
from freewalk.mapping.slam_point import PointSlam, PointSlamConfig  # noqa: E402
from freewalk.sim.laser import SimulatedLaser  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "carmen"
OUT = ROOT / "benchmarks" / "results" / "mapping.json"
PEERS_INSTALL = "pip install -e '.[peers]' (or make bench)"
REAL_LOGS = ["intel", "aces", "csail", "freiburg-079", "infinite-corridor"]
SIM_ROOMS = ["ballroom", "court", "corridor"]
LONGEST_FIRST = {"infinite-corridor": 9, "intel": 8, "freiburg-079": 7, "aces": 6, "csail": 5}

Stepper = Callable[[LaserScan], np.ndarray]  # one scan in, T_map_laser out


@dataclass
class Dataset:
    name: str
    scans: list[LaserScan]
    gt: np.ndarray  # (N, 3) true T_world_laser
    note: str


# ---------------------------------------------------------------- methods (factories)


def point_mode(merge: MergeConfig) -> Callable[[], Stepper]:
    def make() -> Stepper:
        slam = PointSlam(PointSlamConfig(merge=merge))
        return lambda scan: slam.update(scan).T_map_laser

    return make


def line_mode() -> Callable[[], Stepper] | None:
    try:
        from freewalk.mapping.slam_line import LineSlam
    except ImportError:
        return None

    def make() -> Stepper:
        slam = LineSlam()
        return lambda scan: np.asarray(slam.update(scan).T_map_laser, dtype=float)

    return make


def _xyz(scan: LaserScan) -> np.ndarray:
    p = scan.points_xy()
    return np.column_stack([p, np.zeros(len(p))]).astype(np.float64)


def kiss_icp() -> Callable[[], Stepper] | None:
    try:
        from kiss_icp.config import KISSConfig
        from kiss_icp.kiss_icp import KissICP
    except ImportError:
        return None

    def make() -> Stepper:
        cfg = KISSConfig()
        cfg.data.max_range = 50.0
        cfg.data.min_range = 0.1
        cfg.data.deskew = False
        cfg.mapping.voxel_size = 0.05
        odom = KissICP(cfg)

        def step(scan: LaserScan) -> np.ndarray:
            xyz = _xyz(scan)
            odom.register_frame(xyz, np.zeros(len(xyz)))
            T = odom.last_pose
            return np.array([T[0, 3], T[1, 3], np.arctan2(T[1, 0], T[0, 0])])

        return step

    return make


def small_gicp_chain() -> Callable[[], Stepper] | None:
    try:
        import small_gicp
    except ImportError:
        return None

    def make() -> Stepper:
        state: dict[str, np.ndarray] = {"pose": np.zeros(3), "vel": np.zeros(3)}
        prev: list[np.ndarray] = []

        def step(scan: LaserScan) -> np.ndarray:
            xyz = _xyz(scan)
            if prev and len(xyz) >= 10 and len(prev[0]) >= 10:
                v = state["vel"]
                init = np.eye(4)
                c, s = np.cos(v[2]), np.sin(v[2])
                init[:2, :2] = [[c, -s], [s, c]]
                init[:2, 3] = v[:2]
                res = small_gicp.align(
                    prev[0],
                    xyz,
                    init_T_target_source=init,
                    registration_type="GICP",
                    downsampling_resolution=0.05,
                    max_correspondence_distance=1.0,
                    num_threads=1,
                )
                T = res.T_target_source
                rel = np.array([T[0, 3], T[1, 3], np.arctan2(T[1, 0], T[0, 0])])
                state["vel"] = rel
                state["pose"] = se2_compose(state["pose"], rel)
            if len(xyz) >= 10:
                prev[:] = [xyz]
            return state["pose"].copy()

        return step

    return make


# ---------------------------------------------------------------- running and scoring


def run_method(make: Callable[[], Stepper], data: Dataset, mem_scans: int) -> dict[str, object]:
    step = make()
    poses, ms = [], []
    for scan in data.scans:
        t0 = time.process_time()
        poses.append(np.asarray(step(scan), dtype=float))
        ms.append(1000.0 * (time.process_time() - t0))
    P = np.array(poses)
    e = evaluate(P, data.gt)
    # memory: a second pass over the first scans under tracemalloc
    tracemalloc.start()
    step2 = make()
    for scan in data.scans[:mem_scans]:
        step2(scan)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    out: dict[str, object] = e.as_dict()
    out.update(_along_across(P, data.gt))
    est_len = float(np.sum(np.linalg.norm(np.diff(P[:, :2], axis=0), axis=1)))
    out.update(
        {
            "ms_p50": float(np.median(ms)),
            "ms_p95": float(np.percentile(ms, 95)),
            "peak_traced_mib": peak / 2**20,
            "memory_scans": min(mem_scans, len(data.scans)),
            "path_length_ratio": est_len / max(e.path_length_m, 1e-9),
        }
    )
    return out


def _along_across(P: np.ndarray, gt: np.ndarray) -> dict[str, float]:
    """ATE split into along-track and across-track parts (RMS), after SE(2) alignment."""
    from freewalk.mapping.metrics import align_se2, apply_alignment

    A = apply_alignment(align_se2(P, gt), P)
    d = A[:, :2] - gt[:, :2]
    tangent = np.gradient(gt[:, :2], axis=0)
    norm = np.linalg.norm(tangent, axis=1, keepdims=True)
    tangent = np.where(norm > 1e-9, tangent / np.maximum(norm, 1e-12), [1.0, 0.0])
    along = np.sum(d * tangent, axis=1)
    across = d[:, 0] * -tangent[:, 1] + d[:, 1] * tangent[:, 0]
    return {
        "ate_along_rms_m": float(np.sqrt(np.mean(along**2))),
        "ate_across_rms_m": float(np.sqrt(np.mean(across**2))),
    }


# ---------------------------------------------------------------- data


def real_log(name: str, limit: int | None) -> Dataset:
    log = read_carmen(DATA / f"{name}-corrected.log.gz")
    assert log.ground_truth is not None
    n = len(log.scans) if limit is None else min(limit, len(log.scans))
    note = f"{n} of {len(log.scans)} scans, {log.scans[0].n_beams} beams, every scan processed"
    return Dataset(name, log.scans[:n], log.ground_truth.poses[:n], note)


def sim_walk(room: str, length_m: float, seed: int) -> Dataset:
    try:
        from freewalk.sim.carrier import simulate_walk

        log = simulate_walk(load_room(room), "loop", length_m, seed=seed)
        assert log.ground_truth is not None
        note = f"freewalk.sim.carrier loop of {length_m:.0f} m, UTM-30LX at 40 Hz, seed {seed}"
        return Dataset(f"sim:{room}", log.scans, log.ground_truth.poses, note)
    except ImportError:
        return _own_loop(room, length_m, seed)


def _own_loop(room: str, length_m: float, seed: int) -> Dataset:
    """A scripted rectangular loop at 1.3 m/s (used only when the carrier is absent)."""
    plan = load_room(room)
    laser = SimulatedLaser(plan, seed=seed)
    x0, y0, x1, y1 = plan.bounds
    cx, cy = plan.center
    w, h = 0.6 * (x1 - x0), 0.6 * (y1 - y0)
    per = 2 * (w + h)
    s = np.arange(0.0, min(length_m, per), 1.3 / 40.0)
    pts = []
    for si in s:
        u = si % per
        if u < w:
            pts.append((cx - w / 2 + u, cy - h / 2, 0.0))
        elif u < w + h:
            pts.append((cx + w / 2, cy - h / 2 + u - w, np.pi / 2))
        elif u < 2 * w + h:
            pts.append((cx + w / 2 - (u - w - h), cy + h / 2, np.pi))
        else:
            pts.append((cx - w / 2, cy + h / 2 - (u - 2 * w - h), -np.pi / 2))
    gt = np.array(pts)
    scans = [laser.scan(i / 40.0, p) for i, p in enumerate(gt)]
    return Dataset(f"sim:{room}", scans, gt, f"own scripted loop of {s[-1]:.0f} m (no carrier)")


# ---------------------------------------------------------------- Table 1


def table1(repeats: int) -> dict[str, object]:
    """One map-building cycle (match + merge) on a 1081-beam pair, three search setups."""
    plan = load_room("court")
    laser = SimulatedLaser(plan, seed=11)
    c = np.asarray(plan.center, dtype=float)
    T_map_old = np.array([c[0], c[1], 0.3])
    T_old_new = np.array([0.11, 0.02, np.deg2rad(2.0)])  # as in scan-matching.md Table 7
    T_map_new = se2_compose(T_map_old, T_old_new)
    old = laser.scan(0.0, T_map_old)
    new = laser.scan(0.025, T_map_new)
    view = (new.angle_min_rad, new.angle_max_rad)
    truth = se2_inverse(T_old_new)  # T_new_old: moves the old scan into the new frame
    setups = {
        "brute force": IcpConfig(correspondence="brute", downsample_step=1),
        "K-D tree": IcpConfig(downsample_step=1),
        "down-sampled by 20 + K-D tree": IcpConfig(downsample_step=20, min_downsampled_points=0),
    }
    rows: dict[str, object] = {}
    for name, cfg in setups.items():
        times, res = [], None
        for _ in range(repeats if name != "brute force" else 1):
            t0 = time.process_time()
            res = icp_point_to_point(old.points_xy(), new.points_xy(), np.zeros(3), cfg)
            T_new_old = res.T_target_source
            merge_point_maps(_moved(old.points_xy(), T_new_old), new.points_xy(), np.zeros(3), view)
            times.append(time.process_time() - t0)
        assert res is not None
        err = se2_relative(truth, res.T_target_source)
        rows[name] = {
            "iterations": res.iterations,
            "seconds_per_cycle": float(np.median(times)),
            "error_m": float(np.hypot(err[0], err[1])),
            "error_deg": float(abs(np.rad2deg(err[2]))),
            "n_old": len(old.points_xy()),
            "n_new": len(new.points_xy()),
        }
    rows["dissertation_seconds"] = {
        "brute force": 127.49573576200,
        "K-D tree": 10.70492927460,
        "down-sampled by 20 + K-D tree": 1.13340847026,
    }
    return rows


def _moved(points: np.ndarray, T: np.ndarray) -> np.ndarray:
    from freewalk.geometry.se2 import se2_apply

    return se2_apply(T, points)


# ---------------------------------------------------------------- main


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="few scans per log: a smoke run")
    ap.add_argument("--only", nargs="*", default=None, help="dataset names to run")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument(
        "--markdown",
        type=Path,
        default=None,
        help="print the results of a mapping.json as a markdown table and exit",
    )
    ap.add_argument(
        "--update",
        action="store_true",
        help="keep the other datasets of an existing --out file (with --only)",
    )
    ap.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="datasets in parallel worker processes (ms are per-process CPU time)",
    )
    args = ap.parse_args(argv)
    if args.markdown is not None:
        print(markdown_table(json.loads(args.markdown.read_text())))
        return 0
    if args.quick and args.out == OUT:
        args.out = OUT.with_name("mapping_quick.json")  # a quick run never overwrites; git-ignored
    limit = 60 if args.quick else None
    sim_len = 12.0 if args.quick else 100.0
    mem_scans = 30 if args.quick else 100

    names = [
        n
        for n in REAL_LOGS + [f"sim:{r}" for r in SIM_ROOMS]
        if args.only is None or n in args.only
    ]
    load = os.getloadavg()
    t_start = time.time()
    # the longest datasets first, so that parallel workers finish together
    order = sorted(names, key=lambda n: -LONGEST_FIRST.get(n, 0))
    jobs = [(name, limit, sim_len, mem_scans) for name in order]
    if args.jobs > 1:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(args.jobs) as pool:
            done = pool.map(_run_dataset, jobs, chunksize=1)
    else:
        done = [_run_dataset(j) for j in jobs]
    by_name = dict(zip(order, done, strict=True))
    results: dict[str, object] = {n: by_name[n] for n in names}
    t1 = table1(repeats=3 if args.quick else 10)
    _print_table1(t1)
    doc = {
        "benchmark": "mapping",
        "quick": args.quick,
        "datasets": results,
        "table1": t1,
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpu_count": os.cpu_count(),
            "loadavg_at_start": load,
            "loadavg_at_end": os.getloadavg(),
            "note": "shared machine: other processes ran alongside; ms are CPU "
            "time of this process (one thread), which load inflates less "
            "than wall time",
        },
        "memory_note": "peak_traced_mib is tracemalloc's peak over the first memory_scans "
        "scans; allocations inside C++ (KISS-ICP, small_gicp) are not traced",
        "jobs": args.jobs,
        "wall_s": time.time() - t_start,
    }
    if args.update and args.out.exists():
        old = json.loads(args.out.read_text())
        merged = dict(old.get("datasets", {}))
        merged.update(results)
        doc["datasets"] = merged
        doc["updated"] = sorted(results)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(args.out, json.dumps(doc, indent=1, default=float))
    print(f"wrote {args.out}")
    return 0


def _methods() -> dict[str, Callable[[], Stepper] | None]:
    return {
        "freewalk point (3 merge rules)": point_mode(MergeConfig()),
        "freewalk point (scan-to-scan)": point_mode(MergeConfig(keep_radius_m=0.0)),
        "freewalk line": line_mode(),
        "KISS-ICP": kiss_icp(),
        "small_gicp GICP": small_gicp_chain(),
    }


def _run_dataset(job: tuple[str, int | None, float, int]) -> dict[str, object]:
    """Every method on one dataset, in this process (a worker when --jobs > 1)."""
    name, limit, sim_len, mem_scans = job
    data = sim_walk(name[4:], sim_len, seed=7) if name.startswith("sim:") else real_log(name, limit)
    methods: dict[str, object] = {}
    entry: dict[str, object] = {"note": data.note, "scans": len(data.scans), "methods": methods}
    for mname, make in _methods().items():
        if make is None:  # a visible row, with the command that installs the peer
            methods[mname] = f"not installed: {PEERS_INSTALL}"
            print(f"{name:19s} {mname:31s} {methods[mname]}")
            continue
        t0 = time.time()
        try:
            r = run_method(make, data, mem_scans)
        except Exception as exc:  # a peer that crashes is reported, not hidden
            r = {"error": f"{type(exc).__name__}: {exc}"}
        r["wall_s"] = time.time() - t0
        methods[mname] = r
        _print_row(name, mname, r)
    return entry


def markdown_table(doc: dict[str, Any]) -> str:
    """The results as a markdown table (one row per dataset and method)."""
    head = (
        "| data | method | ATE RMSE m | rel/step m (mean) | rel/step deg | rel/m m (mean) "
        "| end m | ms p50 | ms p95 | MiB |"
    )
    lines = [head, "|" + "---|" * 10]
    for dname, entry in doc["datasets"].items():
        for mname, r in entry["methods"].items():
            if not isinstance(r, dict) or "error" in r:
                lines.append(
                    f"| {dname} | {mname} | {r if isinstance(r, str) else r['error']} "
                    "| | | | | | | |"
                )
                continue
            lines.append(
                f"| {dname} | {mname} | {r['ate_m']['rmse']:.3f} | {r['rel_step_m']['mean']:.4f} "
                f"| {r['rel_step_deg']['mean']:.2f} | {r['rel_metre_m']['mean']:.3f} "
                f"| {r['end_point_m']:.2f} | {r['ms_p50']:.2f} | {r['ms_p95']:.2f} "
                f"| {r['peak_traced_mib']:.1f} |"
            )
    t1 = doc["table1"]
    lines += [
        "",
        "| Table 1 setup | iterations | s per cycle | dissertation s | error mm | error deg |",
        "|---|---|---|---|---|---|",
    ]
    for name, row in t1.items():
        if name == "dissertation_seconds":
            continue
        lines.append(
            f"| {name} | {row['iterations']} | {row['seconds_per_cycle']:.4f} | "
            f"{t1['dissertation_seconds'][name]:.2f} | {row['error_m'] * 1000:.1f} | "
            f"{row['error_deg']:.2f} |"
        )
    return "\n".join(lines)


def _fmt(v: object, spec: str) -> str:
    return format(v, spec) if isinstance(v, int | float) else str(v)


def _print_row(dataset: str, method: str, r: dict[str, object]) -> None:
    if "error" in r:
        print(f"{dataset:19s} {method:31s} ERROR {r['error']}")
        return
    ate = r["ate_m"]["rmse"]  # type: ignore[index]
    rs = r["rel_step_m"]["mean"]  # type: ignore[index]
    rd = r["rel_step_deg"]["mean"]  # type: ignore[index]
    rm = r["rel_metre_m"]["mean"]  # type: ignore[index]
    print(
        f"{dataset:19s} {method:31s} ATE {_fmt(ate, '7.3f')} m  rel/step {_fmt(rs, '6.4f')} m "
        f"{_fmt(rd, '5.2f')} deg  rel/m {_fmt(rm, '6.3f')} m  "
        f"end {_fmt(r['end_point_m'], '7.2f')} m  ms p50 {_fmt(r['ms_p50'], '6.2f')} "
        f"p95 {_fmt(r['ms_p95'], '6.2f')}  "
        f"mem {_fmt(r['peak_traced_mib'], '5.1f')} MiB",
        flush=True,
    )


def _print_table1(t1: dict[str, object]) -> None:
    print("Table 1 (one cycle, 1081-beam pair):")
    diss = t1["dissertation_seconds"]
    for name, row in t1.items():
        if name == "dissertation_seconds":
            continue
        print(
            f"  {name:32s} iterations {row['iterations']:3d}  {row['seconds_per_cycle']:.4f} s "  # type: ignore[index]
            f"(dissertation {diss[name]:.2f} s)  error {row['error_m'] * 1000:.1f} mm "  # type: ignore[index]
            f"{row['error_deg']:.2f} deg"
        )  # type: ignore[index]


if __name__ == "__main__":
    raise SystemExit(main())
