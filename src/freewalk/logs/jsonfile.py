"""Read the JSON of a map or room file with every failure as the file's own error.

``json.loads`` alone lets a hostile file through in four ways: deep nesting
(RecursionError), a number with thousands of digits (ValueError from int's digit
limit, or an int too large for a float later), ``NaN`` / ``Infinity`` (Python's
extension of JSON) and undecodable bytes.  :func:`parse_json` turns each into the
caller's InputError subclass naming the file and line; numbers are read as float
(a number of more than 40 characters is refused; ``1e999`` becomes inf and is rejected by
the callers' finiteness checks).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from freewalk.errors import InputError

MAX_JSON_BYTES = 64 * 1024 * 1024  # a floor plan or map larger than this is not one
MAX_COORD_M = 1e6  # 1000 km: a coordinate beyond this is a corrupt value, not a room


def _no_constant(name: str) -> float:
    raise ValueError(f"{name} is not a JSON number")


MAX_NUMBER_CHARS = 40  # a float's repr needs at most 24


def _float(text: str) -> float:
    if len(text) > MAX_NUMBER_CHARS:
        raise ValueError(f"a number of {len(text)} characters")
    return float(text)


def _int(text: str) -> int:
    if len(text) > MAX_NUMBER_CHARS:
        raise ValueError(f"a number of {len(text)} digits")
    return int(text)


def read_json_text(path: Path, error: type[InputError], what: str = "file") -> str:
    """The UTF-8 text of a JSON file (size-checked); ``error`` on any read failure."""
    try:
        size = path.stat().st_size
        if size > MAX_JSON_BYTES:
            raise error(f"{size} bytes: too large (limit {MAX_JSON_BYTES})", path=path)
        return path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise error(f"no such {what}", path=path) from exc
    except UnicodeDecodeError as exc:
        raise error(
            f"not UTF-8 text (byte {exc.start}: {exc.reason}); save it as UTF-8", path=path
        ) from exc
    except OSError as exc:
        raise error(f"cannot read ({exc})", path=path) from exc


def parse_json(text: str, source: str | Path, error: type[InputError]) -> Any:
    """Parse JSON text; ``error`` (an InputError subclass) naming source and line on failure."""
    try:
        return json.loads(text, parse_int=_int, parse_float=_float, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise error(
            f"not valid JSON ({exc.msg} at column {exc.colno})", path=source, line=exc.lineno
        ) from exc
    except RecursionError:
        raise error("not valid JSON: nested too deeply", path=source) from None
    except ValueError as exc:  # from _int, _float, _no_constant; no position is known
        raise error(f"not valid JSON: {exc}", path=source) from None


def key_line(text: str, key: str) -> int | None:
    """The 1-based line where ``"key"`` first appears in the text (None if it does not)."""
    i = text.find(f'"{key}"')
    return None if i < 0 else text.count("\n", 0, i) + 1
