"""The live page in a real browser: Debian's headless Chromium driven by playwright (never
``playwright install``: no browser download), for the demo, live and recorded-run tests.

:func:`watch_live_page` runs a ``freewalk ... --web 127.0.0.1:0`` command, opens the
address it prints, and checks what an operator would see: the room map, the real path
in blue and the virtual path in red (pixels of a screenshot), the expected warning
(page text), and "the session has ended" once the command is done.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from freewalk.viz.headless import CHROMIUM, CHROMIUM_ARGS


def playwright_manager() -> Any:
    """Playwright for the system's Chromium; fails (not skips) saying what to install."""
    if not Path(CHROMIUM).exists():
        pytest.fail(
            f"{CHROMIUM} is missing: install Debian's Chromium (as root: apt-get update && "
            "apt-get install -y chromium; .ci/run does this). Never 'playwright install'."
        )
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("the Python package playwright is missing: pip install -e '.[dev]'")
    return sync_playwright()


def red_blue_black(png: bytes) -> dict[str, int]:
    """Pixels of a screenshot of the plan: counts of path-red, path-blue and map-black, and
    the extent (bounding-box diagonal, px) of the red and of the blue ones -- a path a few
    metres long spans far more than the pose marker (a 7 px dot with an 18 px heading)."""
    from matplotlib import image

    img = (image.imread(io.BytesIO(png), format="png")[..., :3] * 255).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    masks = {
        "red": (r > 200) & (g < 60) & (b < 60),
        "blue": (b > 200) & (r < 80) & (g < 100),
        "black": (r < 40) & (g < 40) & (b < 40),
    }
    out = {k: int(m.sum()) for k, m in masks.items()}
    for k in ("red", "blue"):
        ys, xs = np.nonzero(masks[k])
        out[f"{k}_extent_px"] = int(np.hypot(np.ptp(xs), np.ptp(ys))) if len(xs) else 0
    return out


@dataclass
class PageCheck:
    """What the page showed: its text, the pixel counts, and the command's output."""

    min_path_points: int
    text: str
    pixels: dict[str, int]  # red_blue_black of the plan (the canvas only)
    path_points: tuple[int, int]  # (real, virtual) points the page holds
    no_session_shown: bool  # the "no session" notice, while the session ran
    screenshot: Path
    output: list[str] = field(default_factory=list)
    returncode: int | None = None


MIN_PATH_POINTS = 100  # the page keeps a point per 5 cm: 5 m of each path


def wait_for_paths(page: Any, points: int, timeout_ms: float = 120_000) -> None:
    """Until the page holds ``points`` points of the real and of the virtual path."""
    page.wait_for_function(
        f"window.freewalkPage.real.length >= {points} && "
        f"window.freewalkPage.virtual.length >= {points}",
        timeout=timeout_ms,
    )


def _freewalk(args: list[str]) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="200")
    cmd = [sys.executable, "-c", "from freewalk.cli import main; main()", *args]
    return subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
    )


def watch_live_page(
    args: list[str],
    tmp_path: Path,
    warning: str,
    during: Callable[[Any], None] | None = None,
    timeout_s: float = 180.0,
    copy_screenshot_to: Path | None = None,
    min_path_points: int = MIN_PATH_POINTS,
) -> PageCheck:
    """Run ``freewalk ARGS`` (which must hold ``--web 127.0.0.1:0``), watch its page until
    ``warning`` shows, screenshot it, and wait for the command's end and the page's "ended".

    ``during(page)`` runs once the page receives updates (e.g. unplug a device). The command's
    output is drained on a thread (a full pipe would stall it)."""
    manager = playwright_manager()
    proc = _freewalk(args)
    lines: list[str] = []
    found = threading.Event()
    url: list[str] = []

    def drain() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            m = re.search(r"live page: (http://\S+)", line)
            if m and not url:
                url.append(m.group(1))
                found.set()
        found.set()

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    shot = tmp_path / "web.png"
    try:
        found.wait(timeout=timeout_s)
        assert url, "the command printed no live page address:\n" + "".join(lines)
        with manager as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=list(CHROMIUM_ARGS))
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(url[0])
            page.wait_for_function(
                "Number(document.getElementById('rate').dataset.rate) >= 5", timeout=60_000
            )
            if during is not None:
                during(page)
            page.wait_for_function(
                f"document.getElementById('warnings').innerText.includes({warning!r})",
                timeout=60_000,
            )
            wait_for_paths(page, min_path_points)
            page.screenshot(path=str(shot))
            pixels = red_blue_black(page.locator("#c").screenshot(path=str(tmp_path / "plan.png")))
            text = page.inner_text("body")
            no_session_shown = page.is_visible("#nosession")
            points = page.evaluate(
                "[window.freewalkPage.real.length, window.freewalkPage.virtual.length]"
            )
            proc.wait(timeout=timeout_s)
            page.wait_for_selector("#nosession", state="visible", timeout=10_000)
            text_end = page.inner_text("#nosession")
            browser.close()
        assert "session has ended" in text_end
        if copy_screenshot_to is not None:
            shutil.copy(shot, copy_screenshot_to)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        reader.join(timeout=10)
    return PageCheck(
        min_path_points,
        text,
        pixels,
        (int(points[0]), int(points[1])),
        no_session_shown,
        shot,
        lines,
        proc.returncode,
    )


def assert_map_paths_and_warning(check: PageCheck, warning: str) -> None:
    """The operator's view: the warning in the page's text, the map and both paths drawn
    on the plan (pixels of the canvas alone: the red warning boxes are not counted)."""
    assert warning in check.text, check.text
    assert not check.no_session_shown, "the page said 'no session' during the session"
    px = check.pixels
    assert px["black"] > 2000, f"no room map drawn: {px}"
    assert min(check.path_points) >= check.min_path_points, check.path_points
    # a path of a few metres, not only the pose marker (a 7 px dot, an 18 px heading)
    assert px["blue_extent_px"] > 60 and px["red_extent_px"] > 60, f"paths not drawn: {px}"
    assert px["blue"] > 150 and px["red"] > 150, f"paths not drawn: {px}"
    assert check.returncode == 0, "".join(check.output)
