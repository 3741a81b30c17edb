"""The pure layers (geometry, mapping, inertial, locomotion, redirect) do no I/O.

Two checks: statically, every import statement in a pure module names only the
standard library's computational modules, numpy, scipy or freewalk's own pure
modules; dynamically, importing the whole layer adds no serial, network, GUI or
file-format library beyond what numpy and scipy themselves load (scipy.spatial
imports `socket` on its own, which says nothing about our code).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "freewalk"
PURE = ["geometry", "mapping", "inertial", "locomotion", "redirect"]
ALLOWED_TOP = {
    "__future__",
    "numpy",
    "scipy",
    "math",
    "cmath",
    "dataclasses",
    "typing",
    "collections",
    "functools",
    "itertools",
    "enum",
    "abc",
    "heapq",
    "bisect",
    "operator",
    "statistics",
    "warnings",
    "numbers",
    "fractions",
}
ALLOWED_FREEWALK = {f"freewalk.{p}" for p in PURE} | {
    "freewalk.errors",
    "freewalk.sensors.messages",
    "freewalk.sim.floorplan",
    "freewalk.sim.raycast",
}
FORBIDDEN_LOADED = [
    "serial",
    "matplotlib",
    "panda3d",
    "rosbags",
    "typer",
    "rich",
    "websockets",
    "pythonosc",
    "tkinter",
    "http.client",
    "urllib.request",
    "sqlite3",
    "mcap",
]


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
    return out


def _allowed(module: str) -> bool:
    top = module.split(".")[0]
    if top == "freewalk":
        return any(module == a or module.startswith(a + ".") for a in ALLOWED_FREEWALK)
    return top in ALLOWED_TOP


@pytest.mark.parametrize("package", PURE)
def test_pure_modules_import_only_pure_code(package: str) -> None:
    bad = [
        f"{f.relative_to(SRC)}:{line} imports {mod}"
        for f in sorted((SRC / package).rglob("*.py"))
        for line, mod in _imports(f)
        if not _allowed(mod)
    ]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("package", PURE)
def test_pure_layer_loads_no_io_library(package: str) -> None:
    code = (
        "import importlib, pkgutil, sys\n"
        "import numpy, scipy.spatial, scipy.linalg, scipy.ndimage, scipy.optimize\n"
        "before = set(sys.modules)\n"
        f"pkg = importlib.import_module('freewalk.{package}')\n"
        "for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
        "    importlib.import_module(m.name)\n"
        "new = set(sys.modules) - before\n"
        f"bad = [m for m in {FORBIDDEN_LOADED!r} + ['socket', 'asyncio']\n"
        "       if any(n == m or n.startswith(m + '.') for n in new)]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"freewalk.{package} loads {out.stdout.strip()}"
