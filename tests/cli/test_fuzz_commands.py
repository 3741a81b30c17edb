"""Malformed files through the commands: exit 0 or 2 with one line, never a traceback.

A generated sample of each reader's malformed inputs (tests/fuzzing.py; not stored)
goes through the command that reads it -- in process through ``freewalk.cli.main``
(the exit code is SystemExit's), and a few through a real ``freewalk`` subprocess,
where a traceback would show on stderr.
"""

from __future__ import annotations

import gzip
import subprocess
import sys
from pathlib import Path

import pytest

from freewalk.cli import main
from tests.fuzzing import corpus
from tests.logs.test_fuzz_readers import carmen_text, map_text, room_text, sc_text, xio_text

pytestmark = pytest.mark.slow  # long: the suite starts it first (tests/conftest.py)

N_PER_KIND = 20
OK_CODES = {0, 2, 130}


def _kinds(tmp: Path) -> dict[str, tuple[str, bytes, bool, list[str]]]:
    """kind -> (file name, seed bytes, text mutations?, command with {} for the path)."""
    good_log = tmp / "good.log"
    good_log.write_bytes(carmen_text())
    return {
        "carmen": ("run.log", carmen_text(), True, ["map", "{}", "--out", str(tmp / "o.json")]),
        "carmen-gz": (
            "run.log.gz",
            gzip.compress(carmen_text()),
            False,
            ["map", "{}", "--out", str(tmp / "o.json")],
        ),
        "map": ("map.json", map_text(), True, ["localize", str(good_log), "--map", "{}"]),
        "room": (
            "room.json",
            room_text(),
            True,
            ["simulate", "--room", "{}", "--controller", "none", "--length-m", "5"],
        ),
        "xio": ("walk.csv", xio_text(), True, ["track", "{}"]),
        "sensorconnect": ("walk.csv", sc_text(), True, ["track", "{}"]),
    }


def _exit_code(args: list[str]) -> int:
    try:
        main(args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


@pytest.mark.parametrize("kind", ["carmen", "carmen-gz", "map", "room", "xio", "sensorconnect"])
def test_malformed_files_through_the_commands(
    kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    name, seed, text, command = _kinds(tmp_path)[kind]
    codes: dict[int, int] = {}
    for k, data in enumerate(corpus(seed, N_PER_KIND, text, salt=hash(kind) % 1000)):
        path = tmp_path / f"{k}-{name}"
        path.write_bytes(data)
        code = _exit_code([a.replace("{}", str(path)) for a in command])
        codes[code] = codes.get(code, 0) + 1
        err = capsys.readouterr().err
        assert code in OK_CODES, (kind, k, code, err)
        assert "Traceback" not in err
        if code == 2:
            assert err.strip().startswith("freewalk: error:") or "Usage:" in err
    assert sum(codes.values()) == N_PER_KIND


def test_malformed_files_through_a_real_process(tmp_path: Path) -> None:
    """A few variants through the installed entry point: stderr holds no traceback."""
    kinds = _kinds(tmp_path)
    for kind in ("carmen-gz", "room", "map", "xio"):
        name, seed, text, command = kinds[kind]
        for k, data in enumerate(corpus(seed, 1, text, salt=7)):
            path = tmp_path / f"p{k}-{name}"
            path.write_bytes(data)
            res = subprocess.run(
                [
                    sys.executable,
                    "-c",
                    "from freewalk.cli import main; main()",
                    *[a.replace("{}", str(path)) for a in command],
                ],
                capture_output=True,
                text=True,
                timeout=120,
            )
            assert res.returncode in OK_CODES, (kind, res.stderr)
            assert "Traceback" not in res.stderr, res.stderr
