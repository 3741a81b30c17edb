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


@pytest.hookimpl(tryfirst=True)  # before xdist's own hook reads the groups
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Spread the suite over the xdist workers (``--dist loadgroup``, see the Makefile).

    One group per test file, as ``--dist loadfile`` would make (a module's fixtures are
    built once), except the docs' commands: one group per page (a page's commands run in
    order in one scratch folder, pages are independent). Files with a ``slow`` test go
    first, so the long groups start at once and the short ones fill the end.
    """
    groups: dict[str, int] = {}
    slow: set[str] = set()
    for item in items:
        group = item.nodeid.split("::")[0]
        callspec = getattr(item, "callspec", None)
        doc = callspec.params.get("doc") if callspec is not None else None
        if doc is not None and hasattr(doc, "page"):
            group += f":{doc.page.name}"  # (no brackets: xdist reads "]" as a parameter)
        item.add_marker(pytest.mark.xdist_group(group))
        groups.setdefault(group, len(groups))
        if item.get_closest_marker("slow"):
            slow.add(group)
    order = {id(item): i for i, item in enumerate(items)}

    def key(item: pytest.Item) -> tuple[int, int, int]:
        group = next(m.args[0] for m in item.iter_markers("xdist_group"))
        return (group not in slow, groups[group], order[id(item)])

    items.sort(key=key)
