"""Occupancy grids as ROS map_server reads them: a PGM image and a YAML description.

``write_map_server(yaml_path, grid)`` writes ``NAME.pgm`` (binary P5, 8 bit; 0 occupied,
254 free, 205 unknown, as map_saver writes them; row 0 is the top of the map) and
``NAME.yaml`` (image, resolution, origin [x, y, yaw], negate, occupied_thresh,
free_thresh), both atomically.  ``read_map_server`` reads them back (for tests and for
users checking a file).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freewalk.errors import FormatError, InputError
from freewalk.logs.atomic import write_bytes_atomic, write_text_atomic
from freewalk.mapping.occupancy import OccupancyGrid

OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196


def _pixels(grid: OccupancyGrid) -> np.ndarray:
    occ = grid.occupancy.astype(float) / 100.0
    img = np.full(grid.occupancy.shape, 205, dtype=np.uint8)
    img[(grid.occupancy >= 0) & (occ >= OCCUPIED_THRESH)] = 0
    img[(grid.occupancy >= 0) & (occ <= FREE_THRESH)] = 254
    return np.flipud(img)  # image row 0 is the top (largest y)


def write_map_server(yaml_path: str | Path, grid: OccupancyGrid) -> list[Path]:
    """Write NAME.pgm and NAME.yaml; returns both paths."""
    y = Path(yaml_path)
    if y.suffix != ".yaml":
        y = y.with_suffix(".yaml")
    pgm = y.with_suffix(".pgm")
    img = _pixels(grid)
    header = (
        f"P5\n# freewalk occupancy grid, {grid.resolution_m} m/cell\n"
        f"{img.shape[1]} {img.shape[0]}\n255\n"
    )
    write_bytes_atomic(pgm, header.encode("ascii") + img.tobytes())
    text = (
        f"image: {pgm.name}\n"
        f"resolution: {grid.resolution_m:.6g}\n"
        f"origin: [{grid.origin_xy[0]:.6f}, {grid.origin_xy[1]:.6f}, 0.0]\n"
        "negate: 0\n"
        f"occupied_thresh: {OCCUPIED_THRESH}\n"
        f"free_thresh: {FREE_THRESH}\n"
    )
    write_text_atomic(y, text)
    return [pgm, y]


def read_map_server(yaml_path: str | Path) -> tuple[np.ndarray, dict[str, object]]:
    """(image rows top first, the YAML's fields) of a map_server map."""
    y = Path(yaml_path)
    if not y.is_file():
        raise InputError("no such map description", path=y)
    meta: dict[str, object] = {}
    for n, line in enumerate(y.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip() or line.startswith("#"):
            continue
        if ":" not in line:
            raise FormatError("expected 'key: value'", path=y, line=n)
        k, v = line.split(":", 1)
        meta[k.strip()] = v.strip()
    pgm = y.parent / str(meta.get("image", ""))
    data = pgm.read_bytes() if pgm.is_file() else b""
    tok = data.split(maxsplit=4) if data.startswith(b"P5") else []
    lines = [ln for ln in data.split(b"\n") if not ln.startswith(b"#")]
    if len(lines) < 4 or not tok:
        raise FormatError("not a binary PGM (P5) image", path=pgm)
    w, h = (int(v) for v in lines[1].split())
    img = np.frombuffer(data[len(data) - w * h :], dtype=np.uint8).reshape(h, w)
    return img, meta
