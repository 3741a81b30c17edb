"""Every command has examples in its --help, each is in the docs word for word (so
tests/test_docs.py runs it), and the help reads cleanly (no braces, no <bool>)."""

from __future__ import annotations

import re

import pytest
from typer.main import get_command
from typer.testing import CliRunner

from freewalk.cli import app
from freewalk.cli.examples import EXAMPLES

from ..test_docs import ALL, REPO

COMMANDS = sorted(get_command(app).commands)  # type: ignore[attr-defined]


def _flat(text: str) -> str:
    return re.sub(r"\s+", " ", text.replace("\\\n", " ")).strip()


def test_every_command_has_an_example() -> None:
    missing = [c for c in COMMANDS if not EXAMPLES.get(c)]
    assert not missing, f"add examples to freewalk/cli/examples.py for: {missing}"
    assert not set(EXAMPLES) - set(COMMANDS), "examples of a command that does not exist"


@pytest.mark.parametrize("command", COMMANDS)
def test_help_shows_the_examples_and_clean_metavars(command: str) -> None:
    res = CliRunner().invoke(app, [command, "--help"], env={"COLUMNS": "250"}, terminal_width=250)
    assert res.exit_code == 0, res.output
    help_text = _flat(res.output)
    assert "Examples" in help_text
    for example in EXAMPLES[command]:
        assert _flat(example.command) in help_text, example.command
    usage = next(line for line in res.output.splitlines() if "Usage:" in line)
    assert "{" not in usage, usage
    assert "<bool>" not in res.output
    for line in res.output.splitlines():
        if re.search(r"--(out|plot|json|trajectory|ground-truth|screenshot|map)\b", line):
            assert "<str>" not in line, line


def test_every_example_is_in_the_docs_and_runs_there() -> None:
    shown = {c.command for c in ALL if not c.skip}
    pages = " ".join(_flat(p.read_text()) for p in [REPO / "README.md", *REPO.glob("docs/*.md")])
    for examples in EXAMPLES.values():
        for example in examples:
            assert _flat(example.command) in pages, f"not in README/docs: {example.command}"
            assert example.command in shown, f"not run by tests/test_docs.py: {example.command}"
