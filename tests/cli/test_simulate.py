"""freewalk simulate: smoke, JSON keys, the plot, and bad rooms exiting 2 with one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from freewalk.cli import app, main


def test_simulate_writes_json_and_plot(tmp_path: Path) -> None:
    out, png = tmp_path / "s.json", tmp_path / "s.png"
    res = CliRunner().invoke(
        app,
        [
            "simulate",
            "--room",
            "square-10",
            "--controller",
            "s2c",
            "--limits",
            "imperceptible",
            "--paths",
            "2",
            "--length-m",
            "40",
            "--json",
            str(out),
            "--plot",
            str(png),
        ],
    )
    assert res.exit_code == 0, res.output
    rep = json.loads(out.read_text())
    assert {"room", "controller", "limits", "runs", "summary"} <= rep.keys()
    assert len(rep["runs"]) == 2
    for key in (
        "virtual_distance_m",
        "real_distance_m",
        "resets",
        "mean_virtual_distance_between_resets_m",
        "min_wall_distance_m",
    ):
        assert key in rep["summary"]
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert "resets per 100 m" in res.output


def test_simulate_potential_field_straight() -> None:
    res = CliRunner().invoke(
        app,
        [
            "simulate",
            "--room",
            "ballroom",
            "--controller",
            "potential-field",
            "--path",
            "straight",
            "--length-m",
            "20",
            "--beams",
            "181",
            "--start",
            "10,7.5,0",
        ],
    )
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("", "not valid JSON"),
        ('{"walls": [[0, 0], [4, 4], [4, 0], [0, 4]]}', "intersects itself"),
        ('{"walls": []}', "at least 3"),
    ],
)
def test_bad_room_file_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, what: str
) -> None:
    room = tmp_path / "bad.json"
    room.write_text(text)
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--room", str(room), "--controller", "s2c"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("freewalk: error:") and what in err[0]


@pytest.mark.parametrize(
    "args",
    [
        ["--controller", "teleport"],
        ["--limits", "loose"],
        ["--path", "zigzag"],
        ["--paths", "0"],
        ["--start", "30,30,0"],
        ["--start", "a,b"],
    ],
)
def test_bad_options_exit_2(capsys: pytest.CaptureFixture[str], args: list[str]) -> None:
    base = ["simulate", "--room", "square-10", "--controller", "s2c", "--length-m", "10"]
    opts = dict(zip(base[1::2], base[2::2], strict=True))
    opts.update(dict(zip(args[::2], args[1::2], strict=True)))
    argv = ["simulate", *[x for kv in opts.items() for x in kv]]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert capsys.readouterr().err.strip().startswith("freewalk: error:")
