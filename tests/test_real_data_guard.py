"""The real-data tests cannot pass silently without ../shared/data: they fail with a
clear message unless FREEWALK_SKIP_REAL_DATA=1 asks to skip them."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CONFTEST = """
from pathlib import Path
import tests.conftest as shared
shared.SHARED_DATA = Path("/nonexistent/shared/data")
from tests.conftest import shared_data  # noqa: F401  (the fixture under test)
"""
TEST = """
def test_needs_real_data(shared_data):
    assert shared_data.is_dir()
"""


def _run(tmp: Path, env_value: str | None) -> subprocess.CompletedProcess[str]:
    (tmp / "conftest.py").write_text(CONFTEST)
    (tmp / "test_x.py").write_text(TEST)
    env = {k: v for k, v in os.environ.items() if k != "FREEWALK_SKIP_REAL_DATA"}
    if env_value is not None:
        env["FREEWALK_SKIP_REAL_DATA"] = env_value
    env["PYTHONPATH"] = str(REPO)
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-rs", str(tmp)],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp,
        timeout=120,
    )


def test_missing_real_data_fails_with_a_message(tmp_path: Path) -> None:
    res = _run(tmp_path, None)
    assert res.returncode == 1, res.stdout
    assert "the real recordings are missing" in res.stdout
    assert "FREEWALK_SKIP_REAL_DATA=1" in res.stdout


def test_missing_real_data_skips_only_when_asked(tmp_path: Path) -> None:
    res = _run(tmp_path, "1")
    assert res.returncode == 0, res.stdout
    assert "1 skipped" in res.stdout
