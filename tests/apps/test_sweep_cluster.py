"""A sweep on a real multi-process Dask cluster: `dask scheduler` and two `dask worker`
processes on loopback, as a user starts them on several machines.

The table through ``--scheduler`` equals the same sweep run locally, bit for bit;
a worker killed mid-sweep has its walks rerun on the other one, and counted.
Every process is started in its own session and killed with its group at the end.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed", reason="needs the [sweep] extra")

from freewalk.apps.sweep import (  # noqa: E402
    SweepConfig,
    loopback_scheduler_args,
    loopback_worker_args,
    run_sweep,
)
from freewalk.apps.sweep_spec import parse_spec  # noqa: E402
from freewalk.cli import main  # noqa: E402

SPEC = """\
[sweep]
name = "cluster"

[[grid]]
rooms = ["square-10", "ballroom"]
controllers = ["none", "s2o", "potential-field"]
length_m = {length}
paths = {paths}
beams = 61
"""
DASK = Path(sys.executable).parent / "dask"


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [str(DASK), *args],
        stdout=log.open("wb"),
        stderr=subprocess.STDOUT,
        start_new_session=True,  # its own process group: the nanny and its worker die together
    )


def _kill(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait(timeout=10)


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[tuple[str, dict[str, subprocess.Popen[bytes]]]]:
    """(scheduler address, {name: process}) of a scheduler and two workers on 127.0.0.1."""
    sched_file = tmp_path / "scheduler.json"
    procs: dict[str, subprocess.Popen[bytes]] = {}
    try:
        procs["scheduler"] = _start(
            loopback_scheduler_args(sched_file),
            tmp_path / "scheduler.log",
        )
        deadline = time.monotonic() + 30
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert sched_file.exists(), (tmp_path / "scheduler.log").read_text()
        address = json.loads(sched_file.read_text())["address"]
        for name in ("worker-a", "worker-b"):
            procs[name] = _start(
                loopback_worker_args(address, name),
                tmp_path / f"{name}.log",
            )
        with distributed.Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, procs
    finally:
        for p in procs.values():
            _kill(p)


@pytest.mark.slow
def test_sweep_through_scheduler_equals_local_and_survives_a_dead_worker(
    tmp_path: Path, cluster: tuple[str, dict[str, subprocess.Popen[bytes]]]
) -> None:
    address, procs = cluster
    small = tmp_path / "small.toml"
    small.write_text(SPEC.format(length=30.0, paths=2))
    spec_small = parse_spec(small.read_text(), str(small))
    local = run_sweep(spec_small, tmp_path / "local", SweepConfig(workers=1, plots=False))
    with pytest.raises(SystemExit) as done:
        main(["sweep", str(small), "--scheduler", address, "--out", str(tmp_path / "remote")])
    assert done.value.code == 0
    assert _sha(tmp_path / "remote/walks.parquet") == _sha(tmp_path / "local/walks.parquet")
    assert local.counts["run"] == 12

    # Longer walks; worker-b is killed (SIGKILL, with its nanny) while it holds one.
    text = SPEC.format(length=120.0, paths=2)
    spec = parse_spec(text, "long.toml")
    reference = run_sweep(spec, tmp_path / "long-local", SweepConfig(workers=1, plots=False))
    long_spec = tmp_path / "long.toml"
    long_spec.write_text(text)
    # The remote sweep is a separate `freewalk sweep --scheduler` process, as a user runs it.
    sweep = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "from freewalk.cli import main; main()",
            "sweep",
            str(long_spec),
            "--scheduler",
            address,
            "--out",
            str(tmp_path / "long-remote"),
            "--no-plots",
        ],
        stdout=(tmp_path / "sweep.log").open("wb"),
        stderr=subprocess.STDOUT,
    )
    killed = False
    try:
        with distributed.Client(address, timeout=30) as client:
            deadline = time.monotonic() + 90
            while not killed and time.monotonic() < deadline and sweep.poll() is None:
                info = client.scheduler_info()["workers"]
                b = [a for a, w in info.items() if w.get("name") == "worker-b"]
                if b and client.processing(workers=b).get(b[0]):
                    _kill(procs["worker-b"])
                    killed = True
                time.sleep(0.05)
        sweep.wait(timeout=240)
    finally:
        if sweep.poll() is None:
            sweep.kill()
            sweep.wait(timeout=10)
    log = (tmp_path / "sweep.log").read_text()
    assert killed, "worker-b never held a walk"
    assert sweep.returncode == 0, log
    counts = json.loads((tmp_path / "long-remote/sweep.json").read_text())
    assert counts["run"] == len(spec.tasks) == 12
    assert counts["walks_rerun_after_worker_loss"] >= 1, log
    assert "rerun after a worker died" in log
    remote_sha = _sha(tmp_path / "long-remote/walks.parquet")
    assert remote_sha == _sha(tmp_path / "long-local/walks.parquet")
    assert reference.counts["walks_rerun_after_worker_loss"] == 0
