"""The map file: a LineMap as JSON, written atomically, read with checks.

    {
      "format": "freewalk-linemap", "version": 1,
      "frame": "map", "units": "m",
      "segments": [[x0, y0, x1, y1], ...],
      "points": [[x, y], ...] | null,
      "provenance": {"builder": "separated", "source": "sim:court", ...}
    }

A file that is not this raises MapError naming the file and what is wrong.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from freewalk.errors import MapError
from freewalk.logs.atomic import write_text_atomic
from freewalk.logs.jsonfile import MAX_COORD_M, key_line, parse_json, read_json_text
from freewalk.logsetup import get_logger
from freewalk.mapping.linemap import LineMap

log = get_logger(__name__)
FORMAT = "freewalk-linemap"
VERSION = 1


def _plain(value: object) -> object:
    """Provenance values as JSON (numpy scalars and arrays become numbers and lists)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def map_to_json(line_map: LineMap) -> str:
    """The JSON text of a map (6 decimals: micrometres)."""
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "frame": line_map.frame,
        "units": line_map.units,
        "segments": np.round(line_map.segments, 6).tolist(),
        "points": None if line_map.points is None else np.round(line_map.points, 6).tolist(),
        "provenance": _plain(line_map.provenance),
    }
    return json.dumps(doc, separators=(",", ":"))


def write_map(path: str | Path, line_map: LineMap) -> Path:
    """Write the map atomically (temporary name, then rename)."""
    return write_text_atomic(path, map_to_json(line_map) + "\n")


def _array(doc: dict[str, Any], key: str, width: int, path: Path, line: int | None) -> np.ndarray:
    rows = doc.get(key)
    if not isinstance(rows, list):
        raise MapError(f"'{key}' must be a list of [{width} numbers] rows", path=path, line=line)
    out = np.empty((len(rows), width))
    for i, row in enumerate(rows):
        ok = (
            isinstance(row, list)
            and len(row) == width
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in row)
        )
        if not ok or not all(math.isfinite(v) and abs(v) <= MAX_COORD_M for v in row):
            raise MapError(
                f"{key}[{i}] must be {width} finite numbers within +-{MAX_COORD_M:g} m, "
                f"got {str(row)[:60]}",
                path=path,
                line=line,
            )
        out[i] = row
    return out


def _drop_zero_length(segments: np.ndarray, path: Path) -> np.ndarray:
    """Segments without their zero-length ones (a point has no direction), with a warning."""
    zero = np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1]) <= 1e-9
    if np.any(zero):
        log.warning(
            "%s: dropped %d zero-length segments (first: segments[%d])",
            path,
            int(zero.sum()),
            int(np.flatnonzero(zero)[0]),
        )
    return segments[~zero]


def map_from_json(text: str, path: str | Path = "<map>") -> LineMap:
    """Parse and check a map file's text."""
    p = Path(path)
    doc = parse_json(text, p, MapError)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise MapError(f'not a freewalk map (expected "format": "{FORMAT}")', path=p)
    if doc.get("version") != VERSION:
        raise MapError(
            f"unsupported map version {doc.get('version')!r} (expected {VERSION})", path=p
        )
    if doc.get("units", "m") != "m":
        raise MapError(f"units must be 'm', not {doc.get('units')!r}", path=p)
    frame = doc.get("frame", "map")
    if not isinstance(frame, str) or not frame:
        raise MapError("'frame' must be a non-empty string", path=p)
    segments = _drop_zero_length(_array(doc, "segments", 4, p, key_line(text, "segments")), p)
    points = (
        None if doc.get("points") is None else _array(doc, "points", 2, p, key_line(text, "points"))
    )
    prov = doc.get("provenance", {})
    if not isinstance(prov, dict):
        raise MapError("'provenance' must be an object", path=p, line=key_line(text, "provenance"))
    return LineMap(segments=segments, points=points, frame=frame, units="m", provenance=prov)


def read_map(path: str | Path) -> LineMap:
    """Read a map file; MapError when it is missing, truncated or corrupt."""
    p = Path(path)
    return map_from_json(read_json_text(p, MapError, "map file"), p)
