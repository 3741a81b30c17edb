"""Malformed inputs for the fuzz tests: hypothesis strategies that mutate a valid file.

A mutation is drawn from what breaks real files: a flipped or replaced byte, a span
deleted or duplicated, the file cut short, random bytes inserted, and -- for text --
a token replaced by a hostile value (nan, inf, 1e308, -1, 0, a huge count, 5000
digits, non-UTF-8 bytes) or a line repeated or swapped.  Every test draws at least
200 of them (``FUZZ``); the corpus is generated, never stored.
"""

from __future__ import annotations

import math
import random
import re
from collections.abc import Callable
from datetime import timedelta
from typing import Any

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

# At least 200 malformed inputs per reader; each example bounded in time; reproducible.
FUZZ = settings(
    max_examples=200,
    deadline=timedelta(seconds=5),
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

HOSTILE_TOKENS = [
    b"nan",
    b"NaN",
    b"inf",
    b"-inf",
    b"Infinity",
    b"1e308",
    b"-1e308",
    b"1e999",
    b"0",
    b"-1",
    b"1",
    b"2",
    b"99999999999",
    b"1" * 400,
    b"9" * 5000,
    b"",
    b"x",
    b"\xff\xfe",
    b"\x00",
    b"[",
    b"{",
    b"]]]]",
    b'"a"',
    b"null",
    b"true",
    b"-0.0",
    b"1e-320",
]
_TOKEN = re.compile(rb"[^\s,\[\]{}:\"]+")


def _byte_mutation(data: bytes, r: random.Random) -> bytes:
    n = len(data)
    kind = r.randrange(6)
    i = r.randrange(n) if n else 0
    if kind == 0 and n:  # flip a byte
        return data[:i] + bytes([data[i] ^ (1 << r.randrange(8))]) + data[i + 1 :]
    if kind == 1 and n:  # replace a byte
        return data[:i] + bytes([r.randrange(256)]) + data[i + 1 :]
    if kind == 2:  # delete a span
        j = min(n, i + r.randrange(1, 64))
        return data[:i] + data[j:]
    if kind == 3:  # duplicate a span
        j = min(n, i + r.randrange(1, 256))
        return data[:j] + data[i:j] + data[j:]
    if kind == 4:  # cut short
        return data[:i]
    return data[:i] + r.randbytes(r.randrange(1, 32)) + data[i:]  # insert garbage


def _text_mutation(data: bytes, r: random.Random) -> bytes:
    kind = r.randrange(4)
    if kind <= 1:  # replace a token by a hostile value
        tokens = list(_TOKEN.finditer(data))
        if tokens:
            m = tokens[r.randrange(len(tokens))]
            return data[: m.start()] + r.choice(HOSTILE_TOKENS) + data[m.end() :]
    lines = data.split(b"\n")
    if kind == 2 and len(lines) > 1:  # repeat a line
        i = r.randrange(len(lines))
        lines.insert(i, lines[i])
        return b"\n".join(lines)
    if kind == 3 and len(lines) > 2:  # swap two lines
        i, j = r.randrange(len(lines)), r.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
        return b"\n".join(lines)
    return _byte_mutation(data, r)


def mutate(data: bytes, seed: int, n: int, text: bool = True) -> bytes:
    """``n`` mutations of data, drawn reproducibly from ``seed``."""
    r = random.Random(seed)
    for _ in range(n):
        data = _text_mutation(data, r) if text else _byte_mutation(data, r)
    return data


def mutations(text: bool = True, most: int = 4) -> st.SearchStrategy[tuple[int, int]]:
    """(seed, count) pairs for :func:`mutate`: hypothesis shrinks both."""
    return st.tuples(st.integers(0, 2**32 - 1), st.integers(1, most))


def corpus(seed_data: bytes, n: int, text: bool = True, salt: int = 0) -> list[bytes]:
    """n malformed variants of seed_data (for the subprocess runs of the CLI)."""
    return [mutate(seed_data, 1_000_003 * salt + k, 1 + k % 4, text) for k in range(n)]


def all_finite(*arrays: Any) -> bool:
    """True when every number in the arrays (or scalars) is finite."""
    for a in arrays:
        if a is None:
            continue
        v = np.asarray(a, dtype=float)
        if not np.all(np.isfinite(v)):
            return False
    return True


def strictly_increasing(t: Any) -> bool:
    v = np.asarray(t, dtype=float)
    return bool(np.all(np.diff(v) > 0))


def check_outcome(call: Callable[[], Any], error: type[Exception]) -> Any:
    """Run a reader: its result, or None when it raised the project's error."""
    try:
        return call()
    except error:
        return None


def finite_scalar(x: float) -> bool:
    return math.isfinite(x)
