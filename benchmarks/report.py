"""Write the tables of benchmarks/README.md from the committed results.

The results JSON is the one home of every figure: each table of the README sits between

    <!-- generated: NAME (benchmarks/report.py from results/FILE.json; do not edit) -->
    <!-- end: NAME -->

and is what ``markdown_tables(*docs)`` of the benchmark that wrote those files makes of
them.  The prose around the tables is written by hand.

    python benchmarks/report.py          # rewrite the tables from results/
    python benchmarks/report.py --check  # exit 1 when the README differs (the suite runs it)
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import re
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
README = HERE / "README.md"
sys.path.insert(0, str(HERE.parent / "src"))
sys.path.insert(0, str(HERE))

# section name -> (benchmark script, result files it renders together)
SECTIONS: dict[str, tuple[str, tuple[str, ...]]] = {
    "readers": ("readers", ("readers.json",)),
    "inertial": ("inertial", ("inertial.json",)),
    "redirection": ("redirection", ("redirection.json",)),
    "redirection-focus": ("redirection", ("redirection_focus.json",)),
    "redirection-multi": ("redirection", ("redirection_focus_multi.json",)),
    "sweep": ("sweep_scaling", ("sweep_scaling_quick.json", "sweep_scaling.json")),
    "sweep_cluster": ("sweep_cluster", ("sweep_cluster_quick.json", "sweep_cluster.json")),
    "web_live": ("web_live", ("web_live.json",)),
    "mapping": ("mapping", ("mapping.json",)),
    "runtime": ("runtime", ("runtime.json",)),
    "runtime-resets": ("runtime_resets", ("runtime_resets.json",)),
    "frame_timing": ("frame_timing", ("frame_timing.json",)),
}
BLOCK = re.compile(
    r"(<!-- generated: (?P<name>[\w-]+) \(benchmarks/report\.py[^>]*-->\n)(?P<body>.*?)"
    r"(<!-- end: (?P=name) -->)",
    re.S,
)


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"bench_{name}", HERE / f"{name}.py")
    if spec is None or spec.loader is None:
        raise SystemExit(f"benchmarks/{name}.py: cannot be loaded")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def render(name: str) -> str:
    """The Markdown of one section, from its result files."""
    script, files = SECTIONS[name]
    docs: list[dict[str, Any]] = []
    for f in files:
        path = RESULTS / f
        if not path.exists():
            return f"(not run yet: `benchmarks/results/{f}` is missing)"
        docs.append(json.loads(path.read_text(encoding="utf-8")))
    text: str = _script(script).markdown_tables(*docs)
    return text.strip()


def rewrite(readme: str) -> str:
    """The README with every generated block rendered anew."""

    def one(m: re.Match[str]) -> str:
        name = m.group("name")
        if name not in SECTIONS:
            raise SystemExit(f"{README}: unknown generated section {name!r}")
        return f"{m.group(1)}{render(name)}\n{m.group(4)}"

    return BLOCK.sub(one, readme)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the README is stale")
    args = ap.parse_args(argv)
    old = README.read_text(encoding="utf-8")
    found = {m.group("name") for m in BLOCK.finditer(old)}
    missing = sorted(set(SECTIONS) - found)
    if missing:
        print(f"{README}: no generated block for {', '.join(missing)}", file=sys.stderr)
        return 1
    new = rewrite(old)
    if args.check:
        if new != old:
            print(f"{README} is stale: run python benchmarks/report.py", file=sys.stderr)
            return 1
        return 0
    tmp = README.with_suffix(".md.tmp")
    tmp.write_text(new, encoding="utf-8")
    tmp.replace(README)
    print(f"wrote {README} ({len(found)} tables)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
