"""``freewalk map`` / ``freewalk localize``: smoke runs, outputs, one-line errors with exit 2."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from freewalk.cli import app, main
from freewalk.logs.mapfile import read_map
from freewalk.logs.tum import read_tum_2d


def _slice(shared_data: Path, tmp_path: Path, n: int = 60) -> Path:
    """The first n FLASER lines of the dense Freiburg 079 log (with its PARAM lines)."""
    out, kept = [], 0
    with gzip.open(shared_data / "carmen/freiburg-079-corrected.log.gz", "rt") as fh:
        for line in fh:
            if line.startswith("PARAM"):
                out.append(line)
            elif line.startswith("FLASER"):
                out.append(line)
                kept += 1
                if kept == n:
                    break
    path = tmp_path / "fr079-slice.log"
    path.write_text("".join(out))
    return path


def test_map_and_localize_sim_square(tmp_path: Path) -> None:
    m, tum, gt, png = (tmp_path / n for n in ("m.json", "t.tum", "gt.tum", "m.png"))
    res = CliRunner().invoke(
        app,
        [
            "map",
            "sim:square-10",
            "--out",
            str(m),
            "--separated",
            "--length",
            "12",
            "--trajectory",
            str(tum),
            "--ground-truth",
            str(gt),
            "--plot",
            str(png),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "position_error_rms_m" in res.output and "wall_ms_per_scan_p50" in res.output
    line_map = read_map(m)
    assert len(line_map) >= 4 and line_map.provenance["builder"] == "separated"
    est, ref = read_tum_2d(tum), read_tum_2d(gt)
    assert len(est) == len(ref) and np.allclose(est.poses[0], 0.0)
    assert np.abs(est.poses[:, :2] - ref.poses[:, :2]).max() < 0.05
    assert png.read_bytes()[:4] == b"\x89PNG"
    loc = tmp_path / "l.tum"
    res = CliRunner().invoke(
        app,
        ["localize", "sim:square-10", "--map", str(m), "--length", "8", "--trajectory", str(loc)],
    )
    assert res.exit_code == 0, res.output
    assert "escape_restarts" in res.output and len(read_tum_2d(loc)) > 100


def test_map_point_mode_and_anchor_merge(tmp_path: Path) -> None:
    for extra in (["--mode", "point"], ["--merge", "anchor"]):
        m = tmp_path / "m.json"
        res = CliRunner().invoke(
            app, ["map", "sim:square-10", "--out", str(m), "--length", "4", *extra]
        )
        assert res.exit_code == 0, res.output
        assert len(read_map(m)) >= 3


def test_map_line_mode_on_a_real_log_slice(shared_data: Path, tmp_path: Path) -> None:
    log = _slice(shared_data, tmp_path)
    m, tum = tmp_path / "m.json", tmp_path / "t.tum"
    res = CliRunner().invoke(app, ["map", str(log), "--out", str(m), "--trajectory", str(tum)])
    assert res.exit_code == 0, res.output
    assert len(read_tum_2d(tum)) == 60
    assert "relative_error_per_step_m" in res.output
    res = CliRunner().invoke(app, ["localize", str(log), "--map", str(m)])
    assert res.exit_code == 0, res.output


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["map", "sim:nowhere", "--out", "X"], "nowhere"),
        (["map", "sim:square-10", "--out", "X", "--mode", "nope"], "'--mode': 'nope'"),
        (["map", "sim:square-10", "--out", "X", "--walk", "jog"], "'--walk': 'jog'"),
        (["map", "sim:square-10", "--out", "X", "--merge", "glue"], "'--merge': 'glue'"),
        (["map", "sim:square-10", "--out", "X", "--mode", "point", "--separated"], "--separated"),
        (["map", "MISSING.log", "--out", "X"], "no such file"),
        (["localize", "sim:square-10", "--map", "BAD"], "bad.json"),
        (["localize", "sim:square-10", "--map", "BAD", "--initial", "1,2"], "--initial"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], text: str
) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "freewalk-linemap", "version": 1, "segments": [[1, 2')
    argv = [
        str(bad) if a == "BAD" else str(tmp_path / a) if a in ("X", "MISSING.log") else a
        for a in args
    ]
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("freewalk: error:") and text in err[0], err
