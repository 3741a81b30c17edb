"""Shared fixtures: where the real recordings are, and headless plotting."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


SKIP_ENV = "FREEWALK_SKIP_REAL_DATA"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data relative to the repository root.

    Missing, the tests that need it fail with a message saying where it should be,
    unless FREEWALK_SKIP_REAL_DATA=1 asks to skip them (then they are reported as skipped).
    """
    if not SHARED_DATA.is_dir():
        if os.environ.get(SKIP_ENV, "") not in ("", "0"):
            pytest.skip(f"../shared/data is not beside the repository ({SKIP_ENV} is set)")
        pytest.fail(
            f"the real recordings are missing: expected {SHARED_DATA} (the shared data "
            f"folder beside the repository); set {SKIP_ENV}=1 to skip the tests that read it",
            pytrace=False,
        )
    return SHARED_DATA
