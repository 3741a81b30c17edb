"""Every ``freewalk`` command in the README's and the docs' code blocks runs as written.

The commands of each page run in order, in one scratch folder per page, as the
``freewalk`` executable (so a later command reads what an earlier one wrote).
Three substitutions keep them runnable on any machine and in parallel with other
runs: ``../shared/data`` is the real data beside the repository, ``/tmp/`` is the
scratch folder's ``tmp/``, and the WebSocket port is a free one.  Commands that
name ``/dev/ttyACM0`` (the Hokuyo) or ``/dev/ttyUSB0`` (the MicroStrain) run
against the emulators on pseudo-terminals.  A command shown with
``freewalk: error: ...`` below it must exit 2.  A command that ends with ``&``, or
that ``freewalk.cli.examples`` marks ``ctrl-c``, is started in the background and
stopped when the page is done.  A comment line ``# needs: WHAT`` right above a
command marks one that cannot run here (real hardware); it is skipped with WHAT
as the reason.  ``# slow: WHY`` marks a long one, run when FREEWALK_DOCS_SLOW=1.
A command may start with environment assignments (``FREEWALK_SRL_MODELS=... freewalk``):
they are set for it.

Every help example (``freewalk.cli.examples``) appears in the docs
(``tests/cli/test_examples.py``), so this test runs them all.
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from freewalk.cli.examples import EXAMPLES

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
FREEWALK = Path(sys.executable).parent / "freewalk"
NEEDS = {ex.command: ex.needs for examples in EXAMPLES.values() for ex in examples}
DEVICES = ("/dev/ttyACM0", "/dev/ttyUSB0")
ENV_NAME = r"[A-Z][A-Z0-9_]*"
ENV_PREFIX = rf"(?:{ENV_NAME}=\S*\s+)*"  # FREEWALK_SRL_MODELS=... freewalk ...


@dataclass(frozen=True)
class DocCommand:
    page: Path
    line: int
    command: str  # as written, continuation lines joined
    expect_error: bool = False
    background: bool = False
    skip: str | None = None  # the reason, from a "# needs:" comment
    slow: str | None = None

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(REPO)}:{self.line}"


def _join(lines: list[str], i: int) -> tuple[str, int]:
    """The command starting at lines[i], with its backslash continuations; the next index."""
    text = lines[i]
    while text.rstrip().endswith("\\") and i + 1 < len(lines):
        i += 1
        text = text.rstrip()[:-1].rstrip() + " " + lines[i].strip()
    return text, i + 1


def _strip_comment(text: str) -> str:
    return re.sub(r"\s+#\s.*$", "", text).strip()


def doc_commands(page: Path) -> list[DocCommand]:
    """The ``freewalk`` commands of a page's fenced code blocks."""
    out: list[DocCommand] = []
    text = page.read_text(encoding="utf-8")
    for block in re.finditer(r"^```[^\n]*\n(.*?)^```", text, re.S | re.M):
        first_line = text[: block.start()].count("\n") + 2
        lines = block.group(1).splitlines()
        prompted = any(line.startswith("$ ") for line in lines)
        i, note = 0, ""
        while i < len(lines):
            raw = lines[i]
            body = raw[2:] if prompted and raw.startswith("$ ") else (None if prompted else raw)
            if prompted and raw.startswith("# "):
                body = raw  # a note above a prompted command
            if body is not None and body.strip().startswith("#"):
                note = body.strip()
                i += 1
                continue
            if body is None or not re.match(rf"^(time\s+)?{ENV_PREFIX}freewalk\s", body.strip()):
                i += 1
                continue
            start = i
            lines[i] = body
            command, i = _join(lines, i)
            command = _strip_comment(re.sub(r"^time\s+", "", command.strip()))
            background = command.endswith("&")
            command = command.rstrip("&").strip()
            after = lines[i] if i < len(lines) else ""
            needs = re.match(r"#\s*needs:\s*(.*)", note)
            slow = re.match(r"#\s*slow:\s*(.*)", note)
            out.append(
                DocCommand(
                    page,
                    first_line + start,
                    command,
                    expect_error=after.startswith("freewalk: error:"),
                    background=background or NEEDS.get(command) == "ctrl-c",
                    skip=needs.group(1) if needs else None,
                    slow=slow.group(1) if slow else None,
                )
            )
            note = ""
    return out


ALL = [c for page in PAGES for c in doc_commands(page)]
ENV_VAR = re.compile(rf"^({ENV_NAME})=(\S*)$")


def test_the_docs_show_commands() -> None:
    """The parser finds the README's examples (a guard against a silent empty run)."""
    readme = [c for c in ALL if c.page.name == "README.md"]
    assert len(readme) >= 10
    assert all(re.match(rf"{ENV_PREFIX}freewalk ", c.command) for c in ALL)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Page:
    """One page's scratch folder, its background processes and its emulators."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        (folder / "tmp").mkdir(parents=True, exist_ok=True)
        self.background: list[subprocess.Popen[str]] = []
        self.devices: dict[str, str] = {}
        self._emulators: list[object] = []

    def env_argv(self, command: str) -> tuple[dict[str, str], list[str]]:
        """The command's leading VAR=VALUE assignments (paths substituted), and its argv."""
        words = self._words(command)
        env: dict[str, str] = {}
        while words and (m := ENV_VAR.match(words[0])):
            env[m.group(1)] = m.group(2)
            words = words[1:]
        assert words and words[0] == "freewalk", command
        return env, [str(FREEWALK), *words[1:]]

    def _words(self, command: str) -> list[str]:
        text = command.replace("../shared/data", str(SHARED_DATA))
        text = text.replace("/tmp/", f"{self.folder}/tmp/")
        text = re.sub(r"(?<![\w/.])benchmarks/", f"{REPO}/benchmarks/", text)
        text = re.sub(r"(--websocket\s+127\.0\.0\.1:)\d+", rf"\g<1>{_free_port()}", text)
        if any(d in text for d in DEVICES):
            for device, pty in self.start_emulators().items():
                text = text.replace(device, pty)
        return shlex.split(text)

    def start_emulators(self) -> dict[str, str]:
        if not self.devices:
            pytest.importorskip("serial")
            from freewalk.sensors.emulators.hokuyo_emulator import HokuyoEmulator
            from freewalk.sensors.emulators.microstrain_emulator import MicrostrainEmulator

            hokuyo, gx3 = HokuyoEmulator(room="court"), MicrostrainEmulator()
            for em in (hokuyo, gx3):
                em.__enter__()
                self._emulators.append(em)
            self.devices = {"/dev/ttyACM0": hokuyo.path, "/dev/ttyUSB0": gx3.path}
        return self.devices

    def close(self) -> None:
        for proc in self.background:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
        for em in self._emulators:
            em.__exit__(None, None, None)  # type: ignore[attr-defined]


@pytest.fixture(scope="module")
def pages(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[Path, Page]]:
    made: dict[Path, Page] = {}

    class Pages(dict[Path, Page]):
        def __missing__(self, page: Path) -> Page:
            made[page] = Page(tmp_path_factory.mktemp(page.stem))
            self[page] = made[page]
            return made[page]

    yield Pages()
    for page in made.values():
        page.close()


def _wait_for_link(argv: list[str], proc: subprocess.Popen[str]) -> None:
    link = argv[argv.index("--link") + 1] if "--link" in argv else None
    deadline = time.monotonic() + 20
    while link is not None and not os.path.exists(link) and time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.1)
    assert link is None or os.path.exists(link), f"{link} did not appear"


@pytest.mark.slow
@pytest.mark.timeout(600)
@pytest.mark.parametrize("doc", ALL, ids=[c.id for c in ALL])
def test_doc_command_runs(doc: DocCommand, pages: dict[Path, Page]) -> None:
    if doc.skip:
        pytest.skip(f"needs {doc.skip}")
    if doc.slow and not os.environ.get("FREEWALK_DOCS_SLOW"):
        pytest.skip(f"slow ({doc.slow}); FREEWALK_DOCS_SLOW=1 runs it")
    if "../shared/data" in doc.command and not SHARED_DATA.is_dir():
        pytest.skip("../shared/data is not beside the repository")
    page = pages[doc.page]
    assigned, argv = page.env_argv(doc.command)
    env = {**os.environ, "COLUMNS": "120", **assigned}
    if doc.background:
        proc = subprocess.Popen(
            argv,
            cwd=page.folder,
            env=env,
            text=True,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )
        page.background.append(proc)
        _wait_for_link(argv, proc)
        return
    res = subprocess.run(
        argv, cwd=page.folder, env=env, capture_output=True, text=True, timeout=540
    )
    shown = f"{doc.id}: {doc.command}\nstdout:\n{res.stdout[-3000:]}\nstderr:\n{res.stderr[-3000:]}"
    if res.returncode == 2 and "pip install 'freewalk[" in res.stderr and not doc.expect_error:
        pytest.skip(f"an optional dependency is not installed: {res.stderr.strip()}")
    if doc.expect_error:
        assert res.returncode == 2, shown
        assert res.stderr.strip().startswith("freewalk: error:"), shown
    else:
        assert res.returncode == 0, shown
        assert "Traceback" not in res.stderr, shown


def _python_blocks(page: Path, needle: str) -> list[str]:
    text = page.read_text(encoding="utf-8")
    blocks = re.findall(r"^\s*```python\n(.*?)^\s*```", text, re.S | re.M)
    return [re.sub(r"^  ", "", b, flags=re.M) for b in blocks if needle in b]


@pytest.mark.slow
def test_websocket_client_of_the_docs_runs_without_warnings(tmp_path: Path) -> None:
    """docs/runtime.md's WebSocket client, against a real stream, with warnings as errors."""
    pytest.importorskip("websockets")
    (client,) = _python_blocks(REPO / "docs" / "runtime.md", "websockets.sync.client")
    made = subprocess.run(
        [str(FREEWALK), "demo", "--minutes", "0.05", "--mapping-m", "20", "--out", "run"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert made.returncode == 0, made.stderr
    port = _free_port()
    stream = subprocess.Popen(
        [str(FREEWALK), "stream", "run", "--websocket", f"127.0.0.1:{port}"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        code = client.replace("127.0.0.1:8765", f"127.0.0.1:{port}")
        deadline, res = time.monotonic() + 60, None
        while time.monotonic() < deadline:
            res = subprocess.run(
                [sys.executable, "-W", "error", "-c", code],
                capture_output=True,
                text=True,
                timeout=60,
            )
            if "ConnectionRefusedError" not in res.stderr:
                break
            time.sleep(0.3)
        assert res is not None and res.returncode == 0, res.stderr if res else ""
        hello, pose = res.stdout.splitlines()[:2]
        assert '"hello": true' in hello and '"position_m"' in pose
        assert "Warning" not in res.stderr
    finally:
        stream.kill()
        stream.wait(timeout=30)
