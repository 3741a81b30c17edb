"""freewalk sweep: the spec's checks, determinism across worker counts, resuming, the table."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="needs the [sweep] extra")
pq = pytest.importorskip("pyarrow.parquet", reason="needs the [sweep] extra")

from freewalk.apps.simulate import SimulateRequest, simulate  # noqa: E402
from freewalk.apps.sweep import SweepConfig, run_sweep  # noqa: E402
from freewalk.apps.sweep_spec import load_spec, parse_spec  # noqa: E402
from freewalk.cli import main  # noqa: E402
from freewalk.errors import ConfigError  # noqa: E402
from freewalk.redirect.registry import CONTROLLERS  # noqa: E402

SMALL = """\
[sweep]
name = "small"

[[grid]]
rooms = ["square-10", "ballroom"]
controllers = ["none", "s2c", "potential-field"]
limits = ["dissertation"]
length_m = 30.0
paths = 2
beams = 61
"""


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_spec_expands_the_grid_in_file_order() -> None:
    spec = parse_spec(SMALL, "small.toml")
    assert len(spec.tasks) == 2 * 3 * 2
    assert [t.seed for t in spec.tasks[:2]] == [0, 1]
    assert len({t.walk_id for t in spec.tasks}) == len(spec.tasks)
    every = parse_spec('[[grid]]\nrooms = ["court"]\ncontrollers = ["all"]\n', "a.toml")
    assert [t.controller for t in every.tasks] == list(CONTROLLERS)


def test_the_benchmark_spec_is_the_benchmark_grid() -> None:
    spec = load_spec(Path(__file__).parents[2] / "benchmarks/sweeps/redirection.toml")
    at_271 = [t for t in spec.tasks if t.beams == 271]
    assert len(at_271) == 6 * 2 * 8 * 20  # the eight controllers it was measured with
    assert len(spec.tasks) - len(at_271) == 6 * 2 * 3


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        (SMALL.replace('"ballroom"', '"ballroon"'), 5, "unknown room 'ballroon'"),
        (SMALL.replace('"s2c"', '"s2x"'), 6, "unknown controller 's2x'"),
        (SMALL.replace("paths = 2", "pathz = 2"), 9, "unknown key 'pathz'"),
        (SMALL.replace('limits = ["dissertation"]', 'limits = ["lax"]'), 7, "lax"),
        (SMALL + "\n[extra]\nx = 1\n", 12, "unknown key 'extra'"),
        (SMALL.replace("paths = 2", "paths = 0"), 9, "paths must be"),
        (SMALL.replace("length_m = 30.0", "length_m = 30.0 30"), 8, "not valid TOML"),
        (SMALL + '\n[[replay]]\nfolder = "no/such/dir"\n', 13, "no such folder"),
    ],
)
def test_bad_spec_names_the_file_and_line(text: str, line: int, words: str) -> None:
    with pytest.raises(ConfigError) as err:
        parse_spec(text, "lab.toml")
    assert f"lab.toml:{line}:" in str(err.value)
    assert words in str(err.value)


def test_cli_bad_spec_is_one_line_before_anything_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text(SMALL.replace('"s2c"', '"s2x"'))
    with pytest.raises(SystemExit) as done:
        main(["sweep", str(spec), "--out", str(tmp_path / "out")])
    assert done.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{spec}:6:" in err and "s2x" in err
    assert not (tmp_path / "out").exists()


def test_rows_are_the_per_walk_function_and_identical_for_1_and_2_workers(tmp_path: Path) -> None:
    spec = parse_spec(SMALL, "small.toml")
    one = run_sweep(spec, tmp_path / "w1", SweepConfig(workers=1, flush_every=3))
    two = run_sweep(spec, tmp_path / "w2", SweepConfig(workers=2, flush_every=3))
    assert one.counts["run"] == two.counts["run"] == 12 and one.counts["errors"] == 0
    assert _sha(tmp_path / "w1/walks.parquet") == _sha(tmp_path / "w2/walks.parquet")
    table = pq.read_table(tmp_path / "w2/walks.parquet").to_pylist()
    assert [r["walk_id"] for r in table] == [t.walk_id for t in spec.tasks]
    # A row holds exactly what apps/simulate.py's per-walk function gives for that seed.
    r = table[3]
    ref = simulate(
        SimulateRequest(
            r["room"], r["controller"], r["limits"], "random", 1, 30.0, r["seed"], beams=61
        )
    )
    m = ref.report["runs"][0]
    assert r["reset_count"] == m["resets"]
    assert r["sum_virtual_distance_travelled"] == m["virtual_distance_m"]
    assert r["distance_to_boundary_average"] == m["mean_wall_distance_m"]
    assert r["resets_per_100m"] == pytest.approx(m["resets_per_100m"])
    # Parts were written as the rows arrived (flush_every=3), then the sorted table.
    assert len(list((tmp_path / "w1/parts").glob("part-*[0-9a-f].parquet"))) >= 4
    for name in ("resets_vs_area.png", "distributions.png", "sweep.json", "walks_timing.parquet"):
        assert (tmp_path / "w1" / name).stat().st_size > 0
    cells = {(c["room"], c["controller"]): c for c in one.summary}
    assert cells[("square-10", "none")]["n"] == 2


def test_rerun_skips_finished_rows_and_resumes_after_an_interruption(tmp_path: Path) -> None:
    spec = parse_spec(SMALL, "small.toml")
    out = tmp_path / "out"
    first = run_sweep(spec, out, SweepConfig(workers=1, flush_every=4, plots=False))
    reference = _sha(out / "walks.parquet")
    again = run_sweep(spec, out, SweepConfig(workers=1, plots=False))
    assert again.counts["run"] == 0 and again.counts["skipped_already_done"] == 12
    # An interruption: the last part lost (and the final table never written).
    parts = sorted((out / "parts").glob("part-*[0-9a-f].parquet"), key=lambda p: p.stat().st_mtime)
    lost = len(pq.read_table(parts[-1]))
    parts[-1].unlink()
    (out / "walks.parquet").unlink()
    resumed = run_sweep(spec, out, SweepConfig(workers=2, plots=False))
    assert resumed.counts["run"] == lost and first.counts["run"] == 12
    assert _sha(out / "walks.parquet") == reference
    # A bigger sweep over the same folder runs only the new walks.
    bigger = parse_spec(SMALL.replace("paths = 2", "paths = 3"), "small.toml")
    grown = run_sweep(bigger, out, SweepConfig(workers=2, plots=False))
    assert grown.counts["run"] == 6 and len(grown.rows) == 18


def test_a_walk_that_fails_is_an_error_row_not_a_crash(tmp_path: Path) -> None:
    # A U-shaped room: its centre (the default start) lies in the notch, outside the walls.
    room = tmp_path / "u.json"
    room.write_text(
        '{"name": "u", "walls": [[0,0],[10,0],[10,10],[8,10],[8,2],[2,2],[2,10],[0,10]]}'
    )
    text = f'[[grid]]\nrooms = ["{room}", "square-6"]\ncontrollers = ["none"]\nlength_m = 20.0\n'
    result = run_sweep(parse_spec(text, "t.toml"), tmp_path / "o", SweepConfig(workers=1))
    bad, good = result.rows
    assert bad["status"] == "error" and "outside the walkable area" in bad["error"]
    assert good["status"] == "ok" and result.counts["errors"] == 1
    assert [c["room"] for c in result.summary] == ["square-6"]


def test_replay_every_recorded_session_in_a_folder(tmp_path: Path) -> None:
    from freewalk.apps.demo import DemoConfig, run_demo

    runs = tmp_path / "runs"
    cfg = DemoConfig(room="square-8", minutes=0.1, mapping_length_m=20.0, seed=3)
    run_demo(cfg, runs / "a")
    (runs / "not-a-run").mkdir()
    spec = parse_spec(f'[[replay]]\nfolder = "{runs}"\n', "r.toml")
    assert [Path(t.run_dir).name for t in spec.tasks] == ["a"]
    result = run_sweep(spec, tmp_path / "out", SweepConfig(workers=1, plots=False))
    (row,) = result.rows
    assert row["kind"] == "replay" and row["status"] == "ok", row
    assert row["identical_to_recording"] is True and row["room"] == "square-8"
    assert row["reset_count"] is not None and row["sum_virtual_distance_travelled"] > 0
    assert (tmp_path / "out/replays/a/trajectory_virtual.tum").is_file()
    assert not (runs / "a" / "replay").exists()  # the recording is left alone
