"""Every estimator x detector on every shared real walk, with leave-one-out for tuned settings.

Used by benchmarks/inertial.py.  The walks (../shared/data/imu/):

* SensorConnect (gait-driven): footprint error, % of distance (target <= 1 %), strides
  found against true (target: exact);
* PyShoe Vicon (42 walks): the authors' ARMSE (2D, after aligning start and initial
  heading; ``inertial.evaluation``) against their per-walk best (``best_error``);
  target: median <= the authors' median (0.043 m), no walk > 3x its authors' best;
* xio short_walk: loop closure, % of path (target <= 0.5 %).

Each walk's score is also expressed as a ratio to its target (footprint % / 1, ARMSE /
authors' best, loop % / 0.5), so walks of different kinds can be pooled.

**Settings chosen from data.**  A method with a grid (SHOE's gamma; the adaptive
detector's alpha and stance hold, for the strapdown also its floor, the minimum stance
and the fourth pass's longest swing) is scored at every grid point on every walk.  The
grid's candidate values themselves (alpha 0.2 / 0.3, floor 3.5 / 3.75, a 2 s stance
hold, a 20 ms minimum stance, a 10 s longest merged swing) were proposed after trying
settings on all the walks and looking at the worst ones, so leave-one-out guards the
choice among them, not the choice of the candidates.  *In-sample*: the grid
point with the lowest geometric-mean ratio over all walks, scored on all walks (labelled
in-sample: it saw them).  *Out-of-sample*: leave-one-out -- for each walk, the grid
point best on all the *other* walks, scored on that walk.
Methods without a grid have no data-chosen setting in this benchmark, except ``zupt``,
whose thresholds were chosen in an earlier issue on SensorConnect 31, 32, 34 and 35
(in-sample there; the other walks are out-of-sample for it), and the fourth pass's
0.3 s / 0.1 m, set by hand after looking at SensorConnect 31 and 45.

A file the benchmark cannot read is a row saying so, not a crash.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from freewalk.errors import FreewalkError
from freewalk.inertial.adaptive import AdaptiveConfig
from freewalk.inertial.evaluation import truth_error
from freewalk.inertial.pipeline import (
    FootTrackConfig,
    footprint_error,
    loop_closure_error,
    track_foot,
)
from freewalk.inertial.shoe import ShoeConfig
from freewalk.logs.sources import ImuLog, load_imu_log

TARGET_FOOTPRINT_PCT = 1.0
TARGET_LOOP_PCT = 0.5
SC_TUNED_ON = {
    "SensorConnectData_31",
    "SensorConnectData_32",
    "SensorConnectData_34",
    "SensorConnectData_35",
}


@dataclass
class Walk:
    name: str
    kind: str  # sensorconnect | pyshoe | xio
    log: ImuLog | None
    error: str = ""


def walk_files(data: Path, quick: bool) -> list[tuple[str, Path]]:
    sc = sorted((data / "gait-driven").glob("*.csv.gz"))
    ps = sorted((data / "pyshoe-vicon").glob("*.mat"))
    xio = sorted((data / "xio-gait-tracking").glob("*.csv.gz"))
    if quick:
        sc = [p for p in sc if p.name.startswith(("SensorConnectData_31", "SensorConnectData_45"))]
        ps = ps[::10]
    return (
        [("sensorconnect", p) for p in sc] + [("pyshoe", p) for p in ps] + [("xio", p) for p in xio]
    )


def load_walks(data: Path, quick: bool) -> list[Walk]:
    out = []
    for kind, p in walk_files(data, quick):
        name = p.name.split(".")[0]
        try:
            out.append(Walk(name, kind, load_imu_log(p)))
        except FreewalkError as exc:
            out.append(Walk(name, kind, None, f"{type(exc).__name__}: {exc}"))
    return out


def score(w: Walk, cfg: FootTrackConfig) -> dict[str, Any]:
    """The walk's figure, its ratio to the target, and stride counts."""
    assert w.log is not None
    t0 = time.process_time()
    try:
        tr = track_foot(w.log.imu, cfg)
    except FreewalkError as exc:
        return {"walk": w.name, "failed": str(exc), "ratio": math.inf}
    cpu = time.process_time() - t0
    m = w.log.meta
    row: dict[str, Any] = {
        "walk": w.name,
        "kind": w.kind,
        "cpu_s": cpu,
        "strides": tr.zupt.n_strides,
    }
    if w.kind == "pyshoe":
        e = truth_error(tr.zupt.positions_m, np.asarray(m["truth_positions_m"]))
        best = float(m["authors_best_error_m"])  # type: ignore[arg-type]
        row.update(
            error=e["armse_2d_m"],
            unit="m ARMSE",
            authors_best=best,
            ratio=e["armse_2d_m"] / best,
            path_m=e["path_length_truth_m"],
            mean_error_pct=e["mean_error_pct"],
        )
    elif "footprints_m" in m:
        e = footprint_error(tr, np.asarray(m["footprints_m"]), np.asarray(m["footprint_strides"]))
        row.update(
            error=e["mean_error_pct"],
            unit="% footprint",
            path_m=e["distance_truth_m"],
            strides_truth=e["strides_truth"],
            ratio=e["mean_error_pct"] / TARGET_FOOTPRINT_PCT,
        )
    else:
        lp = loop_closure_error(tr)
        row.update(
            error=lp["error_pct"],
            unit="% loop",
            path_m=lp["path_length_m"],
            ratio=lp["error_pct"] / TARGET_LOOP_PCT,
        )
    return row


@dataclass
class Method:
    name: str
    grid: list[tuple[str, FootTrackConfig]]  # (label, config); one entry = no data-chosen setting
    provenance: str = ""
    results: list[list[dict[str, Any]]] = field(default_factory=list)  # [grid][walk]


def _gmean(ratios: Iterable[float]) -> float:
    r = np.array([min(max(x, 1e-6), 1e6) for x in ratios], dtype=float)
    return float(np.exp(np.mean(np.log(r)))) if r.size else math.nan


def methods(quick: bool) -> list[Method]:
    """Every estimator x detector; grids are smaller for the (per-sample, slower) ESKF."""
    base = FootTrackConfig()
    out = []
    for est in ("strapdown", "eskf"):
        cfg = replace(base, estimator=est)
        big = est == "strapdown" and not quick
        gamma = [3e4, 1e5, 3e5, 1e6, 3e6] if big else [1e5, 1e6]
        # strapdown: alpha x floor x the stance hold (off, 2 s) x the minimum stance
        # (20, 40 ms) x the fourth pass's longest swing (0.3 s, hand-set on SC 31/45, or
        # 10 s: any fidget that does not move the foot); the second pass stays off (the
        # previous run's leave-one-out picked it off on every walk).  ESKF: alpha x the
        # stance hold at floor 4.5, ZARU off (the previous run: worse at every grid point)
        if est == "strapdown":
            grid = itertools.product(
                [0.2, 0.3] if not quick else [0.3],
                [3.5, 3.75] if not quick else [3.5],
                [0.0, 2.0],
                [0.02, 0.04] if not quick else [0.02],
                [0.3, 10.0] if not quick else [10.0],
                [False],
            )
        else:
            grid = itertools.product(
                [0.2, 0.3] if not quick else [0.3], [4.5], [0.0, 2.0], [0.04], [10.0], [False]
            )
        adaptive = [
            (
                f"alpha {a}, floor {f}, hold {h}, min stance {ms}, merge swing {mw}"
                + (", zaru" if za else ""),
                replace(
                    cfg,
                    detector="adaptive",
                    adaptive=AdaptiveConfig(alpha=a, floor=f, stance_hold_s=h, min_stance_s=ms),
                    recover_max_speed_m_s=0.0,
                    merge_swing_s=mw,
                    eskf=replace(cfg.eskf, zaru=za),
                ),
            )
            for a, f, h, ms, mw, za in grid
        ]
        out += [
            Method(
                f"gait (eq. 5.2) + {est}",
                [("-", replace(cfg, detector="gait"))],
                "dissertation rule, no data-chosen setting",
            ),
            Method(
                f"zupt + {est}",
                [("-", replace(cfg, detector="zupt", merge_swing_s=0.3))],
                "thresholds chosen earlier on SC 31/32/34/35, merge pass set on SC 31/45 "
                "(in-sample there)",
            ),
            Method(
                f"shoe + {est}",
                [
                    (f"gamma {g:g}", replace(cfg, detector="shoe", shoe=ShoeConfig(gamma=g)))
                    for g in gamma
                ],
                "gamma chosen by leave-one-out",
            ),
            Method(
                f"adaptive + {est}",
                adaptive,
                "alpha, the stance hold (strapdown: floor, the minimum stance, the merge "
                "pass's longest swing) by leave-one-out",
            ),
        ]
    return out


def evaluate(walks: list[Walk], meths: list[Method], log: Any = print) -> None:
    ok = [w for w in walks if w.log is not None]
    for m in meths:
        t0 = time.perf_counter()
        m.results = [[score(w, cfg) for w in ok] for _, cfg in m.grid]
        log(
            f"  scored {m.name}: {len(m.grid)} setting(s) x {len(ok)} walks "
            f"in {time.perf_counter() - t0:.0f} s"
        )


def in_and_out(m: Method) -> tuple[list[dict[str, Any]], list[dict[str, Any]], str]:
    """In-sample rows (one setting best on all), leave-one-out rows, and the in-sample pick."""
    R = np.array([[r["ratio"] for r in row] for row in m.results])  # [grid, walk]
    logs = np.log(np.clip(R, 1e-6, 1e6))
    best_all = int(np.argmin(logs.mean(axis=1)))
    ins = [dict(r, setting=m.grid[best_all][0]) for r in m.results[best_all]]
    if len(m.grid) == 1:
        return ins, ins, m.grid[0][0]
    outs = []
    n = R.shape[1]
    for j in range(n):
        others = np.r_[0:j, j + 1 : n]
        g = int(np.argmin(logs[:, others].mean(axis=1)))
        outs.append(dict(m.results[g][j], setting=m.grid[g][0]))
    return ins, outs, m.grid[best_all][0]


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    sc = [r for r in rows if r.get("kind") == "sensorconnect"]
    ps = [r for r in rows if r.get("kind") == "pyshoe"]
    xio = [r for r in rows if r.get("kind") == "xio"]
    s: dict[str, Any] = {"gmean_ratio": _gmean(r["ratio"] for r in rows)}
    if sc:
        s["sc_footprint_pct_max"] = max(r["error"] for r in sc)
        s["sc_footprint_pct_mean"] = float(np.mean([r["error"] for r in sc]))
        s["sc_strides_exact"] = (
            f"{sum(r['strides'] == r.get('strides_truth') for r in sc)}/{len(sc)}"
        )
    if ps:
        s["ps_armse_median_m"] = float(np.median([r["error"] for r in ps]))
        s["ps_ratio_max"] = max(r["ratio"] for r in ps)
        s["ps_over_3x"] = sum(r["ratio"] > 3 for r in ps)
        s["ps_authors_median_m"] = float(np.median([r["authors_best"] for r in ps]))
    if xio:
        s["xio_loop_pct"] = xio[0]["error"]
    return s


def run(data: Path, quick: bool, log: Any = print) -> dict[str, Any]:
    walks = load_walks(data, quick)
    unreadable = [
        {"walk": w.name, "kind": w.kind, "error": w.error} for w in walks if w.log is None
    ]
    meths = methods(quick)
    evaluate(walks, meths, log)
    table = []
    per_walk: dict[str, Any] = {}
    for m in meths:
        ins, outs, pick = in_and_out(m)
        si, so = summarise(ins), summarise(outs)
        table.append(
            {
                "method": m.name,
                "provenance": m.provenance,
                "in_sample_setting": pick,
                "in_sample": si,
                "out_of_sample": so,
            }
        )
        per_walk[m.name] = {
            "in_sample": ins,
            "out_of_sample": outs,
            "grid": [g for g, _ in m.grid],
            "ratios": [[r["ratio"] for r in row] for row in m.results],
        }
    return {
        "walks": [w.name for w in walks if w.log is not None],
        "unreadable": unreadable,
        "methods": table,
        "per_walk": per_walk,
    }


# ---------------------------------------------------------------- item 5: locomotion on mocap
def _travel_heading_errors_deg(
    t_virtual: np.ndarray,
    xy_virtual: np.ndarray,
    t_true: np.ndarray,
    xy_true: np.ndarray,
    step_s: float = 1.0,
    min_move_m: float = 0.3,
) -> np.ndarray:
    """Direction-of-travel error over successive ``step_s`` windows (both paths moved >= min)."""
    edges = np.arange(t_virtual[0], t_virtual[-1], step_s)
    out = []
    for a, b in itertools.pairwise(edges):
        i0, i1 = np.searchsorted(t_virtual, [a, b])
        j0, j1 = np.searchsorted(t_true, [a, b])
        i1, j1 = min(i1, len(t_virtual) - 1), min(j1, len(t_true) - 1)
        dv = xy_virtual[i1] - xy_virtual[i0]
        dt = xy_true[j1] - xy_true[j0]
        if np.linalg.norm(dv) >= min_move_m and np.linalg.norm(dt) >= min_move_m:
            ang = math.atan2(dv[0] * dt[1] - dv[1] * dt[0], dv @ dt)
            out.append(math.degrees(ang))
    return np.asarray(out, dtype=float)


def locomotion_on_mocap(walks: list[Walk], frame_hz: float = 60.0) -> dict[str, Any]:
    """freewalk.locomotion, foot only, on the PyShoe walks: the virtual body's path vs the mocap.

    The virtual path (``position_xy_m`` of each 60 Hz frame, the ``locomotion`` frame) and the
    mocap foot path at the same times are aligned as everywhere here (start point and initial
    heading, ``inertial.evaluation``), then compared: horizontal position error per frame, the
    distance ratio, and the direction-of-travel error over 1 s windows.  Two variants: the
    dissertation's defaults and ``FootConfig(drift_learning_rate=0.5)`` (chosen in an earlier
    issue on the SensorConnect walks; out-of-sample here), each also with the sensor's
    mounting yaw on the shoe (``foot_mount_yaw_deg``) set to what ``track`` measures on the
    same walk from the IMU alone (the heading offset between the sensor's x and the
    direction of travel; the mocap is not used): Ch. V reads the step direction from the
    gyro axes, which needs x along the foot, and on these walks the VN-100 sits 15-60 deg off.
    """
    from freewalk.inertial.evaluation import align_start_heading
    from freewalk.locomotion.foot import FootConfig
    from freewalk.locomotion.interface import LocomotionConfig, run_locomotion

    variants = {
        "dissertation": LocomotionConfig(),
        "drift-learn 0.5": LocomotionConfig(foot=FootConfig(drift_learning_rate=0.5)),
        "dissertation, mount from track": LocomotionConfig(),
        "drift-learn 0.5, mount from track": LocomotionConfig(
            foot=FootConfig(drift_learning_rate=0.5)
        ),
    }
    rows = []
    for w in walks:
        if w.kind != "pyshoe" or w.log is None:
            continue
        imu = w.log.imu
        gt = np.asarray(w.log.meta["truth_positions_m"])
        frames_t = np.arange(imu.t_s[0], imu.t_s[-1], 1.0 / frame_hz)
        true_xy = np.column_stack([np.interp(frames_t, imu.t_s, gt[:, k]) for k in range(3)])
        true_path = float(np.sum(np.linalg.norm(np.diff(true_xy[:, :2], axis=0), axis=1)))
        # the sensor's yaw on the shoe, as ``track`` measures it (IMU only, whole walk)
        mount = math.degrees(track_foot(imu).heading_offset_rad)
        for name, cfg in variants.items():
            if "mount" in name:
                cfg = replace(cfg, foot_mount_yaw_deg=mount)
            t0 = time.process_time()
            frames = run_locomotion(imu, None, frames_t, cfg)
            cpu = time.process_time() - t0
            v = np.array([[*f.position_xy_m, 0.0] for f in frames])
            est, ref, _ = align_start_heading(v, true_xy)
            e = np.linalg.norm(est[:, :2] - ref[:, :2], axis=1)
            vpath = float(np.sum(np.linalg.norm(np.diff(v[:, :2], axis=0), axis=1)))
            hd = _travel_heading_errors_deg(frames_t, est[:, :2], frames_t, ref[:, :2])
            # the literal Ch. V foot-driven position (no stride smoothing)
            sp = np.array([[*f.step_position_xy_m, 0.0] for f in frames])
            sest, sref, _ = align_start_heading(sp, true_xy)
            se = np.linalg.norm(sest[:, :2] - sref[:, :2], axis=1)
            shd = _travel_heading_errors_deg(frames_t, sest[:, :2], frames_t, sref[:, :2])
            rows.append(
                {
                    "walk": w.name,
                    "variant": name,
                    "true_path_m": true_path,
                    "virtual_path_m": vpath,
                    "distance_error_pct": 100 * (vpath - true_path) / true_path,
                    "position_error_mean_m": float(e.mean()),
                    "position_error_max_m": float(e.max()),
                    "end_error_m": float(e[-1]),
                    "heading_error_rms_deg": float(np.sqrt(np.mean(hd**2)))
                    if hd.size
                    else math.nan,
                    "heading_error_max_deg": float(np.abs(hd).max()) if hd.size else math.nan,
                    "step_position_error_mean_m": float(se.mean()),
                    "step_heading_error_rms_deg": float(np.sqrt(np.mean(shd**2)))
                    if shd.size
                    else math.nan,
                    "body_turn_deg": math.degrees(frames[-1].body_yaw_rad) if frames else 0.0,
                    "foot_turn_deg": math.degrees(frames[-1].real_heading_rad) if frames else 0.0,
                    "steps": frames[-1].n_steps if frames else 0,
                    "mount_deg": mount if "mount" in name else 0.0,
                    "cpu_s": cpu,
                }
            )
    overall = {}
    for name in variants:
        r = [x for x in rows if x["variant"] == name]
        if not r:
            continue
        overall[name] = {
            "walks": len(r),
            "position_error_mean_m_median": float(
                np.median([x["position_error_mean_m"] for x in r])
            ),
            "position_error_mean_m_worst": max(x["position_error_mean_m"] for x in r),
            "distance_error_pct_median_abs": float(
                np.median([abs(x["distance_error_pct"]) for x in r])
            ),
            "heading_error_rms_deg_median": float(
                np.nanmedian([x["heading_error_rms_deg"] for x in r])
            ),
            "heading_error_max_deg_worst": float(
                np.nanmax([x["heading_error_max_deg"] for x in r])
            ),
            "walks_heading_rms_over_60_deg": sum(x["heading_error_rms_deg"] > 60 for x in r),
            "step_position_error_mean_m_median": float(
                np.median([x["step_position_error_mean_m"] for x in r])
            ),
            "step_position_error_mean_m_worst": max(x["step_position_error_mean_m"] for x in r),
            "step_heading_error_rms_deg_median": float(
                np.nanmedian([x["step_heading_error_rms_deg"] for x in r])
            ),
            "step_walks_heading_rms_over_60_deg": sum(
                x["step_heading_error_rms_deg"] > 60 for x in r
            ),
        }
    return {"per_walk": rows, "overall": overall}
