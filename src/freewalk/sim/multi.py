"""Several walkers in one room, each in their own virtual world (the dissertation's future work).

2-4 people share the physical room; each follows their own virtual path under
their own controller instance.  Every frame, walker by walker (dt = 0.05 s):

1. outside a reset, the walker steps along their virtual path (sim/rdw.py's rule);
   the walls are physical (a step through one is undone and a reset forced);
2. the controller sees their real pose, the room, the other walkers' positions
   and velocities (``Observation.others_xy`` / ``others_velocity_xy``: the shared
   localisation) and, for laser controllers, a simulated scan in which the others
   are upright cylinders of 0.25 m radius (world/raycast.py ``cast_rays_circles``);
3. resets when two would meet: a walker heading (< 89 deg) at another whose centre
   is closer than ``person_trigger_m`` (1.0 m: OpenRDW's 0.5 m buffer plus two body
   radii) resets -- the controller's own person reset if it has one
   (``apf-bachmann``, ``lookahead``), else a turn straight away from the other
   (kind ``person``); controllers that ignore people still meet them this way.

Metrics per walker (sim/rdw.py's names) plus, for the room: physical contacts
(pairs whose centres come closer than two body radii, 0.5 m; each approach counted
once) and the smallest distance between any two walkers.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError, RoomError
from freewalk.redirect.base import Controller, Observation, ResetRequest, RoomBoundary, UserMotion
from freewalk.redirect.limits import Limits
from freewalk.redirect.resets import ResetExecution, turn_away_request
from freewalk.sim.laser import SimulatedLaser
from freewalk.sim.paths import VirtualPath
from freewalk.sim.rdw import SimConfig, _metrics, make_range_sensor
from freewalk.sim.ultrasonic import UltrasonicRing
from freewalk.sim.walkers import HumanWalker, ToolkitWalker, place_path
from freewalk.world.floorplan import FloorPlan

BODY_RADIUS_M = 0.25


@dataclass(frozen=True)
class MultiConfig:
    """Multi-walker settings on top of SimConfig."""

    person_trigger_m: float = 1.0
    body_radius_m: float = BODY_RADIUS_M


@dataclass
class _Walker:
    controller: Controller
    path: VirtualPath
    real: FloatArray
    virt: FloatArray
    wps: FloatArray
    laser: SimulatedLaser | UltrasonicRing | None
    limits: Limits | None
    wi: int = 1
    gt: float = 1.0
    velocity: FloatArray = field(default_factory=lambda: np.zeros(2))
    execution: ResetExecution | None = None
    acc: defaultdict[str, float] = field(default_factory=lambda: defaultdict(float))
    faults: Counter[str] = field(default_factory=Counter)
    kinds: Counter[str] = field(default_factory=Counter)
    peak: float = 0.0
    rec_real: list[FloatArray] = field(default_factory=list)
    rec_virt: list[FloatArray] = field(default_factory=list)
    resets_xy: list[FloatArray] = field(default_factory=list)

    @property
    def done(self) -> bool:
        return self.wi >= len(self.wps)


@dataclass
class MultiResult:
    """Per-walker metrics and trajectories, and the room's contact metrics."""

    walkers: list[dict[str, Any]]
    contacts: int
    min_separation_m: float
    real_xy: list[FloatArray]
    virtual_xy: list[FloatArray]
    resets_xy: list[FloatArray]


def default_starts(plan: FloorPlan, n: int) -> list[FloatArray]:
    """n poses on a circle about the room centre (radius 0.3 x the shorter side), each
    facing along the circle (counter-clockwise), none facing another."""
    lo, hi = np.array(plan.bounds[:2]), np.array(plan.bounds[2:])
    r = 0.3 * float(min(hi - lo))
    out = []
    for k in range(n):
        a = 2.0 * math.pi * k / n
        xy = plan.center + r * np.array([math.cos(a), math.sin(a)])
        out.append(np.array([xy[0], xy[1], a + 0.5 * math.pi]))
    return out


def simulate_multi(
    plan: FloorPlan,
    controllers: list[Controller],
    paths: list[VirtualPath],
    walker: ToolkitWalker | HumanWalker | None = None,
    starts: list[FloatArray] | None = None,
    config: SimConfig | None = None,
    multi: MultiConfig | None = None,
    seed: int = 0,
) -> MultiResult:
    """Walk len(controllers) users through their virtual paths in one room."""
    n = len(controllers)
    if n < 1 or len(paths) != n:
        raise ConfigError(f"need one path per walker: {n} controllers, {len(paths)} paths")
    if len({id(c) for c in controllers}) != n:
        raise ConfigError("each walker needs its own controller instance")
    cfg, mc = config or SimConfig(), multi or MultiConfig()
    walker = walker or ToolkitWalker()
    room = RoomBoundary.from_plan(plan)
    starts = starts if starts is not None else default_starts(plan, n)
    ws: list[_Walker] = []
    for k, (c, p, s) in enumerate(zip(controllers, paths, starts, strict=True)):
        real = np.array(s, dtype=float)
        if not room.contains(real[:2]):
            raise RoomError(f"walker {k + 1} starts outside the walkable area", path=plan.name)
        laser = make_range_sensor(plan, cfg, seed + 97 * k) if c.needs_scan else None
        c.reset_state()
        w = _Walker(
            c,
            p,
            real,
            real.copy(),
            place_path(p.waypoints_xy, real),
            laser,
            getattr(c, "limits", None),
        )
        w.rec_real.append(real[:2].copy())
        w.rec_virt.append(real[:2].copy())
        ws.append(w)
    dt = cfg.dt_s
    reset_step = math.radians(cfg.reset_turn_rate_deg_s) * dt
    speed = getattr(walker, "speed_m_s", 1.0)
    t_max = cfg.max_time_factor * max(p.length_m for p in paths) / speed + 600.0
    t, contacts = 0.0, 0
    touching: set[tuple[int, int]] = set()
    min_sep = math.inf
    while not all(w.done for w in ws) and t < t_max:
        t += dt
        for w in ws:
            if w.done or w.acc["resets"] >= cfg.max_resets:
                w.velocity = np.zeros(2)
                continue
            others = [o for o in ws if o is not w]
            _step(w, others, walker, room, t, dt, reset_step, mc)
        # Contacts between walkers (each approach once) and the closest pair.
        for a in range(n):
            for b in range(a + 1, n):
                d = float(np.hypot(*(ws[a].real[:2] - ws[b].real[:2])))
                min_sep = min(min_sep, d)
                if d < 2.0 * mc.body_radius_m:
                    if (a, b) not in touching:
                        contacts += 1
                        touching.add((a, b))
                else:
                    touching.discard((a, b))
        for w in ws:
            w.rec_real.append(w.real[:2].copy())
            w.rec_virt.append(w.virt[:2].copy())
    metrics = []
    for w in ws:
        rx, vx = np.array(w.rec_real), np.array(w.rec_virt)
        m = _metrics(plan, w.path, w.acc, w.faults, w.kinds, w.peak, t, w.done, rx, vx)
        m["person_resets"] = int(w.kinds.get("person", 0) + w.acc["person_resets_own"])
        metrics.append(m)
    return MultiResult(
        walkers=metrics,
        contacts=contacts,
        min_separation_m=min_sep if n > 1 else math.inf,
        real_xy=[np.array(w.rec_real) for w in ws],
        virtual_xy=[np.array(w.rec_virt) for w in ws],
        resets_xy=[np.array(w.resets_xy).reshape(-1, 2) for w in ws],
    )


def _begin_reset(w: _Walker, request: ResetRequest) -> None:
    w.acc["resets"] += 1
    w.kinds[request.kind] += 1
    w.execution = ResetExecution(request)
    w.resets_xy.append(w.real[:2].copy())
    w.gt = 1.0
    w.velocity = np.zeros(2)


def _person_ahead(w: _Walker, others: list[_Walker], trigger_m: float) -> FloatArray | None:
    h = float(w.real[2])
    best, best_d = None, trigger_m
    for o in others:
        dx, dy = float(o.real[0] - w.real[0]), float(o.real[1] - w.real[1])
        d = math.hypot(dx, dy)
        if d < best_d and dx * math.cos(h) + dy * math.sin(h) > d * math.cos(math.radians(89.0)):
            best, best_d = o.real[:2], d
    return best


def _step(
    w: _Walker,
    others: list[_Walker],
    walker: ToolkitWalker | HumanWalker,
    room: RoomBoundary,
    t: float,
    dt: float,
    reset_step: float,
    mc: MultiConfig,
) -> None:
    """One frame of one walker (the single-user loop of sim/rdw.py with the others added)."""
    real, virt = w.real, w.virt
    if w.execution is not None:
        dth = w.execution.turn_command_rad(reset_step)
        real[2] += dth
        inj = w.execution.step(dth)
        virt[2] += dth - inj
        w.acc["time_in_resets_s"] += dt
        w.acc["reset_rotation_rad"] += abs(inj)
        w.velocity = np.zeros(2)
        if w.execution.done:
            w.execution = None
        return
    v, om = walker.command(virt, w.wps[w.wi], dt)
    real[2] += om * dt
    virt[2] += om * dt
    step_xy = v * dt * np.array([math.cos(real[2]), math.sin(real[2])])
    if v > 0.0 and not room.contains(real[:2] + step_xy):
        w.acc["forced_resets"] += 1
        _begin_reset(w, turn_away_request(real[:2], float(real[2]), room))
        return
    real[:2] += step_xy
    w.velocity = step_xy / dt
    virt[:2] += w.gt * v * dt * np.array([math.cos(virt[2]), math.sin(virt[2])])
    w.acc["real_distance_m"] += v * dt
    w.acc["virtual_distance_m"] += w.gt * v * dt
    if walker.reached(virt, w.wps[w.wi]):
        w.wi += 1
    others_xy = np.array([o.real[:2] for o in others]).reshape(-1, 2)
    others_v = np.array([o.velocity for o in others]).reshape(-1, 2)
    scan = None
    if w.laser is not None:
        circles = np.column_stack([others_xy, np.full(len(others_xy), mc.body_radius_m)])
        scan = w.laser.scan(t, real, circles=circles)
    motion = UserMotion(
        t_s=t, dt_s=dt, linear_speed_m_s=v, angular_speed_rad_s=om, heading_rad=float(real[2])
    )
    obs = Observation(
        scan=scan,
        T_map_base=real.copy(),
        T_virtual_base=virt.copy(),
        others_xy=others_xy,
        others_velocity_xy=others_v,
    )
    st = w.controller.step(motion, obs)
    if st.fault:
        w.faults[st.fault] += 1
    if st.reset is not None:
        if st.reset.reason == "person ahead":
            w.acc["person_resets_own"] += 1
        _begin_reset(w, st.reset)
        return
    # Resets when two would meet (for controllers that do not see people).
    other = _person_ahead(w, others, mc.person_trigger_m)
    if other is not None:
        away = math.atan2(float(real[1] - other[1]), float(real[0] - other[0]))
        turn = math.atan2(math.sin(away - real[2]), math.cos(away - real[2]))
        if abs(turn) < math.radians(30.0):
            turn = math.copysign(math.radians(30.0), turn if turn != 0.0 else 1.0)
        _begin_reset(w, ResetRequest(kind="person", turn_rad=turn, reason="person ahead"))
        return
    inj = st.injected_yaw_rate_rad_s
    if w.limits is not None and w.limits.violation(inj, st.translation_gain, v, om):
        w.acc["limit_violations"] += 1
    virt[2] -= inj * dt
    w.acc["injected_rotation_rad"] += abs(inj) * dt
    w.peak = max(w.peak, abs(inj))
    w.gt = st.translation_gain
