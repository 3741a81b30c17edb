"""``freewalk evaluate``: any TUM file scored on relations; the mounting from a bag; errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from freewalk.cli import app, main
from freewalk.core.messages import LaserScan
from freewalk.geometry.quaternion import q_from_euler
from freewalk.geometry.se2 import se2_compose, se2_relative
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.logs.tum import write_tum_2d

MOUNT = np.array([0.2, 0.0, 0.0])


def _files(tmp_path: Path) -> tuple[Path, Path, np.ndarray, np.ndarray]:
    n = 40
    t = 50.0 + 0.2 * np.arange(n)
    base = np.column_stack([0.1 * np.arange(n), np.zeros(n), 0.05 * np.arange(n)])
    i, j = np.arange(0, n - 5), np.arange(5, n)
    rel = se2_relative(base[i], base[j])
    lines = [
        f"{t[a]:.6f} {t[b]:.6f} {r[0]:.6f} {r[1]:.6f} 0 0 0 {r[2]:.6f}"
        for a, b, r in zip(i, j, rel, strict=True)
    ]
    rp = tmp_path / "x.relations"
    rp.write_text("\n".join(lines) + "\n")
    tum = write_tum_2d(
        tmp_path / "laser.tum", Trajectory2D(t, se2_compose(base, MOUNT), "map", "laser")
    )
    return tum, rp, t, base


def _value(out: str, key: str) -> float:
    line = next(ln for ln in out.splitlines() if key in ln)
    return float(line.split("│")[-2])


def test_laser_trajectory_with_offset_scores_zero(tmp_path: Path) -> None:
    tum, rp, _, _ = _files(tmp_path)
    res = CliRunner().invoke(
        app, ["evaluate", str(tum), "--relations", str(rp), "--laser-offset", "0.2,0,0"]
    )
    assert res.exit_code == 0, res.output
    assert _value(res.output, "trans_error_mean_m") < 1e-5
    assert _value(res.output, "relations_scored") == 35
    # without the mounting the turning laser shows an error
    res = CliRunner().invoke(app, ["evaluate", str(tum), "--relations", str(rp)])
    assert res.exit_code == 0 and _value(res.output, "trans_error_mean_m") > 1e-3


def test_offset_from_the_bags_tf_static(tmp_path: Path) -> None:
    pytest.importorskip("rosbags")
    from freewalk.logs.rosbag import write_ros1_bag
    from freewalk.logs.rosbag_codec import TfSample

    tum, rp, t, _ = _files(tmp_path)
    mount = TfSample(t[0], "base_link", "laser", np.array([0.2, 0.0, 0.0]), q_from_euler(0, 0, 0))
    scans = [("/scan", LaserScan(float(s), -1.5, 0.01, np.full(300, 4.0))) for s in t]
    bag = write_ros1_bag(tmp_path / "r.bag", [("/tf_static", mount), *scans])  # type: ignore[list-item]
    res = CliRunner().invoke(app, ["evaluate", str(tum), "--relations", str(rp), "--bag", str(bag)])
    assert res.exit_code == 0, res.output
    assert _value(res.output, "trans_error_mean_m") < 1e-5
    assert "tf_static" in res.output


def test_relations_of_another_log_is_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tum, _, _, _ = _files(tmp_path)
    other = tmp_path / "o.relations"
    other.write_text("1.0 2.0 0 0 0 0 0 0\n")
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", str(tum), "--relations", str(other)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "freewalk: error:" in err and "none of the 1 relations" in err
    assert "Traceback" not in err
    with pytest.raises(SystemExit):
        main(["evaluate", str(tum), "--relations", str(other), "--laser-offset", "1,2"])
    err = capsys.readouterr().err
    assert "--laser-offset" in err and "X,Y,YAW_DEG" in err
