"""The live page: the sink never holds the loop, the server speaks the protocol, and a real
headless Chromium shows the map, both paths and the warning during a short demo."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("websockets", reason="needs the [stream] extra")

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from freewalk.core.messages import LaserScan
from freewalk.core.pose import ResetState, VirtualPose
from freewalk.viz.web import WebConfig, WebSink, page_html, parse_web
from tests.browser import (
    assert_map_paths_and_warning,
    wait_for_paths,
    watch_live_page,
)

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


@pytest.mark.slow
def test_a_real_browser_shows_map_paths_and_the_warning_during_a_demo(tmp_path: Path) -> None:
    args = ["demo", "--minutes", "0.4", "--mapping-m", "20", "--out", str(tmp_path / "run")]
    args += ["--web", "127.0.0.1:0", "--fault", "laser-unplug@4+30"]  # unplugged at 4 s
    update = SCREENSHOT if os.environ.get("FREEWALK_UPDATE_DOC_IMAGES") else None
    check = watch_live_page(args, tmp_path, "LASER LOST", copy_screenshot_to=update)
    assert_map_paths_and_warning(check, "LASER LOST")


@pytest.mark.slow
def test_a_real_browser_shows_a_recorded_run_with_view_web(tmp_path: Path) -> None:
    """`freewalk view RUN --web --speed 3`: a recorded demo (the laser unplugged 4 s in)
    played on the page at 3x wall-clock pace, its map, both paths, its bag's scans and the
    warning."""
    run = tmp_path / "run"
    demo = [sys.executable, "-c", "from freewalk.cli import main; main()", "demo"]
    demo += ["--minutes", "0.3", "--mapping-m", "20", "--out", str(run)]
    demo += ["--fault", "laser-unplug@4+30"]
    done = subprocess.run(demo, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    view = ["view", str(run), "--web", "127.0.0.1:0", "--speed", "3"]
    check = watch_live_page(view, tmp_path, "LASER LOST")
    assert_map_paths_and_warning(check, "LASER LOST")


@pytest.mark.slow
def test_a_real_browser_shows_a_live_session_on_the_emulators(tmp_path: Path) -> None:
    """`freewalk live --web` on the Hokuyo and MicroStrain emulators (ptys): no head IMU
    (its warning from the start), then the laser is unplugged mid-session (the emulator's
    pty closed) and the page says so."""
    from freewalk.logs.mapfile import write_map
    from freewalk.logs.rooms import load_room

    LIVE_POINTS = 40  # the hive is smaller than the demo's court: 2 m are 80 px
    from freewalk.mapping.linemap import LineMap
    from freewalk.sensors.emulators.hokuyo_emulator import HokuyoEmulator
    from freewalk.sensors.emulators.microstrain_emulator import MicrostrainEmulator
    from freewalk.world.floorplan import polygon_edges

    write_map(tmp_path / "map.json", LineMap(segments=polygon_edges(load_room("hive").walls)))
    with HokuyoEmulator() as hok, MicrostrainEmulator() as ms:
        args = ["live", "--laser", hok.path, "--foot-imu", ms.path, "--map"]
        args += [str(tmp_path / "map.json"), "--room", "hive", "--start", "10,7,0"]
        args += ["--minutes", "0.25", "--out", str(tmp_path / "run"), "--web", "127.0.0.1:0"]

        def unplug_the_laser(page: Any) -> None:
            wait_for_paths(page, LIVE_POINTS, timeout_ms=300_000)  # 2 m of both paths first
            hok.stop()  # the pty closed: the device is gone

        # (the session keeps the devices' clock: on a loaded machine it runs slower than
        # wall-clock time, hence the long timeout)
        check = watch_live_page(
            args,
            tmp_path,
            "LASER LOST",
            during=unplug_the_laser,
            timeout_s=600.0,
            min_path_points=LIVE_POINTS,
        )
    assert_map_paths_and_warning(check, "LASER LOST")
    assert "HEAD IMU DROPOUT" in check.text  # no head IMU given
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["web"]["web_connections"] >= 1 and summary["faults"]["laser_outage"] >= 1
