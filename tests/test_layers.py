"""The pure layers import no serial, network, GUI or file-format library."""

from __future__ import annotations

import subprocess
import sys

import pytest

PURE = ["freewalk.geometry", "freewalk.mapping", "freewalk.inertial", "freewalk.locomotion",
        "freewalk.redirect"]
FORBIDDEN = ["serial", "socket", "matplotlib", "panda3d", "rosbags", "typer", "rich",
             "websockets", "pythonosc", "asyncio", "tkinter", "http", "urllib.request"]


@pytest.mark.parametrize("package", PURE)
def test_pure_layer_pulls_in_no_io(package: str) -> None:
    code = (
        "import importlib, pkgutil, sys\n"
        f"pkg = importlib.import_module({package!r})\n"
        "for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
        "    importlib.import_module(m.name)\n"
        f"bad = [m for m in {FORBIDDEN!r} if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"{package} imports {out.stdout.strip()}"
