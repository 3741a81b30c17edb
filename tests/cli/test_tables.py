"""Summary tables: long file names shortened from the left by whole names, never cut."""

from __future__ import annotations

import pytest
from rich.console import Console

from freewalk.cli import common
from freewalk.cli.common import print_summary, short_path

LONG = "/work/a/very/long/folder/name/shared/data/carmen/intel-corrected.log.gz"


def test_short_path_keeps_whole_names_from_the_right() -> None:
    s = short_path(LONG, width=40)
    assert s.startswith(".../") and s.endswith("/carmen/intel-corrected.log.gz")
    assert all(part in LONG.split("/") for part in s.split("/")[1:])
    assert short_path("sim:court") == "sim:court"
    name = "x" * 80 + ".csv"
    assert short_path(f"/a/{name}", width=20) == f".../{name}"  # the name itself is never cut


@pytest.mark.parametrize("width", [40, 60, 120])
def test_table_never_cuts_a_file_name(width: int, monkeypatch: pytest.MonkeyPatch) -> None:
    out = Console(width=width, record=True)
    monkeypatch.setattr(common, "console", out)
    print_summary(f"map {LONG}", {"source": LONG, "scans": 910})
    text = out.export_text()
    assert "…" not in text
    flat = "".join(line.strip(" │┃┌┐└┘─") for line in text.splitlines())
    assert "intel-corrected.log.gz" in flat.replace(" ", "")
