"""Occupancy grids: walls occupied, the inside free, outside unknown; the map_server files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freewalk.logs.occupancy import read_map_server, write_map_server
from freewalk.logs.rooms import load_room
from freewalk.mapping.occupancy import occupancy_grid
from freewalk.sim.laser import SimulatedLaser


def test_square_room_grid_and_files(tmp_path: Path) -> None:
    plan = load_room("square-10")
    laser = SimulatedLaser(plan, seed=0)
    c = np.asarray(plan.center, dtype=float)
    poses = np.array([[c[0], c[1], a] for a in (0.0, 2.0, 4.0)])
    scans = [laser.scan(0.1 * k, p) for k, p in enumerate(poses)]
    grid = occupancy_grid(scans, poses, resolution_m=0.1)
    occ, res, lo = grid.occupancy, grid.resolution_m, grid.origin_xy

    def cell(x: float, y: float) -> int:
        return int(occ[int((y - lo[1]) / res), int((x - lo[0]) / res)])

    x1 = plan.bounds[2]
    assert cell(c[0] + 1.0, c[1]) == 0  # inside: free
    assert cell(x1 - 0.02, c[1]) > 50 or cell(x1 + 0.02, c[1]) > 50  # a wall: occupied
    assert cell(x1 + 0.8, c[1]) == -1  # behind the wall: unknown
    files = write_map_server(tmp_path / "room.yaml", grid)
    assert [p.name for p in files] == ["room.pgm", "room.yaml"]
    img, meta = read_map_server(tmp_path / "room.yaml")
    assert img.shape == occ.shape
    assert meta["image"] == "room.pgm" and float(str(meta["resolution"])) == 0.1
    assert set(np.unique(img)) <= {0, 205, 254}
    # image row 0 is the top of the map
    assert img[-1 - int((c[1] - lo[1]) / res), int((c[0] + 1.0 - lo[0]) / res)] == 254
