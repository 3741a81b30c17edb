"""Replay: a recorded session rerun from its bag reproduces the same trajectories."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from freewalk.apps.demo import DemoConfig, run_demo
from freewalk.apps.replay import read_session_bag, replay
from freewalk.errors import FormatError, InputError
from freewalk.logs.tum import read_tum
from freewalk.runtime.faults import Fault


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("replay") / "run"
    cfg = DemoConfig(
        room="square-10",
        minutes=0.25,
        mapping_length_m=20,
        seed=3,
        faults=(Fault("laser-unplug", 5.0, 1.0), Fault("corrupt-foot", 2, 3, 0.05)),
    )
    run_demo(cfg, out)
    return out


def test_replay_reproduces_the_trajectories_bit_for_bit(run_dir: Path) -> None:
    summary = replay(run_dir)
    assert summary["identical"] == {"trajectory_virtual.tum": True, "trajectory_real.tum": True}
    for name in ("trajectory_virtual.tum", "trajectory_real.tum"):
        _, a, _ = read_tum(run_dir / name)
        _, b, _ = read_tum(run_dir / "replay" / name)
        assert np.array_equal(a, b)
    original = json.loads((run_dir / "summary.json").read_text())
    for key in ("resets", "virtual_distance_m", "injected_rotation_deg", "faults"):
        assert summary[key] == original[key], key


def test_the_bag_holds_the_inputs_and_the_settings(run_dir: Path) -> None:
    meta, events, truth_t, truth, first_frame_s = read_session_bag(run_dir / "session")
    assert first_frame_s == 0.0  # a demo's frames start with its clock
    assert meta.controller == "potential-field" and meta.room == "square-10"
    streams = {s for s, _ in events}
    assert streams == {"foot", "head", "laser"}
    assert len(truth_t) > 10 and truth.shape == (len(truth_t), 3)


def test_replay_rejects_what_is_not_a_session(tmp_path: Path) -> None:
    with pytest.raises(InputError):
        replay(tmp_path)
    from freewalk.core.messages import ImuSample
    from freewalk.logs.rosbag import BagWriter

    with BagWriter(tmp_path / "session") as w:
        w.write_imu("/imu/foot", ImuSample(0.0, np.zeros(3), np.zeros(3)))
    with pytest.raises(FormatError, match="not a freewalk session bag"):
        replay(tmp_path)
