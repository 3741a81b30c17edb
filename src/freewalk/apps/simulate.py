"""Batches of redirected-walking runs: one room, one controller, N seeded paths.

``simulate`` is the library function behind ``freewalk simulate``; the
benchmark calls it per (room, controller, limits) with the same seeds, so every
controller walks the same virtual paths.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from freewalk.errors import ConfigError
from freewalk.logs.rooms import load_room
from freewalk.redirect.registry import make_controller
from freewalk.sim.paths import make_path
from freewalk.sim.rdw import RunResult, SimConfig, simulate_run, summarize
from freewalk.sim.walkers import make_walker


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


def simulate(
    room: str,
    controller: str,
    limits: str = "dissertation",
    path: str = "random",
    paths: int = 1,
    length_m: float | None = None,
    seed: int = 0,
    walker: str = "toolkit",
    reset: str = "2:1",
    beams: int = 1081,
    start: np.ndarray | None = None,
    reset_buffer_m: float = 0.5,
    on_progress: Callable[[int, int], None] | None = None,
) -> SimulationReport:
    """Run ``paths`` seeded virtual paths (seed, seed + 1, ...) and summarise them."""
    if paths < 1:
        raise ConfigError(f"--paths must be at least 1, got {paths}")
    plan = load_room(room)
    ctrl = make_controller(controller, limits, plan, reset=reset, reset_buffer_m=reset_buffer_m)
    walk = make_walker(walker)
    cfg = SimConfig(laser_beams=beams)
    results: list[RunResult] = []
    interrupted = False
    try:
        for i in range(paths):
            vp = make_path(path, length_m, seed=seed + i)
            results.append(
                simulate_run(plan, ctrl, vp, walker=walk, start=start, config=cfg, seed=seed + i)
            )
            if on_progress is not None:
                on_progress(i + 1, paths)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: report the paths walked so far
        if not results:
            raise
        interrupted = True
    runs = [dict(r.metrics, seed=seed + i) for i, r in enumerate(results)]
    report = {
        "room": plan.name,
        "controller": controller,
        "limits": limits,
        "path": path,
        "walker": walker,
        "reset": reset,
        "laser_beams": beams if ctrl.needs_scan else None,
        "dt_s": cfg.dt_s,
        "seed": seed,
        "runs": runs,
        "summary": summarize(runs),
        "interrupted": interrupted,
    }
    return SimulationReport(report=report, results=results)
