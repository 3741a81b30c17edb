"""The pure layers (core, geometry, world, mapping, inertial, locomotion, redirect) do no I/O,
and the package graph has no cycles.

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
PURE = ["core", "geometry", "world", "mapping", "inertial", "locomotion", "redirect"]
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
    "json",  # text in, objects out: no I/O of its own
}
ALLOWED_FREEWALK = {f"freewalk.{p}" for p in PURE} | {"freewalk.errors"}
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


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _import_graph() -> dict[str, set[str]]:
    """Module -> the freewalk modules it imports (any import, type-checking ones included)."""
    files = {_module_name(f): f for f in SRC.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, f in files.items():
        deps: set[str] = set()
        for _, mod in _imports(f):
            if not mod.startswith("freewalk"):
                continue
            while mod not in files and "." in mod:
                mod = mod.rsplit(".", 1)[0]
            if mod != name:
                deps.add(mod)
        tree = ast.parse(f.read_text(encoding="utf-8"))
        for node in ast.walk(tree):  # `from freewalk.x import module` names a module too
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                for alias in node.names:
                    cand = f"{node.module}.{alias.name}"
                    if cand in files:
                        deps.add(cand)
        graph[name] = deps
    return graph


def _package(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2])


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles_between_modules() -> None:
    graph = _import_graph()
    # a package's __init__ re-exporting its own modules is not a cycle of the architecture
    graph = {m: {d for d in ds if not m.startswith(d + ".")} for m, ds in graph.items()}
    assert not _cycles(graph), _cycles(graph)


def test_no_import_cycles_between_packages() -> None:
    packages: dict[str, set[str]] = {}
    for m, ds in _import_graph().items():
        packages.setdefault(_package(m), set()).update(
            _package(d) for d in ds if _package(d) != _package(m)
        )
    assert not _cycles(packages), _cycles(packages)


def test_the_cycle_check_finds_a_cycle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
