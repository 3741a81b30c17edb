"""Batches of redirected-walking runs: one room, one controller, N seeded paths.

``simulate(SimulateRequest(...))`` is the library function behind ``freewalk simulate``; the
benchmark calls it per (room, controller, limits) with the same seeds, so every
controller walks the same virtual paths.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from freewalk.errors import ConfigError
from freewalk.logs.rooms import load_room
from freewalk.logsetup import get_logger, stage
from freewalk.redirect.registry import make_controller
from freewalk.sim.multi import simulate_multi
from freewalk.sim.paths import VirtualPath, make_path
from freewalk.sim.rdw import RANGE_SENSORS, RunResult, SimConfig, simulate_run, summarize
from freewalk.sim.srl_net import load_srl_policy
from freewalk.sim.virtual_worlds import make_virtual_world, random_walk_inside
from freewalk.sim.walkers import HumanWalker, ToolkitWalker, make_walker
from freewalk.world.floorplan import FloorPlan

logger = get_logger(__name__)


@dataclass
class SimulationReport:
    """The JSON-ready report and the runs' results (trajectories for plotting)."""

    report: dict[str, Any]
    results: list[RunResult]


def parse_start(text: str | None) -> np.ndarray | None:
    """'x,y,heading_deg' -> [x, y, theta_rad]; None passes through."""
    if text is None:
        return None
    parts = text.split(",")
    try:
        x, y, h = (float(p) for p in parts)
    except ValueError:
        raise ConfigError(
            f"--start must be 'x,y,heading_deg' in metres and degrees, got '{text}'"
        ) from None
    return np.array([x, y, math.radians(h)])


@dataclass(frozen=True, eq=False)
class SimulateRequest:
    """What ``freewalk simulate`` runs: ``paths`` seeded virtual paths (seed, seed + 1, ...).

    ``walkers`` > 1 puts that many people in the room at once (sim/multi.py), each
    with their own controller and path (walker k of trial i walks seed + i + 1000 k);
    ``range_sensor`` is what laser controllers see (``laser`` | ``ultrasonic``);
    ``srl_models`` the folder of OpenRDW's SRL networks (or $FREEWALK_SRL_MODELS);
    ``virtual_world`` a virtual environment with walls (sim/virtual_worlds.py) whose
    paths stay inside it, or ``open``; ``start`` the first real pose [x, y, theta_rad]
    (default: the room's centre).
    """

    room: str
    controller: str
    limits: str = "dissertation"
    path: str = "random"
    paths: int = 1
    length_m: float | None = None
    seed: int = 0
    walker: str = "toolkit"
    reset: str = "2:1"
    beams: int = 1081
    start: np.ndarray | None = field(default=None)
    reset_buffer_m: float = 0.5
    walkers: int = 1
    range_sensor: str = "laser"
    srl_models: str | None = None
    virtual_world: str = "open"


def simulate(
    req: SimulateRequest, on_progress: Callable[[int, int], None] | None = None
) -> SimulationReport:
    """Run the request's seeded virtual paths and summarise them."""
    room, controller, limits, path = req.room, req.controller, req.limits, req.path
    paths, length_m, seed, walker, reset = req.paths, req.length_m, req.seed, req.walker, req.reset
    beams, start, reset_buffer_m, walkers = req.beams, req.start, req.reset_buffer_m, req.walkers
    range_sensor, srl_models, virtual_world = req.range_sensor, req.srl_models, req.virtual_world
    if paths < 1:
        raise ConfigError(f"--paths must be at least 1, got {paths}")
    if not 1 <= walkers <= 8:
        raise ConfigError(f"--walkers must be 1-8, got {walkers}")
    if range_sensor not in RANGE_SENSORS:
        raise ConfigError(
            f"unknown range sensor '{range_sensor}'; choose one of {', '.join(RANGE_SENSORS)}"
        )
    with stage(logger, "room and controller") as figures:
        plan = load_room(room)
        x0, y0, x1, y1 = plan.bounds
        figures.update(room=plan.name, size=f"{x1 - x0:g} x {y1 - y0:g} m", controller=controller)
        figures.update(limits=limits, walker=walker, walkers=walkers, reset=reset)
    policy = functools.partial(load_srl_policy, srl_models) if controller == "srl" else None

    def new_controller() -> Any:
        return make_controller(
            controller, limits, plan, reset=reset, reset_buffer_m=reset_buffer_m, srl_policy=policy
        )

    ctrl = new_controller()
    walk = make_walker(walker)
    cfg = SimConfig(laser_beams=beams, range_sensor=range_sensor)
    world = make_virtual_world(virtual_world)

    def vpath(s: int) -> VirtualPath:
        if world is None:
            return make_path(path, length_m, seed=s)
        return random_walk_inside(world, 400.0 if length_m is None else length_m, seed=s)

    if walkers > 1:
        return _simulate_multi(
            plan,
            new_controller,
            vpath,
            walk,
            cfg,
            paths,
            seed,
            walkers,
            start,
            on_progress,
            dict(
                room=plan.name,
                controller=controller,
                limits=limits,
                path=path,
                walker=walker,
                reset=reset,
                range_sensor=range_sensor,
            ),
        )
    results: list[RunResult] = []
    interrupted = False
    with stage(logger, f"{paths} {path} path(s)") as figures:
        try:
            for i in range(paths):
                vp = vpath(seed + i)
                r = simulate_run(
                    plan,
                    ctrl,
                    vp,
                    walker=walk,
                    start=start,
                    config=cfg,
                    seed=seed + i,
                    virtual_world=world,
                )
                results.append(r)
                logger.debug(
                    "path %d (seed %d): virtual %.1f m, real %.1f m, %d resets, min wall %.2f m",
                    i + 1,
                    seed + i,
                    r.metrics["virtual_distance_m"],
                    r.metrics["real_distance_m"],
                    r.metrics["resets"],
                    r.metrics["min_wall_distance_m"],
                )
                if on_progress is not None:
                    on_progress(i + 1, paths)
        except KeyboardInterrupt:  # Ctrl-C or SIGTERM: report the paths walked so far
            if not results:
                raise
            interrupted = True
            figures["interrupted"] = True
        figures["virtual m"] = sum(float(r.metrics["virtual_distance_m"]) for r in results)
        figures["resets"] = sum(int(r.metrics["resets"]) for r in results)
    runs = [dict(r.metrics, seed=seed + i) for i, r in enumerate(results)]
    report = {
        "room": plan.name,
        "controller": controller,
        "limits": limits,
        "path": path,
        "walker": walker,
        "reset": reset,
        "laser_beams": beams if ctrl.needs_scan and range_sensor == "laser" else None,
        "range_sensor": range_sensor if ctrl.needs_scan else None,
        "virtual_world": virtual_world,
        "dt_s": cfg.dt_s,
        "seed": seed,
        "runs": runs,
        "summary": summarize(runs),
        "interrupted": interrupted,
    }
    return SimulationReport(report=report, results=results)


def _simulate_multi(
    plan: FloorPlan,
    new_controller: Callable[[], Any],
    vpath: Callable[[int], VirtualPath],
    walk: ToolkitWalker | HumanWalker,
    cfg: SimConfig,
    trials: int,
    seed: int,
    walkers: int,
    start: np.ndarray | None,
    on_progress: Callable[[int, int], None] | None,
    header: dict[str, Any],
) -> SimulationReport:
    """``trials`` runs of several walkers; the report's summary is over every walker."""
    if start is not None:
        raise ConfigError("--start gives one pose; with --walkers > 1 the starts are automatic")
    runs: list[dict[str, Any]] = []
    results: list[RunResult] = []
    interrupted = False
    try:
        for i in range(trials):
            ctrls = [new_controller() for _ in range(walkers)]
            paths = [vpath(seed + i + 1000 * k) for k in range(walkers)]
            r = simulate_multi(plan, ctrls, paths, walker=walk, config=cfg, seed=seed + i)
            runs.append(
                {
                    "trial": i,
                    "contacts": r.contacts,
                    "min_separation_m": r.min_separation_m,
                    "walkers": r.walkers,
                }
            )
            results += [
                RunResult(metrics=m, real_xy=rx, virtual_xy=vx, resets_xy=rs)
                for m, rx, vx, rs in zip(
                    r.walkers, r.real_xy, r.virtual_xy, r.resets_xy, strict=True
                )
            ]
            if on_progress is not None:
                on_progress(i + 1, trials)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: report the trials walked so far
        if not runs:
            raise
        interrupted = True
    every = [w for r in runs for w in r["walkers"]]
    summary = summarize(every)
    summary["contacts"] = int(sum(r["contacts"] for r in runs))
    summary["min_separation_m"] = float(min(r["min_separation_m"] for r in runs))
    summary["person_resets"] = float(np.mean([w["person_resets"] for w in every]))
    report = {
        **header,
        "walkers": walkers,
        "dt_s": cfg.dt_s,
        "seed": seed,
        "runs": runs,
        "summary": summary,
        "interrupted": interrupted,
    }
    return SimulationReport(report=report, results=results)
