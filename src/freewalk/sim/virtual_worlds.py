"""Virtual environments with walls, and random walks that stay inside them.

The redirection bench's default virtual world is open (the toolkits' protocol:
a path with nothing around it).  ARC (redirect/arc.py) aligns physical with
virtual free distances, which needs virtual walls, so these worlds give it some.
Each is a FloorPlan in the path's own frame (the walk starts at the origin facing
+x; the simulator places world and path at the start pose), our own layouts:

- ``apartment``: 20 x 14 m, four rooms behind 0.2 m interior walls with 1.6 m doors;
- ``office``: 30 x 20 m, an open floor with twelve 2 x 1 m desks in rows;
- ``corridors``: 24 x 24 m, a ring corridor 3 m wide around a 18 x 18 m block.

``random_walk_inside`` draws OpenRDW RandomTurn segments (U(2, 8) m, turns
U(-180, 180) deg) and shortens each to the free distance ahead minus 0.7 m; a
turn that leaves less than 1 m, or ends closer than 0.3 m to a wall, is drawn
again (our rule).
"""

from __future__ import annotations

import math

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.sim.paths import VirtualPath
from freewalk.world.floorplan import FloorPlan
from freewalk.world.raycast import cast_rays, point_segment_distances

VIRTUAL_WORLDS = ("open", "apartment", "office", "corridors")


def _box(x0: float, y0: float, x1: float, y1: float) -> FloatArray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def _wall_x(x: float, y0: float, y1: float, t: float = 0.2) -> FloatArray:
    return _box(x - t / 2, y0, x + t / 2, y1)


def _wall_y(y: float, x0: float, x1: float, t: float = 0.2) -> FloatArray:
    return _box(x0, y - t / 2, x1, y + t / 2)


def make_virtual_world(name: str) -> FloorPlan | None:
    """A virtual world by name (VIRTUAL_WORLDS); None for ``open``."""
    if name == "open":
        return None
    if name == "apartment":
        walls = _box(-2.0, -7.0, 18.0, 7.0)
        inner = (
            _wall_x(6.0, -7.0, -0.8),
            _wall_x(6.0, 0.8, 7.0),
            _wall_y(0.0, 6.1, 10.2),
            _wall_y(0.0, 11.8, 18.0),
            _wall_x(12.0, -7.0, -3.8),
            _wall_x(12.0, -2.2, -0.1),
        )
        return FloorPlan(name="apartment", walls=walls, obstacles=inner)
    if name == "office":
        walls = _box(-2.0, -10.0, 28.0, 10.0)
        desks = tuple(
            _box(x, y, x + 2.0, y + 1.0) for x in (4.0, 10.0, 16.0, 22.0) for y in (-6.0, -0.5, 5.0)
        )
        return FloorPlan(name="office", walls=walls, obstacles=desks)
    if name == "corridors":
        walls = _box(-1.5, -1.5, 22.5, 22.5)
        return FloorPlan(name="corridors", walls=walls, obstacles=(_box(1.5, 1.5, 19.5, 19.5),))
    raise ConfigError(f"unknown virtual world '{name}'; choose one of {', '.join(VIRTUAL_WORLDS)}")


def random_walk_inside(
    world: FloorPlan,
    length_m: float = 400.0,
    seed: int = 0,
    segment_m: tuple[float, float] = (2.0, 8.0),
    turn_deg: tuple[float, float] = (-180.0, 180.0),
    clearance_m: float = 0.7,
    side_clearance_m: float = 0.3,
) -> VirtualPath:
    """A RandomTurn walk from the origin (facing +x) that never crosses the world's walls."""
    if length_m <= 0:
        raise ConfigError(f"path length must be positive, got {length_m} m")
    if not world.contains(np.zeros((1, 2)))[0]:
        raise ConfigError(f"virtual world '{world.name}' does not contain the start (0, 0)")
    rng = np.random.default_rng(seed)
    segs = world.segments
    p, heading, total = np.zeros(2), 0.0, 0.0
    pts = [p.copy()]
    first = True
    while total < length_m - 1e-9:
        for _ in range(100):
            turn = 0.0 if first else math.radians(float(rng.uniform(*turn_deg)))
            want = float(rng.uniform(*segment_m))
            h = heading + turn
            d = np.array([[math.cos(h), math.sin(h)]])
            free = float(cast_rays(p, d, segs)[0]) - clearance_m
            end = p + min(want, free, length_m - total) * d[0]
            if free >= 1.0 and float(point_segment_distances(end, segs)[0]) >= side_clearance_m:
                break
            first = False
        else:
            raise ConfigError(f"no free direction from {p} in virtual world '{world.name}'")
        first = False
        step = min(want, free, length_m - total)
        heading = h
        p = p + step * np.array([math.cos(h), math.sin(h)])
        total += step
        pts.append(p.copy())
    return VirtualPath(name=f"random-in-{world.name}", waypoints_xy=np.array(pts))


def place_world(world: FloorPlan, T_start: FloatArray) -> FloorPlan:
    """The world (path frame) placed at the start pose [x, y, theta] (the virtual poses' frame)."""
    c, s = math.cos(float(T_start[2])), math.sin(float(T_start[2]))

    def tf(poly: FloatArray) -> FloatArray:
        p = np.asarray(poly, dtype=float)
        return np.column_stack(
            [T_start[0] + c * p[:, 0] - s * p[:, 1], T_start[1] + s * p[:, 0] + c * p[:, 1]]
        )

    return FloorPlan(
        name=world.name,
        walls=tf(world.walls),
        obstacles=tuple(tf(o) for o in world.obstacles),
    )
