"""The redirected-walking simulation loop and its metrics (the field's protocol, ref. 3.1-3.3).

Each frame (dt = 0.05 s, pasumi's timestep; the toolkits use 60 Hz):

1. outside a reset, the walker decides (speed, yaw rate) from its VIRTUAL pose
   and the next virtual waypoint; real and virtual poses move by the same body
   motion (the virtual step scaled by the last translation gain);
2. the controller sees the motion and what it may know -- the real pose and the
   room, or a simulated UTM-30LX scan from the real pose -- and returns the
   injected yaw rate (base.py convention: the virtual heading decreases by
   rate x dt; the walker's next correction turns the real user) or a reset;
3. during a reset the walker turns in place at 90 deg/s; ``ResetExecution``
   rotates the world so the virtual heading turns 360 deg; the path is paused.

The walls are physical: if a step would take the real user out of the walkable
area without the controller having asked for a reset, the step is undone and a
reset is forced, turning the user away from the wall (counted in ``forced_resets``;
a controller that sees the boundary has none).

Per-frame limit check: outside resets, every frame's injected rate and
translation gain are compared with what the controller's limits preset allows
for that frame's motion (``Limits.violation``); frames above it are counted in
``limit_violations`` (zero for every controller: tests/sim/test_limit_check.py).
Metrics follow OpenRDW's StatisticsLogger: virtual distance between resets is
virtual distance / (resets + 1), counting the stretch before the first and after
the last reset.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError, RoomError
from freewalk.redirect.base import Controller, Observation, RoomBoundary, UserMotion
from freewalk.redirect.limits import Limits
from freewalk.redirect.resets import ResetExecution, turn_away_request
from freewalk.sim.laser import LaserConfig, SimulatedLaser
from freewalk.sim.paths import VirtualPath
from freewalk.sim.ultrasonic import UltrasonicRing
from freewalk.sim.virtual_worlds import place_world
from freewalk.sim.walkers import HumanWalker, ToolkitWalker, place_path
from freewalk.world.floorplan import FloorPlan


@dataclass(frozen=True)
class SimConfig:
    """Simulation settings (shared/reference/redirected-walking.md 3.1)."""

    dt_s: float = 0.05
    laser_beams: int = 1081  # the UTM-30LX; the bench may use fewer and says so
    reset_turn_rate_deg_s: float = 90.0
    max_resets: int = 1000  # OpenRDW: a trial above 1000 resets is invalid
    max_time_factor: float = 4.0  # give up after factor x path length / speed + 600 s
    record_every: int = 1  # keep every k-th frame's poses in the result
    range_sensor: str = "laser"  # "laser" (UTM-30LX) | "ultrasonic" (the ring, sim/ultrasonic.py)


@dataclass
class RunResult:
    """One run's metrics and the real and virtual trajectories (frame ``map``)."""

    metrics: dict[str, Any]
    real_xy: FloatArray
    virtual_xy: FloatArray
    t_s: FloatArray = field(default_factory=lambda: np.zeros(0))
    resets_xy: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))


def bench_laser_config(n_beams: int) -> LaserConfig:
    """The UTM-30LX's 270-degree field of view with n_beams beams."""
    if n_beams < 3:
        raise ConfigError(f"the simulated laser needs at least 3 beams, got {n_beams}")
    return LaserConfig(n_beams=n_beams, angle_increment_rad=math.radians(270.0) / (n_beams - 1))


RANGE_SENSORS = ("laser", "ultrasonic")


def make_range_sensor(
    plan: FloorPlan, cfg: SimConfig, seed: int
) -> SimulatedLaser | UltrasonicRing:
    """The scan source of laser controllers: the UTM-30LX model or the ultrasonic ring."""
    if cfg.range_sensor == "laser":
        return SimulatedLaser(plan, bench_laser_config(cfg.laser_beams), seed=seed)
    if cfg.range_sensor == "ultrasonic":
        return UltrasonicRing(plan, seed=seed)
    raise ConfigError(
        f"unknown range sensor '{cfg.range_sensor}'; choose one of {', '.join(RANGE_SENSORS)}"
    )


def simulate_run(
    plan: FloorPlan,
    controller: Controller,
    path: VirtualPath,
    walker: ToolkitWalker | HumanWalker | None = None,
    start: FloatArray | None = None,
    config: SimConfig | None = None,
    seed: int = 0,
    virtual_world: FloorPlan | None = None,
) -> RunResult:
    """Walk one virtual path in the room under the controller; return metrics and paths.

    ``start`` = [x, y, theta] in ``map`` (default: the room centre facing +x);
    the virtual frame coincides with ``map`` at the start.  RoomError when the
    start lies outside the walkable area.  ``virtual_world`` (path frame, walls
    the virtual user sees; sim/virtual_worlds.py) is placed at the start and given
    to the controllers that read it (ARC); None = an open virtual world.
    """
    cfg = config or SimConfig()
    walker = walker or ToolkitWalker()
    room = RoomBoundary.from_plan(plan)
    real = np.array(start if start is not None else [*plan.center, 0.0], dtype=float)
    if not room.contains(real[:2]):
        raise RoomError(
            f"start ({real[0]:.2f}, {real[1]:.2f}) m is outside the walkable area", path=plan.name
        )
    virt = real.copy()
    wps = place_path(path.waypoints_xy, real)
    vworld = (
        RoomBoundary.from_plan(place_world(virtual_world, real))
        if virtual_world is not None
        else None
    )
    laser = make_range_sensor(plan, cfg, seed) if controller.needs_scan else None
    controller.reset_state()
    limits: Limits | None = getattr(controller, "limits", None)
    dt = cfg.dt_s
    reset_step = math.radians(cfg.reset_turn_rate_deg_s) * dt
    speed = getattr(walker, "speed_m_s", 1.0)
    t_max = cfg.max_time_factor * path.length_m / speed + 600.0
    acc: defaultdict[str, float] = defaultdict(float)
    faults = Counter[str]()
    kinds = Counter[str]()
    peak = 0.0
    gt = 1.0
    wi = 1
    t = 0.0
    execution: ResetExecution | None = None
    rec_real, rec_virt, rec_t = [real[:2].copy()], [virt[:2].copy()], [0.0]
    resets_xy: list[FloatArray] = []
    frame = 0
    while wi < len(wps) and t < t_max and acc["resets"] < cfg.max_resets:
        frame += 1
        t += dt
        if execution is not None:
            # Reset: turn in place; the world turns so the virtual heading goes round once.
            dth = execution.turn_command_rad(reset_step)
            real[2] += dth
            inj = execution.step(dth)
            virt[2] += dth - inj
            acc["time_in_resets_s"] += dt
            acc["reset_rotation_rad"] += abs(inj)
            if execution.done:
                execution = None
        else:
            # The walker follows the virtual path.
            v, w = walker.command(virt, wps[wi], dt)
            real[2] += w * dt
            virt[2] += w * dt
            step_xy = v * dt * np.array([math.cos(real[2]), math.sin(real[2])])
            if v > 0.0 and not room.contains(real[:2] + step_xy):
                # A wall: undo the step and force a 2:1 reset.
                acc["forced_resets"] += 1
                acc["resets"] += 1
                kinds["forced"] += 1
                execution = ResetExecution(turn_away_request(real[:2], float(real[2]), room))
                resets_xy.append(real[:2].copy())
                continue
            real[:2] += step_xy
            virt[:2] += gt * v * dt * np.array([math.cos(virt[2]), math.sin(virt[2])])
            acc["real_distance_m"] += v * dt
            acc["virtual_distance_m"] += gt * v * dt
            if walker.reached(virt, wps[wi]):
                wi += 1
            # The controller: injected rotation or a reset.
            scan = laser.scan(t, real) if laser is not None else None
            motion = UserMotion(
                t_s=t,
                dt_s=dt,
                linear_speed_m_s=v,
                angular_speed_rad_s=w,
                heading_rad=float(real[2]),
            )
            obs = Observation(
                scan=scan, T_map_base=real.copy(), T_virtual_base=virt.copy(), virtual_world=vworld
            )
            st = controller.step(motion, obs)
            if st.fault:
                faults[st.fault] += 1
            if st.reset is not None:
                acc["resets"] += 1
                kinds[st.reset.kind] += 1
                execution = ResetExecution(st.reset)
                resets_xy.append(real[:2].copy())
                gt = 1.0
            else:
                inj = st.injected_yaw_rate_rad_s
                if limits is not None and limits.violation(inj, st.translation_gain, v, w):
                    acc["limit_violations"] += 1  # the per-frame limit check
                virt[2] -= inj * dt
                acc["injected_rotation_rad"] += abs(inj) * dt
                peak = max(peak, abs(inj))
                gt = st.translation_gain
        if frame % cfg.record_every == 0:
            rec_real.append(real[:2].copy())
            rec_virt.append(virt[:2].copy())
            rec_t.append(t)
    real_xy, virt_xy = np.array(rec_real), np.array(rec_virt)
    metrics = _metrics(plan, path, acc, faults, kinds, peak, t, wi >= len(wps), real_xy, virt_xy)
    return RunResult(
        metrics=metrics,
        real_xy=real_xy,
        virtual_xy=virt_xy,
        t_s=np.array(rec_t),
        resets_xy=np.array(resets_xy).reshape(-1, 2),
    )


def _metrics(
    plan: FloorPlan,
    path: VirtualPath,
    acc: dict[str, float],
    faults: Counter[str],
    kinds: Counter[str],
    peak: float,
    t: float,
    completed: bool,
    real_xy: FloatArray,
    virt_xy: FloatArray,
) -> dict[str, Any]:
    """The per-run metrics (OpenRDW StatisticsLogger names where they exist)."""
    wall = plan.distance_to_boundary(real_xy)
    centre = np.hypot(*(real_xy - plan.center).T)
    outside = ~plan.contains(virt_xy)
    beyond = plan.distance_to_boundary(virt_xy[outside]) if np.any(outside) else np.zeros(1)
    resets = int(acc["resets"])
    vd = float(acc["virtual_distance_m"])
    return {
        "path": path.name,
        "path_length_m": round(path.length_m, 3),
        "completed": bool(completed),
        "virtual_distance_m": vd,
        "real_distance_m": float(acc["real_distance_m"]),
        "resets": resets,
        "forced_resets": int(acc["forced_resets"]),
        "limit_violations": int(acc["limit_violations"]),
        "reset_kinds": dict(kinds),
        "resets_per_100m": 100.0 * resets / vd if vd > 0 else 0.0,
        "mean_virtual_distance_between_resets_m": vd / (resets + 1),
        "min_wall_distance_m": float(wall.min()),
        "mean_wall_distance_m": float(wall.mean()),
        "mean_center_distance_m": float(centre.mean()),
        "injected_rotation_deg": math.degrees(acc["injected_rotation_rad"]),
        "reset_rotation_deg": math.degrees(acc["reset_rotation_rad"]),
        "peak_injected_rate_deg_s": math.degrees(peak),
        "time_s": t,
        "time_in_resets_s": float(acc["time_in_resets_s"]),
        "faults": dict(faults),
        "virtual_extent_m": float(np.max(np.hypot(*(virt_xy - virt_xy[0]).T))),
        "virtual_max_beyond_walls_m": float(beyond.max()),
        "real_left_room": bool(np.any(~plan.contains(real_xy))),
    }


SUMMARY_KEYS = (
    "virtual_distance_m",
    "real_distance_m",
    "resets",
    "resets_per_100m",
    "mean_virtual_distance_between_resets_m",
    "min_wall_distance_m",
    "mean_wall_distance_m",
    "injected_rotation_deg",
    "peak_injected_rate_deg_s",
    "time_in_resets_s",
    "forced_resets",
    "limit_violations",
)


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over runs (min for min_wall_distance_m), with 95% intervals of the means."""
    out: dict[str, Any] = {"runs": len(runs)}
    for key in SUMMARY_KEYS:
        if not all(key in r for r in runs):
            continue  # e.g. runs recorded before the key existed
        vals = np.array([float(r[key]) for r in runs])
        if key == "min_wall_distance_m":
            out[key] = float(vals.min())
            continue
        out[key] = float(vals.mean())
        out[key + "_ci95"] = ci95(vals)
    return out


def ci95(vals: FloatArray) -> float:
    """Half-width of the 95% interval of the mean (Student t; 0 for one value)."""
    n = len(vals)
    if n < 2:
        return 0.0
    from scipy.stats import t as student_t

    return float(student_t.ppf(0.975, n - 1) * np.std(vals, ddof=1) / math.sqrt(n))
