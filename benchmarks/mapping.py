"""Mapping benchmark: freewalk's default graph SLAM, the dissertation's variants and peers.

Three kinds of data, every method on the same scans, one process per (data, method) job
(so the CPU time and the peak memory are that job's own):

- ``bench:NAME``: the Freiburg SLAM benchmark (Kümmerle et al. 2009), the raw logs as ROS
  bags with every scan and the wheel odometry (intel, aces, fr079, mit-csail; all scans,
  no subsampling), scored by the relations metric (``freewalk.mapping.relations``, the
  laser mounting from the bag's tf_static): mean / std of the translational (m) and
  rotational (deg) error, the largest, the number off by more than 1 m.
- ``carmen:NAME``: the five corrected CARMEN keyframe logs (0.1-1 m apart): ATE after
  SE(2) alignment and the mean relative error per keyframe step against the corrected poses.
- ``sim:ROOM``: 100 m loops of the simulated UTM-30LX (1081 beams, 40 Hz).

Methods: ``default`` (``freewalk map``'s graph SLAM: scan-to-map front end with the bag's
odometry as a prior, keyframes, loop closure, gtsam), ``default-no-odometry`` (the same
without odometry, on the bags), the dissertation's ``line`` (real-time line SLAM, Ch.
III-G) and ``point`` (point SLAM, Ch. III-E, the three merge rules), and the peers that
install here: ``kiss-icp`` (voxel 0.05 m), ``small-gicp`` (GICP scan to scan), and
``yag-slam`` (a Karto-style graph SLAM from the package index) when it imports.

Times are CPU seconds of the job's process (one thread: BLAS pinned before numpy loads):
per scan mean and p99 of the whole method; for the graph SLAM also its front end alone and
its back end (loop search + optimisation) amortised per scan, and the optimisation time
alone.  Peak memory: the process's peak RSS (``ru_maxrss``, includes the loaded log).

Tuning and held-out split: every parameter of the default was chosen on the first 35 % of
each benchmark log's duration (relations whose first stamp lies there: ``in-sample``); the
rest (``held-out``) was not looked at while tuning.  Both are printed side by side.

    .venv/bin/python benchmarks/mapping.py --jobs 2                 # every missing job
    .venv/bin/python benchmarks/mapping.py --only bench:intel:default
    .venv/bin/python benchmarks/mapping.py --job bench:intel:default --trajectory-dir /tmp/t
    .venv/bin/python benchmarks/mapping.py --table                  # aggregate, print markdown
    .venv/bin/python benchmarks/mapping.py --quick       # smoke run -> mapping_quick.json
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Sequence  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from freewalk.core.messages import LaserScan  # noqa: E402
from freewalk.geometry.se2 import se2_compose  # noqa: E402
from freewalk.logs.atomic import write_text_atomic  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
RESULTS = ROOT / "benchmarks" / "results"
JOBS_DIR = RESULTS / "mapping"
BENCH = ["mit-csail", "aces", "fr079", "intel"]
CARMEN = ["intel", "aces", "csail", "freiburg-079", "infinite-corridor"]
SIM = ["ballroom", "court", "corridor"]
IN_SAMPLE_SHARE = 0.35  # relations whose t1 lies in the first 35 % of the log: tuning data
CARTOGRAPHER = {"mit-csail": 0.0319, "aces": 0.0375, "fr079": 0.0452, "intel": 0.0229}
METHODS_BENCH = [
    "default",
    "default-no-odometry",
    "line",
    "point",
    "kiss-icp",
    "small-gicp",
    "yag-slam",
]
METHODS_OTHER = ["default", "line", "point", "kiss-icp", "small-gicp"]


@dataclass
class Data:
    name: str
    scans: list[LaserScan]
    odometry: Any = None  # OdometryPrior
    T_base_laser: np.ndarray | None = None
    gt: np.ndarray | None = None  # carmen / sim: T_world_laser per scan
    relations: Any = None
    meta: dict[str, object] = field(default_factory=dict)


def load_data(name: str, limit: int | None) -> Data:
    kind, _, what = name.partition(":")
    if kind == "bench":
        from freewalk.logs.relations import read_relations
        from freewalk.logs.sources import load_laser_log
        from freewalk.mapping.odometry import OdometryPrior

        log = load_laser_log(DATA / "slam-benchmark" / f"{what}.bag")
        odo = log.odometry
        prior = (
            OdometryPrior.from_poses(odo.t_s, odo.poses, log.T_base_laser)
            if odo is not None
            else None
        )
        scans = log.scans[:limit] if limit else log.scans
        rel = read_relations(DATA / "slam-benchmark" / f"{what}.relations")
        meta = {"scans": len(scans), "of": len(log.scans), "beams": scans[0].n_beams}
        return Data(name, scans, prior, log.T_base_laser, None, rel, meta)
    if kind == "carmen":
        from freewalk.logs.carmen import read_carmen

        log = read_carmen(DATA / "carmen" / f"{what}-corrected.log.gz")
        assert log.ground_truth is not None
        n = min(limit, len(log.scans)) if limit else len(log.scans)
        return Data(name, log.scans[:n], gt=log.ground_truth.poses[:n], meta={"scans": n})
    if kind == "sim":
        from freewalk.logs.rooms import load_room
        from freewalk.sim.carrier import simulate_walk

        log = simulate_walk(load_room(what), "loop", 12.0 if limit else 100.0, seed=7)
        assert log.ground_truth is not None
        return Data(name, log.scans, gt=log.ground_truth.poses, meta={"scans": len(log.scans)})
    raise SystemExit(f"unknown data {name!r}")


# ---------------------------------------------------------------- methods
# each: (data) -> (poses (N, 3) T_map_laser, CPU s per scan (N,), extra figures)
Result = tuple[np.ndarray, np.ndarray, dict[str, object]]


def _stepper(data: Data, step: Callable[[LaserScan], np.ndarray]) -> Result:
    poses, cpu = [], []
    for scan in data.scans:
        t0 = time.process_time()
        poses.append(np.asarray(step(scan), dtype=float))
        cpu.append(time.process_time() - t0)
    return np.array(poses), np.array(cpu), {}


def m_default(data: Data, odometry: bool = True) -> Result:
    from freewalk.mapping.graph_slam import GraphSlam, GraphSlamConfig

    slam = GraphSlam(
        GraphSlamConfig(), data.odometry if odometry else None, clock=time.process_time
    )
    cpu = []
    for scan in data.scans:
        t0 = time.process_time()
        slam.update(scan)
        cpu.append(time.process_time() - t0)
    t0 = time.process_time()
    res = slam.result()
    final_s = time.process_time() - t0
    front = np.array([r.front_s for r in res.records])
    back = np.array([r.back_s for r in res.records])
    extra = {
        "front_ms_mean": 1e3 * float(front.mean()),
        "front_ms_p99": 1e3 * float(np.percentile(front, 99)),
        "back_ms_per_scan": 1e3 * float((back.sum() + final_s) / len(back)),
        "optimize_s": res.optimize_s,
        "keyframes": len(res.keyframe_poses),
        "loops": len(res.loops),
        "loops_proposed": res.loop_stats.proposed,
        "loops_gated_out": res.loop_stats.gated_out,
        "loops_unsupported": res.loop_stats.unsupported,
        "loops_accepted_online": res.loop_stats.accepted,
        "loops_dropped_by_gnc": res.loop_stats.dropped_by_gnc,
        "flagged": int(sum(not r.ok for r in res.records)),
        "searched": int(sum(r.searched for r in res.records)),
        "line_pair_share": float(np.mean([r.line_fraction for r in res.records])),
        "odometry_jumps": res.odometry_jumps,
        "odometry": bool(odometry and data.odometry is not None),
    }
    return res.trajectory.poses, np.array(cpu), extra


def m_line(data: Data) -> Result:
    from freewalk.mapping.slam_line import LineSlam

    slam = LineSlam()
    return _stepper(data, lambda s: slam.update(s).T_map_laser)


def m_point(data: Data) -> Result:
    from freewalk.mapping.slam_point import PointSlam

    slam = PointSlam()
    return _stepper(data, lambda s: slam.update(s).T_map_laser)


def _xyz(scan: LaserScan) -> np.ndarray:
    p = scan.points_xy()
    p = p[np.hypot(p[:, 0], p[:, 1]) <= 50.0]
    return np.column_stack([p, np.zeros(len(p))]).astype(np.float64)


def m_kiss(data: Data) -> Result:
    from kiss_icp.config import KISSConfig
    from kiss_icp.kiss_icp import KissICP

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

    return _stepper(data, step)


def m_gicp(data: Data) -> Result:
    import small_gicp

    state = {"pose": np.zeros(3), "vel": np.zeros(3)}
    prev: list[np.ndarray] = []

    def step(scan: LaserScan) -> np.ndarray:
        xyz = _xyz(scan)
        if prev and len(xyz) >= 10:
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

    return _stepper(data, step)


def m_yag(data: Data) -> Result:
    """yag-slam (Karto's matcher and SPA, from the package index), untuned: its default
    configuration, every scan given with the bag's odometry (laser frame) as its odom pose."""
    from yag_slam.graph_slam import GraphSlam as YagSlam
    from yag_slam.models import LocalizedRangeScan
    from yag_slam.scan_matching import Scan2DMatcherCpp

    if data.odometry is None:
        raise RuntimeError("yag-slam needs odometry: only the bench logs have it")
    # GraphSlam.default() passes the config dicts where matchers belong (0.3.0): build them
    slam = YagSlam(Scan2DMatcherCpp({}), Scan2DMatcherCpp({}, loop=True))
    scans_in, cpu = [], []
    for s in data.scans:
        t0 = time.process_time()
        T = data.odometry.pose_at(min(max(s.t_s, data.odometry.t_s[0]), data.odometry.t_s[-1]))
        T = se2_compose(T, data.odometry.T_base_laser)
        r = np.nan_to_num(np.asarray(s.ranges_m, dtype=float), nan=0.0, posinf=s.range_max_m)
        q = LocalizedRangeScan(
            r, s.angle_min_rad, s.angle_max_rad, s.angle_increment_rad,
            s.range_min_m, s.range_max_m, min(s.range_max_m, 30.0), T[0], T[1], T[2],
        )  # fmt: skip
        slam.process_scan(q)
        scans_in.append(q)
        cpu.append(time.process_time() - t0)
    poses = np.array(
        [[q.corrected_pose.x, q.corrected_pose.y, q.corrected_pose.euler[-1]] for q in scans_in]
    )
    return poses, np.array(cpu), {"note": "yag-slam 0.3.0 default config, untuned"}


METHODS: dict[str, Callable[[Data], Result]] = {
    "default": m_default,
    "default-no-odometry": lambda d: m_default(d, odometry=False),
    "line": m_line,
    "point": m_point,
    "kiss-icp": m_kiss,
    "small-gicp": m_gicp,
    "yag-slam": m_yag,
}


# ---------------------------------------------------------------- scoring


def score(data: Data, poses: np.ndarray) -> dict[str, object]:
    if data.relations is not None:
        from freewalk.mapping.relations import relation_errors

        rel = data.relations
        t = np.array([s.t_s for s in data.scans])
        t_cut = t[0] + IN_SAMPLE_SHARE * (t[-1] - t[0])
        out: dict[str, object] = {}
        parts = {
            "all": np.ones(len(rel), bool),
            "in_sample": rel.t1_s <= t_cut,
            "held_out": rel.t1_s > t_cut,
        }
        for part, m in parts.items():
            if not m.any():
                continue
            try:
                e = relation_errors(
                    t, poses, rel.t1_s[m], rel.t2_s[m], rel.motion[m], data.T_base_laser
                )
            except Exception as exc:  # no relation inside a short (quick) run
                out[part] = {"error": str(exc)}
                continue
            out[part] = {
                "n": e.scored,
                "unmatched": e.unmatched,
                "trans_mean_m": e.trans_mean_m,
                "trans_std_m": e.trans_std_m,
                "rot_mean_deg": e.rot_mean_deg,
                "rot_std_deg": e.rot_std_deg,
                "trans_max_m": e.trans_max_m,
                "over_1m": e.over(1.0),
            }
        return out
    from freewalk.mapping.metrics import evaluate

    assert data.gt is not None
    e = evaluate(poses, data.gt)
    return {
        "ate_rmse_m": e.ate_m.rmse,
        "rel_step_m": e.rel_step_m.mean,
        "rel_step_deg": float(np.degrees(e.rel_step_rad.mean)),
        "end_point_m": e.end_point_m,
    }


def run_job(
    data_name: str, method: str, quick: bool, trajectory: Path | None = None
) -> dict[str, object]:
    """Run one job; ``trajectory``: also write its poses (T_map_laser, TUM) there."""
    limit = 300 if quick else None
    data = load_data(data_name, limit)
    t0 = time.time()
    entry: dict[str, object] = {"data": data_name, "method": method, "meta": data.meta}
    try:
        poses, cpu, extra = METHODS[method](data)
    except ImportError as exc:  # a peer that is not installed is a visible row
        entry["error"] = f"not installed ({exc.name}): pip install -e '.[peers]' (or make bench)"
        return entry
    except Exception as exc:  # a peer that fails is reported, not hidden
        entry["error"] = f"{type(exc).__name__}: {exc}"
        return entry
    if trajectory is not None:
        from freewalk.geometry.trajectory import Trajectory2D
        from freewalk.logs.tum import write_tum_2d

        t = np.array([s.t_s for s in data.scans], dtype=float)
        write_tum_2d(trajectory, Trajectory2D(t, poses, frame="map", child_frame="laser"))
    entry.update(
        {
            "scores": score(data, poses),
            "cpu_ms_mean": 1e3 * float(cpu.mean()),
            "cpu_ms_p99": 1e3 * float(np.percentile(cpu, 99)),
            "scan_period_s": float(np.median(np.diff([s.t_s for s in data.scans]))),
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "wall_s": time.time() - t0,
            "loadavg": os.getloadavg(),
            **extra,
        }
    )
    return entry


# ---------------------------------------------------------------- jobs, table, main


def all_jobs() -> list[str]:
    jobs = [f"bench:{n}:{m}" for n in BENCH for m in METHODS_BENCH]
    jobs += [f"carmen:{n}:{m}" for n in CARMEN for m in METHODS_OTHER]
    jobs += [f"sim:{r}:{m}" for r in SIM for m in METHODS_OTHER]
    return jobs


def job_path(job: str, quick: bool) -> Path:
    return JOBS_DIR / ("quick" if quick else "full") / (job.replace(":", "__") + ".json")


def _one(job: str, quick: bool, trajectory_dir: Path | None = None) -> None:
    kind, name, method = job.split(":")
    tum = trajectory_dir / (job.replace(":", "__") + ".tum") if trajectory_dir else None
    entry = run_job(f"{kind}:{name}", method, quick, tum)
    path = job_path(job, quick)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(entry, indent=1, default=float))
    print(summary_line(entry), flush=True)


def summary_line(e: dict[str, Any]) -> str:
    head = f"{e['data']:22s} {e['method']:20s}"
    if "error" in e:
        return f"{head} ERROR {e['error']}"
    s = e["scores"]
    if "all" in s and "trans_mean_m" in s["all"]:
        a, i, h = s["all"], s.get("in_sample", {}), s.get("held_out", {})
        fig = (
            f"rel {a['trans_mean_m']:.4f}±{a['trans_std_m']:.4f} m {a['rot_mean_deg']:.2f} deg "
            f">1m {a['over_1m']} | in {i.get('trans_mean_m', float('nan')):.4f} "
            f"held {h.get('trans_mean_m', float('nan')):.4f}"
        )
    elif "ate_rmse_m" in s:
        fig = (
            f"ATE {s['ate_rmse_m']:.3f} m rel/step {s['rel_step_m']:.4f} m "
            f"{s['rel_step_deg']:.2f} deg"
        )
    else:
        fig = str(s)
    return f"{head} {fig} | cpu {e['cpu_ms_mean']:.2f} ms p99 {e['cpu_ms_p99']:.1f}"


def collect(quick: bool) -> dict[str, Any]:
    folder = job_path("x:y:z", quick).parent
    entries = [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]
    return {
        "benchmark": "mapping",
        "quick": quick,
        "in_sample_share": IN_SAMPLE_SHARE,
        "split": "parameters of the default tuned on relations with t1 in the first 35 % of "
        "each benchmark log (in_sample); held_out: the rest",
        "cartographer_trans_m": CARTOGRAPHER,
        "jobs": entries,
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "cpu_count": os.cpu_count(),
            "loadavg_at_collect": os.getloadavg(),
            "note": "2 cores shared with 7 other sessions: each job's loadavg is in its entry; "
            "CPU times are the job process's own",
        },
    }


def _f(v: object, spec: str) -> str:
    return format(v, spec) if isinstance(v, int | float) else "-"


def markdown_tables(doc: dict[str, Any]) -> str:
    """The Freiburg-benchmark table and the other data's table, in Markdown."""
    out = [
        "| log | method | rel. trans m (mean ± std) | rot deg (mean ± std) | max m | > 1 m "
        "| in-sample m | held-out m | CPU ms/scan mean | p99 | front ms mean | back ms/scan "
        "| optimise s | loops | MiB |",
        "|" + "---|" * 15,
    ]
    rows = [e for e in doc["jobs"] if e["data"].startswith("bench:")]
    other = [e for e in doc["jobs"] if not e["data"].startswith("bench:")]
    order = {m: k for k, m in enumerate(METHODS_BENCH)}
    for e in sorted(rows, key=lambda e: (BENCH.index(e["data"][6:]), order.get(e["method"], 99))):
        if "error" in e:
            out.append(f"| {e['data'][6:]} | {e['method']} | {e['error']} |" + " |" * 12)
            continue
        a, i, h = (
            e["scores"]["all"],
            e["scores"].get("in_sample", {}),
            e["scores"].get("held_out", {}),
        )
        out.append(
            f"| {e['data'][6:]} | {e['method']} | {a['trans_mean_m']:.4f} ± {a['trans_std_m']:.4f} "
            f"| {a['rot_mean_deg']:.2f} ± {a['rot_std_deg']:.2f} | {a['trans_max_m']:.2f} "
            f"| {a['over_1m']} | {_f(i.get('trans_mean_m'), '.4f')} "
            f"| {_f(h.get('trans_mean_m'), '.4f')} "
            f"| {e['cpu_ms_mean']:.2f} | {e['cpu_ms_p99']:.1f} "
            f"| {_f(e.get('front_ms_mean'), '.2f')} "
            f"| {_f(e.get('back_ms_per_scan'), '.2f')} | {_f(e.get('optimize_s'), '.1f')} "
            f"| {e.get('loops', '-')} | {e['peak_rss_mib']:.0f} |"
        )
    out += [
        "",
        "| data | method | ATE RMSE m | rel/step m | rel/step deg | end m "
        "| CPU ms/scan mean | p99 | MiB |",
        "|" + "---|" * 9,
    ]
    for e in sorted(other, key=lambda e: (e["data"], METHODS_OTHER.index(e["method"]))):
        if "error" in e:
            out.append(f"| {e['data']} | {e['method']} | {e['error']} |" + " |" * 6)
            continue
        s = e["scores"]
        out.append(
            f"| {e['data']} | {e['method']} | {s['ate_rmse_m']:.3f} | {s['rel_step_m']:.4f} "
            f"| {s['rel_step_deg']:.2f} | {s['end_point_m']:.2f} | {e['cpu_ms_mean']:.2f} "
            f"| {e['cpu_ms_p99']:.1f} | {e['peak_rss_mib']:.0f} |"
        )
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="300 scans per log: a smoke run")
    ap.add_argument("--only", nargs="*", default=None, help="jobs KIND:NAME:METHOD (or prefixes)")
    ap.add_argument("--jobs", type=int, default=1, help="job processes at once")
    ap.add_argument("--redo", action="store_true", help="rerun jobs that have a result")
    ap.add_argument("--table", action="store_true", help="only aggregate and print")
    ap.add_argument("--job", default=None, help="run one job KIND:NAME:METHOD in this process")
    ap.add_argument(
        "--trajectory-dir",
        type=Path,
        default=None,
        help="also write each job's trajectory (TUM, child frame laser) there: score it "
        "with `freewalk evaluate` (outside the repository: trajectories are not results)",
    )
    args = ap.parse_args(argv)
    if args.trajectory_dir is not None:
        args.trajectory_dir.mkdir(parents=True, exist_ok=True)
    if args.job is not None:
        _one(args.job, args.quick, args.trajectory_dir)
        return 0
    if not args.table:
        jobs = [
            j
            for j in all_jobs()
            if args.only is None or any(j == o or j.startswith(o) for o in args.only)
        ]
        todo = [j for j in jobs if args.redo or not job_path(j, args.quick).exists()]
        running: list[subprocess.Popen[bytes]] = []
        for j in todo:
            while len(running) >= args.jobs:
                running = [p for p in running if p.poll() is None]
                time.sleep(0.5)
            cmd = [sys.executable, __file__, "--job", j] + (["--quick"] if args.quick else [])
            if args.trajectory_dir is not None:
                cmd += ["--trajectory-dir", str(args.trajectory_dir)]
            running.append(subprocess.Popen(cmd))
        for p in running:
            p.wait()
    doc = collect(args.quick)
    out = RESULTS / ("mapping_quick.json" if args.quick else "mapping.json")
    write_text_atomic(out, json.dumps(doc, indent=1, default=float))
    print(markdown_tables(doc))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
