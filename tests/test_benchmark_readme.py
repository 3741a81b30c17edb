"""benchmarks/README.md's tables are what the committed results say (benchmarks/report.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_the_readme_tables_are_generated_from_the_results() -> None:
    res = subprocess.run(
        [sys.executable, str(REPO / "benchmarks" / "report.py"), "--check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr


def test_a_hand_edited_table_is_found_stale(tmp_path: Path) -> None:
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        import report
    finally:
        sys.path.remove(str(REPO / "benchmarks"))
    text = report.README.read_text(encoding="utf-8")
    edited = text.replace("| CARMEN FLASER (.gz) |", "| CARMEN FLASER (.gz), edited |", 1)
    assert edited != text
    assert report.rewrite(edited) == report.rewrite(text) == text
