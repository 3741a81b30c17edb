"""The operator's live page: a session sink that serves a browser view on loopback.

Why a small page over a WebSocket (not viser): the view is a 2D plan (the room's
lines, the scan, the real path blue and the virtual path red, as in the
dissertation's Figures 73-78) with warnings and two gauges -- a 2D canvas draws it
in any browser with no GPU or WebGL (headless Chromium on CI has neither), the
page is one self-contained HTML file shipped with the package (no network, no
build step), and the server is the ``websockets`` library the pose stream already
uses (extra ``[stream]``): one port serves the page (``GET /``) and its updates
(``/ws``). viser would bring a three.js scene, a 3D camera and a heavier
dependency for a flat map.

It never slows the frame loop: ``on_frame`` does O(1) work (path points appended
when the user moved 5 cm, the latest state put into a bounded deque that drops
the oldest and counts it), and everything else -- JSON, the scan's points in the
map, the sockets -- runs on the server's own thread at ``rate_hz`` (20 Hz).
Clients that read slowly get the latest state only (their queue holds one update).

Messages (JSON): ``hello`` once per client (map segments, optional occupancy grid,
the limits and the paths so far), ``update`` at rate_hz, ``end`` when the session
closes. The page shows "no session" when nothing is behind it.
"""

from __future__ import annotations

import asyncio
import collections
import json
import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from http import HTTPStatus
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.core.pose import VirtualPose
from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError, require

WEB_SCHEMA = "freewalk.web/1"


@dataclass(frozen=True)
class WebConfig:
    """The page's server and its update budget.

    host/port: where to listen (loopback by default; port 0 picks a free one);
    rate_hz: updates per second sent to the page; queue_size: states waiting for
    the server thread (the oldest is dropped and counted); path_step_m: a path
    point is kept when the user moved this far; scan_points: at most this many scan
    points per update; limit_deg_s: the injected-rotation gauge's full scale (the
    limits' rate at 1 m/s walking); frame_budget_ms: the frame-time gauge's budget
    (1 / display rate); head_timeout_s: no head-IMU sample for this long = dropout;
    scan_timeout_s: a scan older than this is not drawn (runtime/health.py's laser timeout).
    """

    host: str = "127.0.0.1"
    port: int = 8080
    rate_hz: float = 20.0
    queue_size: int = 4
    path_step_m: float = 0.05
    scan_points: int = 361
    limit_deg_s: float = 13.0
    frame_budget_ms: float = 1000.0 / 60.0
    head_timeout_s: float = 0.2
    scan_timeout_s: float = 0.25
    title: str = "freewalk"

    def __post_init__(self) -> None:
        if not self.rate_hz > 0 or self.queue_size < 1:
            raise ConfigError("the live page needs rate_hz > 0 and queue_size >= 1")


def parse_web(text: str) -> tuple[str, int]:
    """'HOST:PORT' or 'PORT' -> (host, port); loopback when no host is given."""
    host, _, port = text.rpartition(":")
    try:
        return host or "127.0.0.1", int(port)
    except ValueError:
        raise ConfigError(f"--web must be HOST:PORT or PORT, got {text!r}") from None


def page_html() -> str:
    """The page (src/freewalk/viz/web_page.html)."""
    return resources.files("freewalk.viz").joinpath("web_page.html").read_text(encoding="utf-8")


@dataclass
class _State:
    """What the loop hands the server thread: references only, no copies."""

    pose: VirtualPose
    scan: LaserScan | None
    frame_ms: float
    frame_ms_max: float
    head_out: bool
    wall_s: float


def scan_points_map(scan: LaserScan, T_map_base: FloatArray, max_points: int) -> list[list[float]]:
    """The scan's finite returns in ``map`` (laser at base_link), at most max_points of them."""
    r = np.asarray(scan.ranges_m, dtype=float)
    step = max(1, math.ceil(r.shape[0] / max_points))
    a = scan.angles_rad()[::step]
    r = r[::step]
    ok = np.isfinite(r) & (r >= scan.range_min_m) & (r <= scan.range_max_m)
    x, y, th = (float(v) for v in T_map_base)
    ang = a[ok] + th
    px = x + r[ok] * np.cos(ang)
    py = y + r[ok] * np.sin(ang)
    return np.round(np.column_stack([px, py]), 3).tolist()


class WebSink:
    """A session sink serving the live page (``on_events`` / ``on_frame`` / ``close``)."""

    stats_key = "web"  # its counts in summary.json

    def __init__(
        self,
        config: WebConfig | None = None,
        segments: FloatArray | None = None,
        map_path: str | Path | None = None,
        grid: dict[str, Any] | None = None,
    ) -> None:
        self.config = config or WebConfig()
        self._server_mod = require("websockets.asyncio.server", "stream")
        self._segments = None if segments is None else np.asarray(segments, dtype=float)
        self._map_path = None if map_path is None else Path(map_path)
        self._grid = grid
        self._hello_map: list[list[float]] | None = None
        # Loop side: touched by on_frame / on_events only.
        self._states: collections.deque[_State] = collections.deque(maxlen=self.config.queue_size)
        self._real: list[tuple[float, float]] = []
        self._virtual: list[tuple[float, float]] = []
        self._scan: LaserScan | None = None
        self._last_head_t = -math.inf
        self._last_frame_wall: float | None = None
        self._frame_ms_max = 0.0
        self._next_pub = 0.0
        self._period = 1.0 / self.config.rate_hz
        self.frames = 0
        self.queued = 0
        self.dropped = 0  # states dropped because the server thread was behind
        self.skipped = 0  # states the server thread superseded by a newer one (its count)
        # Server side.
        self.sent = 0  # updates sent (all clients)
        self.client_dropped = 0  # updates a slow client never got
        self.connections = 0
        self._clients: dict[Any, asyncio.Queue[str]] = {}
        self._ended = False
        self._loop = asyncio.new_event_loop()
        self._stop: asyncio.Event | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.port = self.config.port
        self._thread = threading.Thread(target=self._run, name="freewalk-web", daemon=True)
        self._thread.start()
        self._ready.wait(timeout=10.0)
        if self._error is not None:
            raise ConfigError(
                f"cannot serve the live page on {self.config.host}:{self.config.port}: "
                f"{self._error}"
            )

    @property
    def url(self) -> str:
        return f"http://{self.config.host}:{self.port}/"

    # ---- the loop's side: O(1) per frame -------------------------------------------------

    def on_events(self, events: Sequence[tuple[str, object]]) -> None:
        for stream, msg in events:
            if stream == "laser" and isinstance(msg, LaserScan):
                self._scan = msg
            elif stream == "head":
                self._last_head_t = float(getattr(msg, "t_s", self._last_head_t))

    def on_frame(self, pose: VirtualPose) -> None:
        now = time.monotonic()
        frame_ms = 0.0 if self._last_frame_wall is None else 1e3 * (now - self._last_frame_wall)
        self._last_frame_wall = now
        self._frame_ms_max = max(self._frame_ms_max, frame_ms)
        self.frames += 1
        if pose.T_map_base is not None:
            self._keep(self._real, float(pose.T_map_base[0]), float(pose.T_map_base[1]))
        self._keep(self._virtual, float(pose.position_m[0]), float(pose.position_m[1]))
        if now < self._next_pub:
            return
        # Keep the phase (a frame every 16.7 ms would otherwise stretch 50 ms to 66.7 ms).
        self._next_pub = max(self._next_pub + self._period, now - self._period)
        if len(self._states) == self._states.maxlen:
            self.dropped += 1  # the deque drops the oldest on append
        head_out = pose.t_s - self._last_head_t > self.config.head_timeout_s
        self._states.append(_State(pose, self._scan, frame_ms, self._frame_ms_max, head_out, now))
        self.queued += 1
        self._frame_ms_max = 0.0

    def _keep(self, pts: list[tuple[float, float]], x: float, y: float) -> None:
        if pts:
            px, py = pts[-1]
            if (x - px) ** 2 + (y - py) ** 2 < self.config.path_step_m**2:
                return
        pts.append((round(x, 3), round(y, 3)))

    def stats(self) -> dict[str, int]:
        """Counts for the summary: updates queued, dropped, sent; connections."""
        return {
            "web_updates_queued": self.queued,
            "web_updates_dropped": self.dropped + self.skipped,
            "web_updates_sent": self.sent,
            "web_client_dropped": self.client_dropped,
            "web_connections": self.connections,
        }

    def close(self) -> None:
        """Tell the pages the session ended, then stop the server."""
        if self._loop.is_closed():
            return
        try:
            self._loop.call_soon_threadsafe(self._finish)
        except RuntimeError:
            return
        self._thread.join(timeout=5.0)

    # ---- the server thread ---------------------------------------------------------------

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._serve())
        except OSError as exc:
            self._error = exc
            self._ready.set()
        finally:
            self._loop.close()

    async def _serve(self) -> None:
        self._stop = asyncio.Event()
        serve = self._server_mod.serve  # type: ignore[attr-defined]
        async with serve(
            self._handler,
            self.config.host,
            self.config.port,
            process_request=self._http,
            max_size=2**16,
        ) as server:
            self.port = int(server.sockets[0].getsockname()[1])
            self._ready.set()
            pump = asyncio.ensure_future(self._pump())
            await self._stop.wait()
            pump.cancel()
            for q in list(self._clients.values()):
                self._offer(q, json.dumps({"type": "end"}))
            await asyncio.sleep(0.2)  # let the handlers send "end"

    def _http(self, connection: Any, request: Any) -> Any:
        """GET / is the page; /ws upgrades to the update stream."""
        path = request.path.split("?", 1)[0]
        if path == "/ws":
            return None
        if path in ("/", "/index.html"):
            response = connection.respond(HTTPStatus.OK, page_html())
            del response.headers["Content-Type"]  # respond() made it text/plain
            response.headers["Content-Type"] = "text/html; charset=utf-8"
            response.headers["Cache-Control"] = "no-store"
            return response
        return connection.respond(HTTPStatus.NOT_FOUND, "not found\n")

    async def _handler(self, websocket: Any) -> None:
        queue: asyncio.Queue[str] = asyncio.Queue(maxsize=1)
        self._clients[websocket] = queue
        self.connections += 1
        try:
            await websocket.send(json.dumps(self._hello()))
            while True:
                text = await queue.get()
                await websocket.send(text)
                if text.startswith('{"type": "end"'):
                    break
                self.sent += 1
        except Exception:  # any client failure ends that client only
            pass
        finally:
            self._clients.pop(websocket, None)

    def _offer(self, queue: asyncio.Queue[str], text: str) -> None:
        if queue.full():
            queue.get_nowait()
            self.client_dropped += 1
        queue.put_nowait(text)

    async def _pump(self) -> None:
        """Turn the newest state into an update for every client, rate_hz times a second."""
        sent_real = sent_virtual = 0
        poll_s = max(self._period / 2, 0.005)
        while True:
            await asyncio.sleep(poll_s)
            state, n = None, 0
            while self._states:  # popleft is atomic: the loop may append meanwhile
                state, n = self._states.popleft(), n + 1
            if state is None:
                continue
            self.skipped += n - 1  # older states superseded by the newest
            n_real, n_virtual = len(self._real), len(self._virtual)
            msg = self._update(
                state, self._real[sent_real:n_real], self._virtual[sent_virtual:n_virtual]
            )
            sent_real, sent_virtual = n_real, n_virtual
            text = json.dumps(msg)
            for q in list(self._clients.values()):
                # A client that missed updates gets the whole path again.
                self._offer(q, text)

    def _map_segments(self) -> list[list[float]]:
        """The map file's lines once it exists (the demo writes it after mapping), else the room."""
        if self._hello_map is not None:
            return self._hello_map
        if self._map_path is not None and self._map_path.is_file():
            from freewalk.logs.mapfile import read_map

            self._hello_map = np.round(read_map(self._map_path).segments, 3).tolist()
            return self._hello_map
        return [] if self._segments is None else np.round(self._segments, 3).tolist()

    def _hello(self) -> dict[str, Any]:
        c = self.config
        return {
            "type": "hello",
            "schema": WEB_SCHEMA,
            "title": c.title,
            "segments": self._map_segments(),
            "grid": self._grid,
            "limit_deg_s": c.limit_deg_s,
            "frame_budget_ms": c.frame_budget_ms,
            "rate_hz": c.rate_hz,
            "real": list(self._real),
            "virtual": list(self._virtual),
        }

    def _update(
        self, s: _State, real_add: list[tuple[float, float]], virtual_add: list[tuple[float, float]]
    ) -> dict[str, Any]:
        p = s.pose
        warnings = []
        if not p.steering_ok:
            warnings.append("LASER LOST: baseline rotation only")
        if not p.walking_enabled:
            warnings.append("FOOT IMU DROPOUT: walking stopped")
        if s.head_out:
            warnings.append("HEAD IMU DROPOUT: head frozen")
        if p.reset.active:
            warnings.append(f"RESET IN PROGRESS ({p.reset.kind}): turn the user")
        # The current scan only: a stale one (laser out) drawn at today's pose would mislead.
        fresh = s.scan is not None and p.t_s - s.scan.t_s <= self.config.scan_timeout_s
        scan = (
            scan_points_map(s.scan, p.T_map_base, self.config.scan_points)
            if fresh and s.scan is not None and p.T_map_base is not None
            else []
        )
        return {
            "type": "update",
            "t_s": round(p.t_s, 3),
            "frame": p.frame,
            "real_pose": None
            if p.T_map_base is None
            else [round(float(v), 4) for v in p.T_map_base],
            "virtual_pose": [
                round(float(p.position_m[0]), 4),
                round(float(p.position_m[1]), 4),
                round(float(p.yaw_rad), 4),
            ],
            "real_add": real_add,
            "virtual_add": virtual_add,
            "scan": scan,
            "reset": {"active": p.reset.active, "kind": p.reset.kind, "count": p.reset.count},
            "warnings": warnings,
            "frame_ms": round(s.frame_ms, 3),
            "frame_ms_max": round(s.frame_ms_max, 3),
            "injected_deg_s": round(math.degrees(p.injected_yaw_rate_rad_s), 4),
            "injected_total_deg": round(math.degrees(p.injected_yaw_total_rad), 2),
            "dropped": self.dropped + self.skipped,
            "queued": self.queued,
        }

    def _finish(self) -> None:
        self._ended = True
        if self._stop is not None:
            self._stop.set()


def web_sink_for(
    web: str,
    segments: FloatArray | None,
    map_path: str | Path | None,
    limits: str,
    display_rate_hz: float = 60.0,
    title: str = "freewalk",
) -> WebSink:
    """The sink the ``--web HOST:PORT`` options make (the gauges scaled to the limits)."""
    from freewalk.redirect.limits import get_limits

    host, port = parse_web(web)
    lim = get_limits(limits)
    cfg = WebConfig(
        host=host,
        port=port,
        limit_deg_s=math.degrees(lim.walking_rate_rad_s(1.0)),
        frame_budget_ms=1000.0 / display_rate_hz,
        title=title,
    )
    return WebSink(cfg, segments=segments, map_path=map_path)


def run_limits(run_dir: str | Path) -> str:
    """The limits preset a run folder was recorded with (RUN/session.json), for the gauge."""
    path = Path(run_dir) / "session.json"
    try:
        return str(json.loads(path.read_text(encoding="utf-8")).get("limits", "dissertation"))
    except (OSError, ValueError):
        return "dissertation"


def play_run(run_dir: str | Path, sink: WebSink, speed: float = 1.0) -> int:
    """Play a recorded run on the live page at wall-clock pace; returns the poses shown.

    The poses come from RUN/virtual_poses.jsonl, the scans from the bag (RUN/session,
    read as it plays) when the ``[ros]`` extra is installed.
    """
    from freewalk.viz.viewer import load_run_poses

    poses = load_run_poses(run_dir)
    scans = _BagScans(Path(run_dir) / "session")
    t0_wall, t0 = time.monotonic(), poses[0].t_s if poses else 0.0
    try:
        for pose in poses:
            for scan in scans.until(pose.t_s):
                sink.on_events([("laser", scan)])
            sink.on_events([("head", pose)])  # the recording kept the head: no dropout
            ahead = (pose.t_s - t0) / speed - (time.monotonic() - t0_wall)
            if ahead > 0:
                time.sleep(ahead)
            sink.on_frame(pose)
    finally:
        sink.close()
    return len(poses)


class _BagScans:
    """The bag's scans in time order, taken lazily up to a time (none without the bag)."""

    def __init__(self, bag: Path) -> None:
        self._it: Any = iter(())
        self._next: LaserScan | None = None
        if bag.exists():
            try:
                from freewalk.logs.rosbag import iter_bag

                self._it = (item for _, _, item in iter_bag(bag) if isinstance(item, LaserScan))
            except Exception:  # no [ros] extra or an unreadable bag: the page shows no scan
                self._it = iter(())

    def until(self, t_s: float) -> list[LaserScan]:
        out: list[LaserScan] = []
        while True:
            if self._next is None:
                self._next = next(self._it, None)
                if self._next is None:
                    return out
            if self._next.t_s > t_s:
                return out
            out.append(self._next)
            self._next = None
