"""Every option is checked at parse time: a bad value is one line naming the option, the
value and what is allowed, exit code 2, no traceback, before any work starts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from freewalk.cli import main


@pytest.fixture
def run_folder(tmp_path: Path) -> Path:
    """A minimal run folder: two poses 0 s and 120 s, and a square map."""
    from freewalk.logs.mapfile import write_map
    from freewalk.mapping.linemap import LineMap

    from ..viz.test_viewer import _pose

    run = tmp_path / "run"
    run.mkdir()
    poses = [_pose(), _pose()]
    lines = []
    for k, t in enumerate((0.0, 120.0)):
        p = poses[k]
        object.__setattr__(p, "t_s", t)
        lines.append(p.to_json())
    (run / "virtual_poses.jsonl").write_text("\n".join(lines) + "\n")
    square = np.array([[0, 0, 10, 0], [10, 0, 10, 10], [10, 10, 0, 10], [0, 10, 0, 0]], float)
    write_map(run / "map.json", LineMap(segments=square))
    return run


CASES = [
    (["map", "sim:court", "--length", "nan", "--out", "m.json"], ["'--length'", "nan", "> 0"]),
    (["map", "sim:court", "--length", "-5", "--out", "m.json"], ["'--length'", "-5", "> 0"]),
    (["map", "sim:", "--out", "m.json"], ["SOURCE", "'sim:'", "sim:court"]),
    (["map", "sim:court", "--out", "DIR"], ["'--out'", "it is a folder"]),
    (["map", "sim:court", "--out", "m.json", "--plot", "m.gif"], ["'--plot'", ".png, .pdf, .svg"]),
    (["map", "sim:court", "--out", "m.json", "--seed", "-1"], ["'--seed'", "-1", ">= 0"]),
    (
        ["localize", "sim:court", "--map", "MAP", "--initial", "nan,nan,nan"],
        ["'--initial'", "nan,nan,nan", "finite"],
    ),
    (["localize", "sim:court", "--map", "MAP", "--initial", "1,2"], ["'--initial'", "X,Y,YAW_DEG"]),
    (["demo", "--reset-buffer", "-1"], ["'--reset-buffer'", "-1", ">= 0 and <= 10 (m)"]),
    (["demo", "--minutes", "0"], ["'--minutes'", "0", "> 0"]),
    (
        ["demo", "--minutes", "1", "--fault", "laser-unplug@90+5"],
        ["'--fault'", "laser-unplug@90+5", "< 60 s"],
    ),
    (["demo", "--websocket", "127.0.0.1:99999"], ["'--websocket'", "0..65535"]),
    (["simulate", "--room", "square-10", "--controller", "s2c", "--paths", "0"], ["'--paths'"]),
    (["simulate", "--room", "nowhere", "--controller", "s2c"], ["'--room'", "nowhere"]),
    (["simulate", "--room", "square-10", "--controller", "warp"], ["'--controller'", "s2c"]),
    (["view", "RUN", "--time", "5000"], ["--time 5000", "0 to 120 s"]),
    (["view", "RUN", "--screenshot", "v.pdf"], ["'--screenshot'", ".png, .jpg"]),
    (["view", "RUN", "--size", "0x0"], ["'--size'", ">= 16"]),
    (["record", "--out", "rec", "--duration", "-1"], ["'--duration'", "> 0"]),
    (["emulate", "hokuyo", "--garbage", "2"], ["'--garbage'", "<= 1"]),
    (["track", "missing.csv"], ["IMUFILE", "no such file"]),
]


@pytest.mark.parametrize(("args", "expected"), CASES, ids=[" ".join(a) for a, _ in CASES])
def test_bad_option_is_one_line_and_exit_2(
    args: list[str],
    expected: list[str],
    run_folder: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "map.json").write_text((run_folder / "map.json").read_text())
    subs = {"DIR": str(tmp_path), "MAP": "map.json", "RUN": str(run_folder)}
    with pytest.raises(SystemExit) as info:
        main([subs.get(a, a) for a in args])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("freewalk: error:"), err
    for text in expected:
        assert text in err[0], (text, err[0])
    assert not (tmp_path / "m.json").exists() and not (tmp_path / "runs").exists()
