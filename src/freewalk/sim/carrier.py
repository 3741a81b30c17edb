"""A scripted carrier: a person walking with the scanner held above the head.

``simulate_walk`` moves the scanner through a room's walkable area at walking
speed and scans it with :class:`~freewalk.sim.laser.SimulatedLaser` at the
scanner's rate (40 Hz for the UTM-30LX), returning a LaserLog whose
``ground_truth`` holds the true T_map_laser of every scan.

* ``kind="loop"``: a rounded rectangle centred in the walkable area (corner radius
  up to 1.5 m, at least ``margin_m`` from its edges), sized so that one lap is
  ``length_m`` long when that fits, otherwise several equal laps.  The court's
  100 m loop is one lap of about 19 x 32 m.
* ``kind="random"``: a wandering walk: the turn rate is an Ornstein-Uhlenbeck
  process (time constant 2 s, 0.4 rad/s spread), and whenever the next 2 m ahead
  come within ``margin_m`` of a wall or obstacle the walker turns (up to 2 rad/s,
  on the spot when the way is shut) towards the nearest free heading.

The scanner sways with the steps (``sway``): about 2 cm sideways and 1.5 deg of
yaw at 0.9 Hz (one period per stride), a choice that keeps the path from being
unnaturally smooth.  Deterministic for a given seed.
"""

from __future__ import annotations

import math

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.geometry.angles import wrap_angle
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.logs.sources import LaserLog
from freewalk.sim.laser import LaserConfig, SimulatedLaser
from freewalk.world.floorplan import FloorPlan

KINDS = ("loop", "random")


def _rounded_rectangle(
    cx: float, cy: float, w: float, h: float, rc: float, s: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Points and headings at arc lengths s along a counter-clockwise rounded rectangle."""
    a, b = w / 2 - rc, h / 2 - rc  # half lengths of the straight parts
    arc = math.pi * rc / 2
    pieces = [2 * b, arc, 2 * a, arc, 2 * b, arc, 2 * a, arc]  # starts mid-right going up
    ends = np.cumsum(pieces)
    per = float(ends[-1])
    u = np.mod(s, per)
    k = np.searchsorted(ends, u, side="right").clip(0, 7)
    local = u - (ends[k] - np.asarray(pieces)[k])
    xy, th = np.zeros((len(s), 2)), np.zeros(len(s))
    corners = [(a, b), (-a, b), (-a, -b), (a, -b)]
    for j in range(8):
        m = k == j
        q = j // 2
        if j % 2 == 0:  # straight: right side up, top left, left down, bottom right
            start = [(a + rc, -b), (a, b + rc), (-a - rc, b), (-a, -b - rc)][q]
            heading = math.pi / 2 * (q + 1)
            xy[m, 0] = start[0] + local[m] * math.cos(heading)
            xy[m, 1] = start[1] + local[m] * math.sin(heading)
            th[m] = heading
        else:  # a quarter circle around corner q
            phi = math.pi / 2 * q + local[m] / rc
            xy[m, 0] = corners[q][0] + rc * np.cos(phi)
            xy[m, 1] = corners[q][1] + rc * np.sin(phi)
            th[m] = phi + math.pi / 2
    xy += [cx, cy]
    return xy, th


def loop_path(
    plan: FloorPlan, length_m: float, margin_m: float, s: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The loop's points and headings at arc lengths s (see the module doc).

    The loop is shrunk until it stays in the walkable area (clear of obstacles by
    ``margin_m / 2``); ConfigError when no loop fits (use a random walk there).
    """
    lo, hi = plan.walk_area.min(axis=0), plan.walk_area.max(axis=0)
    c = plan.center
    margin = min(margin_m, 0.3 * float(min(hi - lo)))
    wmax, hmax = float(hi[0] - lo[0] - 2 * margin), float(hi[1] - lo[1] - 2 * margin)

    def perimeter(w: float, h: float) -> float:
        rc = min(1.5, 0.25 * min(w, h))
        return 2 * (w + h) - 8 * rc + 2 * math.pi * rc

    laps = max(1, math.ceil(length_m / perimeter(wmax, hmax)))
    lo_s, hi_s = 0.01, 1.0  # bisect the scale so that one lap is length_m / laps
    for _ in range(60):
        mid = 0.5 * (lo_s + hi_s)
        lo_s, hi_s = (
            (mid, hi_s) if perimeter(mid * wmax, mid * hmax) < length_m / laps else (lo_s, mid)
        )
    scale = lo_s
    probe = np.linspace(0.0, length_m / laps, 400)
    while scale > 0.05:
        w, h = scale * wmax, scale * hmax
        rc = min(1.5, 0.25 * min(w, h))
        xy, _ = _rounded_rectangle(float(c[0]), float(c[1]), w, h, rc, probe)
        clear = plan.distance_to_boundary(xy) >= 0.5 * margin
        if plan.contains(xy).all() and clear.all():
            return _rounded_rectangle(float(c[0]), float(c[1]), w, h, rc, s)
        scale *= 0.9  # shorter laps, more of them
    raise ConfigError(f"no loop fits in room {plan.name!r}; use a random walk there")


def _free_heading(plan: FloorPlan, p: FloatArray, h: float, margin_m: float) -> float | None:
    """The heading nearest h whose next 2 m stay clear of walls and obstacles."""
    cands = h + np.deg2rad(np.arange(-180, 180, 15))
    cands = cands[np.argsort(np.abs(wrap_angle(cands - h)))]
    steps = np.array([0.5, 1.0, 1.5, 2.0])
    for a in cands:
        ahead = p + steps[:, None] * np.array([math.cos(a), math.sin(a)])
        if plan.contains(ahead).all() and (plan.distance_to_boundary(ahead) >= margin_m).all():
            return float(a)
    return None


def random_path(
    plan: FloorPlan, n: int, dt: float, speed: float, margin_m: float, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """A wandering walk of n steps (see the module doc)."""
    xy, th = np.zeros((n, 2)), np.zeros(n)
    p = plan.center.astype(float).copy()
    if (
        not bool(plan.contains(p[None])[0])
        or float(plan.distance_to_boundary(p[None])[0]) < margin_m
    ):
        # the centroid is in furniture or a doorway: start at the most open spot
        grid = np.stack(
            np.meshgrid(
                *(
                    np.linspace(a, b, 25)
                    for a, b in zip(plan.walk_area.min(0), plan.walk_area.max(0), strict=True)
                )
            ),
            -1,
        ).reshape(-1, 2)
        ok = grid[plan.contains(grid)]
        p = ok[np.argmax(plan.distance_to_boundary(ok))].astype(float)
    h, om = float(rng.uniform(-np.pi, np.pi)), 0.0
    margin = min(margin_m, 0.5 * float(plan.distance_to_boundary(p[None])[0]))
    for i in range(n):
        ahead = p + np.array([[0.5], [1.0], [2.0]]) * np.array([math.cos(h), math.sin(h)])
        blocked = (
            not plan.contains(ahead).all() or float(plan.distance_to_boundary(ahead).min()) < margin
        )
        if blocked:  # turn towards the nearest free heading, at up to 2 rad/s
            free = _free_heading(plan, p, h, margin)
            target = free if free is not None else h + np.pi
            om = float(np.clip(wrap_angle(target - h) / dt, -2.0, 2.0))
            near = ahead[:1]
            stop = (
                free is None
                or abs(wrap_angle(target - h)) > np.pi / 2
                or not bool(plan.contains(near)[0])
                or float(plan.distance_to_boundary(near)[0]) < 0.5 * margin
            )
        else:
            om += -om / 2.0 * dt + 0.4 * math.sqrt(2 * dt / 2.0) * float(rng.standard_normal())
            stop = False
        h = float(wrap_angle(h + om * dt))
        if not stop:  # turning on the spot when the way ahead is shut
            p = p + speed * dt * np.array([math.cos(h), math.sin(h)])
        xy[i], th[i] = p, h
    return xy, th


def simulate_walk(
    plan: FloorPlan,
    kind: str = "loop",
    length_m: float = 100.0,
    seed: int = 0,
    laser_config: LaserConfig | None = None,
    speed_m_s: float = 1.3,
    margin_m: float = 1.0,
    sway: bool = True,
) -> LaserLog:
    """Scans of a walk through the room with the true scanner poses (ground_truth)."""
    if kind not in KINDS:
        raise ConfigError(f"unknown walk kind {kind!r}; choose one of {', '.join(KINDS)}")
    if length_m <= 0 or speed_m_s <= 0:
        raise ConfigError("simulate_walk: length_m and speed_m_s must be > 0")
    cfg = laser_config or LaserConfig()
    rng = np.random.default_rng(seed)
    dt = cfg.scan_period_s
    n = max(2, round(length_m / speed_m_s / dt) + 1)
    t = np.arange(n, dtype=float) * dt
    if kind == "loop":
        xy, th = loop_path(plan, length_m, margin_m, speed_m_s * t)
    else:
        xy, th = random_path(plan, n, dt, speed_m_s, margin_m, rng)
    if sway:  # side-to-side sway with the strides
        phase = 2 * math.pi * 0.9 * t + rng.uniform(0, 2 * math.pi)
        side = np.column_stack([-np.sin(th), np.cos(th)])
        xy = xy + 0.02 * np.sin(phase)[:, None] * side
        th = wrap_angle(th + math.radians(1.5) * np.sin(phase + 0.5))
    poses = np.column_stack([xy, th])
    laser = SimulatedLaser(plan, cfg, seed=seed + 1)
    scans = []
    for i in range(n):
        j = min(i + 1, n - 1)
        i0 = j - 1
        d = (poses[j] - poses[i0]) / dt
        c, s_ = math.cos(poses[i, 2]), math.sin(poses[i, 2])
        twist = np.array([c * d[0] + s_ * d[1], -s_ * d[0] + c * d[1], wrap_angle(d[2] * dt) / dt])
        scans.append(laser.scan(float(t[i]), poses[i], twist if cfg.skew else None))
    gt = Trajectory2D(t_s=t, poses=poses, frame="map", child_frame="laser")
    return LaserLog(
        scans=scans,
        source=f"sim:{plan.name}",
        ground_truth=gt,
        meta={
            "kind": kind,
            "length_m": length_m,
            "seed": seed,
            "speed_m_s": speed_m_s,
            "room": plan.name,
        },
    )
