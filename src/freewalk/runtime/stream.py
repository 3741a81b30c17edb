"""The pose stream to a VR engine: OSC over UDP and JSON over WebSocket.

Both run on loopback (127.0.0.1) unless another host is given, and neither can
block the per-frame loop: :meth:`PoseStream.on_frame` only appends to bounded
queues (the oldest pose is dropped when a queue is full, and counted); the sending
happens on background threads.  A client that is absent, slow or disconnects costs
the loop nothing; every drop and disconnect is counted in :meth:`PoseStream.stats`.

Schema (frames and units as in :mod:`freewalk.core.pose`: ROS REP 103, metres,
radians, virtual_world ENU-like with z up, body FLU, yaw CCW from above):

OSC, address ``/freewalk/pose``, 18 arguments per display frame::

    i frame      d t_s        f x_m  f y_m  f z_m  f yaw_rad
    f qw f qx f qy f qz       (head orientation in virtual_world)
    f eye_height_m            f injected_yaw_rate_rad_s   f injected_yaw_total_rad
    i reset_active            i reset_count
    f map_x_m f map_y_m f map_theta_rad   (T_virtual_world_map)

(type tags: i int32, d float64, f float32; t_s is the source clock in seconds.)

WebSocket: the server listens on HOST:PORT and serves at most ``max_clients`` clients
at once (16 by default; ``--max-clients``): one more is closed at once with code 1013
("try again later") and counted (``websocket_refused``).  Every client gets one text message
``{"schema": "freewalk.stream/1", "hello": true, ...}`` and then one
``freewalk.virtual_pose/1`` JSON object (see pose.py) per frame.

Converting for an engine (functions :func:`to_unity` and :func:`to_unreal`):

- Unity: left-handed, y up, x right, z forward, metres.  position
  ``(x_u, y_u, z_u) = (-y, z + eye_height, x)``; quaternion (x, y, z, w order)
  ``(qy, -qz, -qx, qw)`` (a mirror: the axis is mapped and the angle negated);
  heading ``eulerAngles.y = -degrees(yaw)``.
- Unreal: left-handed, z up, x forward, y right, centimetres.  location
  ``(100 x, -100 y, 100 (z + eye_height))``; FQuat (x, y, z, w) = ``(-qx, qy, -qz, qw)``;
  FRotator yaw ``-degrees(yaw)``, pitch ``-degrees(pitch)`` (REP 103 pitch is nose
  down, Unreal's nose up), roll ``degrees(roll)``.
"""

from __future__ import annotations

import asyncio
import collections
import json
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

from freewalk.core.pose import VirtualPose
from freewalk.errors import ConfigError, require
from freewalk.geometry.quaternion import q_to_euler
from freewalk.logsetup import get_logger

log = get_logger(__name__)
OSC_ADDRESS = "/freewalk/pose"
STREAM_SCHEMA = "freewalk.stream/1"


def parse_endpoint(text: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """'HOST:PORT' or 'PORT' -> (host, port); ConfigError when malformed."""
    host, _, port_text = text.rpartition(":")
    try:
        port = int(port_text)
    except ValueError as exc:
        raise ConfigError(f"endpoint '{text}' is not HOST:PORT") from exc
    if not 0 <= port <= 65535:
        raise ConfigError(f"endpoint '{text}': port {port} is not in 0-65535")
    return (host or default_host), port


@dataclass(frozen=True)
class StreamConfig:
    """Where to send; None disables that transport.  queue_size bounds each queue."""

    osc: tuple[str, int] | None = None
    websocket: tuple[str, int] | None = None
    queue_size: int = 8  # poses; older ones are dropped (a VR engine wants the newest)
    max_clients: int = 16  # WebSocket clients at once; one more is refused (1013) and counted

    def __post_init__(self) -> None:
        if self.max_clients < 1 or self.queue_size < 1:
            raise ConfigError(
                f"max_clients ({self.max_clients}) and queue_size ({self.queue_size}) "
                "must be at least 1"
            )


def osc_arguments(pose: VirtualPose) -> list[tuple[Any, str]]:
    """The OSC argument list (value, type tag) of one pose, in schema order."""
    p, q, T = pose.position_m, pose.head_q, pose.T_virtual_world_map
    floats = [
        p[0],
        p[1],
        p[2],
        pose.yaw_rad,
        q[0],
        q[1],
        q[2],
        q[3],
        pose.eye_height_m,
        pose.injected_yaw_rate_rad_s,
        pose.injected_yaw_total_rad,
    ]
    args: list[tuple[Any, str]] = [(int(pose.frame), "i"), (float(pose.t_s), "d")]
    args += [(float(v), "f") for v in floats]
    args += [(int(pose.reset.active), "i"), (int(pose.reset.count), "i")]
    args += [(float(v), "f") for v in T]
    return args


class _OscSender:
    """A daemon thread sending the newest poses over UDP with python-osc."""

    def __init__(self, host: str, port: int, queue_size: int) -> None:
        udp_client = require("pythonosc.udp_client", "stream")
        osc_builder = require("pythonosc.osc_message_builder", "stream")
        self._client = udp_client.SimpleUDPClient(host, port)  # type: ignore[attr-defined]
        self._builder = osc_builder.OscMessageBuilder  # type: ignore[attr-defined]
        self._queue: collections.deque[VirtualPose] = collections.deque(maxlen=queue_size)
        self._cv = threading.Condition()
        self._closed = False
        self.sent = self.dropped = self.errors = 0
        self._thread = threading.Thread(target=self._run, name="freewalk-osc", daemon=True)
        self._thread.start()

    def push(self, pose: VirtualPose) -> None:
        with self._cv:
            if len(self._queue) == self._queue.maxlen:
                self.dropped += 1  # deque drops the oldest on append
            self._queue.append(pose)
            self._cv.notify()

    def _run(self) -> None:
        while True:
            with self._cv:
                while not self._queue and not self._closed:
                    self._cv.wait()
                if not self._queue:
                    return
                pose = self._queue.popleft()
            builder = self._builder(address=OSC_ADDRESS)
            for value, tag in osc_arguments(pose):
                builder.add_arg(value, tag)
            try:
                self._client.send(builder.build())
                self.sent += 1
            except OSError:  # e.g. ICMP port unreachable from an earlier datagram
                self.errors += 1

    def close(self) -> None:
        with self._cv:
            self._closed = True
            self._cv.notify()
        self._thread.join(timeout=2.0)


class _WebSocketServer:
    """A websockets server on its own asyncio loop thread, broadcasting poses as JSON."""

    def __init__(self, host: str, port: int, queue_size: int, max_clients: int = 16) -> None:
        self._server_mod = require("websockets.asyncio.server", "stream")
        self._queue_size = queue_size
        self._max_clients = max_clients
        self.refused = 0
        self._loop = asyncio.new_event_loop()
        self._clients: dict[Any, asyncio.Queue[str]] = {}
        self._stopped: asyncio.Event | None = None
        self.sent = self.dropped = self.connections = self.disconnects = 0
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.port = port
        self._thread = threading.Thread(
            target=self._run, args=(host, port), name="freewalk-websocket", daemon=True
        )
        self._thread.start()
        self._ready.wait(timeout=5.0)
        if self._error is not None:
            raise ConfigError(
                f"cannot listen for WebSocket clients on {host}:{port}: {self._error}"
            )

    def _run(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._serve(host, port))
        except OSError as exc:
            self._error = exc
            self._ready.set()
        finally:
            self._loop.close()

    async def _serve(self, host: str, port: int) -> None:
        self._stopped = asyncio.Event()
        serve = self._server_mod.serve  # type: ignore[attr-defined]
        async with serve(self._handler, host, port) as server:
            self.port = int(server.sockets[0].getsockname()[1])
            self._ready.set()
            await self._stopped.wait()

    async def _handler(self, websocket: Any) -> None:
        if len(self._clients) >= self._max_clients:
            self.refused += 1  # a client too many: "try again later", nothing queued for it
            try:
                await websocket.close(1013, f"at most {self._max_clients} clients")
            except Exception:
                pass
            return
        queue: asyncio.Queue[str] = asyncio.Queue(maxsize=self._queue_size)
        self._clients[websocket] = queue
        self.connections += 1
        try:
            await websocket.send(
                json.dumps(
                    {
                        "schema": STREAM_SCHEMA,
                        "hello": True,
                        "pose_schema": "freewalk.virtual_pose/1",
                    }
                )
            )
            # A reader ends when the client starts closing; the handler then returns and
            # the server completes the close at once.
            closed = asyncio.ensure_future(self._drain(websocket))
            while not closed.done():
                getter = asyncio.ensure_future(queue.get())
                await asyncio.wait({getter, closed}, return_when=asyncio.FIRST_COMPLETED)
                if not getter.done():
                    getter.cancel()
                    break
                await websocket.send(getter.result())
                self.sent += 1
        except Exception:  # any client failure ends only that client
            pass
        finally:
            self._clients.pop(websocket, None)
            self.disconnects += 1

    @staticmethod
    async def _drain(websocket: Any) -> None:
        try:
            async for _ in websocket:
                pass  # clients have nothing to say; ignore what they send
        except Exception:  # a broken connection ends the reader like a clean close
            pass

    def _broadcast(self, text: str) -> None:
        for queue in list(self._clients.values()):
            if queue.full():
                queue.get_nowait()  # drop the oldest
                self.dropped += 1
            queue.put_nowait(text)

    def push(self, pose: VirtualPose) -> None:
        if self._loop.is_closed():
            return
        text = pose.to_json()
        try:
            self._loop.call_soon_threadsafe(self._broadcast, text)
        except RuntimeError:  # the loop stopped between the check and the call
            pass

    @property
    def n_clients(self) -> int:
        return len(self._clients)

    def close(self) -> None:
        if self._stopped is not None and not self._loop.is_closed():
            try:
                self._loop.call_soon_threadsafe(self._stopped.set)
            except RuntimeError:
                pass
        self._thread.join(timeout=3.0)


class PoseStream:
    """A session sink that streams every VirtualPose without ever blocking the loop."""

    stats_key = "stream"  # its counts in summary.json

    def __init__(self, config: StreamConfig) -> None:
        self.config = config
        self._osc = None if config.osc is None else _OscSender(*config.osc, config.queue_size)
        self._ws = (
            None
            if config.websocket is None
            else _WebSocketServer(*config.websocket, config.queue_size, config.max_clients)
        )

    @property
    def websocket_port(self) -> int | None:
        """The bound WebSocket port (useful with port 0)."""
        return None if self._ws is None else self._ws.port

    @property
    def n_websocket_clients(self) -> int:
        return 0 if self._ws is None else self._ws.n_clients

    def on_events(self, events: object) -> None:
        """Sensor events are not streamed."""

    def on_frame(self, pose: VirtualPose) -> None:
        if self._osc is not None:
            self._osc.push(pose)
        if self._ws is not None:
            self._ws.push(pose)

    def stats(self) -> dict[str, int]:
        """Counts: sent, dropped (queue full), errors, client connections, disconnects, refused."""
        out: dict[str, int] = {}
        if self._osc is not None:
            out.update(
                osc_sent=self._osc.sent, osc_dropped=self._osc.dropped, osc_errors=self._osc.errors
            )
        if self._ws is not None:
            out.update(
                websocket_sent=self._ws.sent,
                websocket_dropped=self._ws.dropped,
                websocket_connections=self._ws.connections,
                websocket_disconnects=self._ws.disconnects,
                websocket_refused=self._ws.refused,
            )
        return out

    def close(self) -> None:
        for sender in (self._osc, self._ws):
            if sender is not None:
                sender.close()


def to_unity(pose: VirtualPose) -> dict[str, Any]:
    """The head camera in Unity's frame (left-handed, y up, z forward, metres)."""
    x, y, z = (float(v) for v in pose.position_m)
    w, qx, qy, qz = (float(v) for v in pose.head_q)
    return {
        "position": [-y, z + pose.eye_height_m, x],
        "rotation_xyzw": [qy, -qz, -qx, w],
        "body_yaw_deg": -math.degrees(pose.yaw_rad),
    }


def to_unreal(pose: VirtualPose) -> dict[str, Any]:
    """The head camera in Unreal's frame (left-handed, z up, x forward, centimetres)."""
    x, y, z = (float(v) for v in pose.position_m)
    w, qx, qy, qz = (float(v) for v in pose.head_q)
    roll, pitch, yaw = (float(v) for v in q_to_euler(pose.head_q))
    return {
        "location_cm": [100.0 * x, -100.0 * y, 100.0 * (z + pose.eye_height_m)],
        "quat_xyzw": [-qx, qy, -qz, w],
        "rotator_deg": {
            "pitch": -math.degrees(pitch),
            "yaw": -math.degrees(yaw),
            "roll": math.degrees(roll),
        },
        "body_yaw_deg": -math.degrees(pose.yaw_rad),
    }


class RealtimePacer:
    """A session sink that holds the loop to the wall clock (for a live VR client).

    Frame k is released no earlier than k / rate after the first frame; a loop that
    falls behind is not held at all. A session with this sink never waits for a late
    localisation fix (``AmortisedLocalizer.wait_for_late``): it applies it when done.
    """

    paces_wall_clock = True

    def __init__(self) -> None:
        self._t0: float | None = None
        self._pose_t0 = 0.0

    def on_events(self, events: object) -> None:
        """Not used."""

    def on_frame(self, pose: VirtualPose) -> None:
        now = time.monotonic()
        if self._t0 is None:
            self._t0, self._pose_t0 = now, pose.t_s
            return
        ahead = (pose.t_s - self._pose_t0) - (now - self._t0)
        if ahead > 0:
            time.sleep(ahead)

    def close(self) -> None:
        """Nothing to close."""
