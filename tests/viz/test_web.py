"""The live page: the sink never holds the loop, the server speaks the protocol, and a real
headless Chromium shows the map, both paths and the warning during a short demo."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("websockets", reason="needs the [stream] extra")

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from freewalk.core.messages import LaserScan
from freewalk.core.pose import ResetState, VirtualPose
from freewalk.viz.web import WebConfig, WebSink, page_html, parse_web

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
SCREENSHOT = Path(__file__).resolve().parents[2] / "docs" / "runtime-web.png"


def _pose(k: int, laser_ok: bool = True, reset: bool = False) -> VirtualPose:
    t = k / 60.0
    return VirtualPose(
        t_s=t,
        frame=k,
        position_m=np.array([0.02 * k, 0.01 * k, 0.0]),
        yaw_rad=0.1,
        head_q=np.array([1.0, 0.0, 0.0, 0.0]),
        injected_yaw_rate_rad_s=0.01,
        injected_yaw_total_rad=0.001 * k,
        T_virtual_world_map=np.zeros(3),
        reset=ResetState(active=reset, kind="2:1" if reset else "", count=int(reset)),
        T_map_base=np.array([0.02 * k, 0.0, 0.0]),
        steering_ok=laser_ok,
    )


def _scan(t: float) -> LaserScan:
    return LaserScan(
        t_s=t, angle_min_rad=-2.0, angle_increment_rad=0.01, ranges_m=np.full(401, 3.0)
    )


def test_parse_web_defaults_to_loopback() -> None:
    assert parse_web("8080") == ("127.0.0.1", 8080)
    assert parse_web("0.0.0.0:9") == ("0.0.0.0", 9)


def test_sink_is_o1_per_frame_bounded_and_counts_what_it_drops() -> None:
    sink = WebSink(WebConfig(port=0, rate_hz=1e6, queue_size=3))  # publish every frame
    try:
        for k in range(3000):
            sink.on_events([("laser", _scan(k / 60.0)), ("head", _scan(k / 60.0))])
            sink.on_frame(_pose(k))
        assert len(sink._states) <= 3
        assert sink.queued == 3000 and sink.dropped + sink.skipped >= 1
        # Paths keep a point per 5 cm of motion, not one per frame.
        assert 0 < len(sink._real) < 3000
    finally:
        sink.close()


def test_server_serves_the_page_and_updates_then_says_the_session_ended() -> None:
    sink = WebSink(WebConfig(port=0, rate_hz=50.0), segments=np.array([[0, 0, 5, 0], [5, 0, 5, 5]]))
    try:
        import urllib.request

        with urllib.request.urlopen(sink.url, timeout=5) as r:
            body = r.read().decode()
            assert r.headers["Content-Type"].startswith("text/html")
        assert body == page_html() and "NO SESSION" in body
        with connect(f"ws://127.0.0.1:{sink.port}/ws", open_timeout=5) as ws:
            hello = json.loads(ws.recv(timeout=5))
            assert hello["type"] == "hello" and hello["segments"][1] == [5.0, 0.0, 5.0, 5.0]
            for k in range(40):
                sink.on_events([("laser", _scan(k / 60.0))])
                sink.on_frame(_pose(k, laser_ok=k < 20, reset=k >= 30))
                time.sleep(0.01)
            updates = []
            while True:
                m = json.loads(ws.recv(timeout=5))
                if m["type"] == "update":
                    updates.append(m)
                if m["type"] == "update" and m["frame"] >= 35:
                    break
            last = updates[-1]
            assert any("LASER LOST" in w for w in last["warnings"])
            assert any("RESET IN PROGRESS" in w for w in last["warnings"])
            assert len(last["scan"]) > 100 and last["scan"][0][0] == pytest.approx(
                last["real_pose"][0] + 3.0 * np.cos(-2.0), abs=0.01
            )
            real = hello["real"] + [p for u in updates for p in u["real_add"]]
            assert len(real) >= 5 and real[-1][0] > real[0][0]
            sink.close()
            kinds = []
            try:
                while True:
                    kinds.append(json.loads(ws.recv(timeout=5))["type"])
            except ConnectionClosed:
                pass
            assert kinds[-1] == "end" and set(kinds) <= {"update", "end"}
    finally:
        sink.close()


def _browser():  # type: ignore[no-untyped-def]
    """Playwright driving the system's Chromium; fails (not skips) saying what to install."""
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


def _red_blue_black(png: bytes) -> tuple[int, int, int]:
    """Counts of path-red, path-blue and map-black pixels in a screenshot."""
    import io

    from matplotlib import image

    img = (image.imread(io.BytesIO(png), format="png")[..., :3] * 255).astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    red = int(np.sum((r > 200) & (g < 60) & (b < 60)))
    blue = int(np.sum((b > 200) & (r < 80) & (g < 100)))
    black = int(np.sum((r < 40) & (g < 40) & (b < 40)))
    return red, blue, black


@pytest.mark.slow
def test_a_real_browser_shows_map_paths_and_the_warning_during_a_demo(tmp_path: Path) -> None:
    manager = _browser()
    env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="200")
    cmd = [
        sys.executable,
        "-c",
        "from freewalk.cli import main; main()",
        "demo",
        "--minutes",
        "0.4",
        "--mapping-m",
        "20",
        "--out",
        str(tmp_path / "run"),
        "--web",
        "127.0.0.1:0",
        "--fault",
        "laser-unplug@4+30",
    ]
    demo = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
    )
    try:
        url = None
        assert demo.stdout is not None
        for line in demo.stdout:
            m = re.search(r"live page: (http://\S+)", line)
            if m:
                url = m.group(1)
                break
        assert url is not None, "the demo printed no live page address"
        with manager as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(url)
            page.wait_for_selector("#warnings div", timeout=60_000)  # the laser is unplugged at 4 s
            page.wait_for_function("Number(document.getElementById('rate').dataset.rate) >= 5")
            time.sleep(2.0)  # a few metres of both paths
            png = page.screenshot(path=str(tmp_path / "web.png"))
            text = page.inner_text("body")
            assert "LASER LOST" in text
            assert "NO SESSION" not in page.inner_text("#plan") or not page.is_visible("#nosession")
            red, blue, black = _red_blue_black(png)
            assert black > 2000, "no room map drawn"
            assert red > 80 and blue > 80, f"paths missing: red {red}, blue {blue} pixels"
            demo.wait(timeout=120)
            page.wait_for_selector("#nosession", state="visible", timeout=10_000)
            assert "session has ended" in page.inner_text("#nosession")
            browser.close()
        if os.environ.get("FREEWALK_UPDATE_DOC_IMAGES"):
            shutil.copy(tmp_path / "web.png", SCREENSHOT)
    finally:
        if demo.poll() is None:
            demo.kill()
        demo.wait(timeout=10)
    assert demo.returncode == 0
