"""The pose stream, with real clients on loopback: a python-osc server, a websockets client."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import ThreadingOSCUDPServer
from websockets.sync.client import connect

from freewalk.core.pose import pose_from_dict, pose_from_json
from freewalk.errors import ConfigError
from freewalk.geometry.quaternion import q_from_euler, q_rotate
from freewalk.runtime.stream import (
    OSC_ADDRESS,
    PoseStream,
    StreamConfig,
    parse_endpoint,
    to_unity,
    to_unreal,
)
from tests.runtime.helpers import make_pose


def _wait(cond: object, timeout_s: float = 5.0) -> None:
    t_end = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < t_end:  # type: ignore[operator]
        time.sleep(0.01)


def test_pose_json_round_trip() -> None:
    pose = make_pose(7)
    again = pose_from_json(pose.to_json())
    assert again == pose
    assert again.to_dict()["frame_id"] == "virtual_world"


@pytest.mark.parametrize("bad", [{}, {"schema": "x"}, {"schema": "freewalk.virtual_pose/1"}])
def test_pose_json_rejects_bad_objects(bad: dict[str, object]) -> None:
    from freewalk.errors import FormatError

    with pytest.raises(FormatError):
        pose_from_dict(bad, "packet 3")


def test_parse_endpoint() -> None:
    assert parse_endpoint("9000") == ("127.0.0.1", 9000)
    assert parse_endpoint("0.0.0.0:80") == ("0.0.0.0", 80)
    for bad in ("host:x", "1:99999"):
        with pytest.raises(ConfigError):
            parse_endpoint(bad)


def test_osc_reaches_a_real_server() -> None:
    received: list[tuple[object, ...]] = []
    dispatcher = Dispatcher()
    dispatcher.map(OSC_ADDRESS, lambda _addr, *args: received.append(args))
    server = ThreadingOSCUDPServer(("127.0.0.1", 0), dispatcher)
    port = server.server_address[1]
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    stream = PoseStream(StreamConfig(osc=("127.0.0.1", port)))
    try:
        for k in range(5):
            stream.on_frame(make_pose(k))
            time.sleep(0.01)
        _wait(lambda: len(received) >= 5)
    finally:
        stream.close()
        server.shutdown()
    assert len(received) == 5
    args = received[-1]
    assert len(args) == 18
    assert args[0] == 4 and args[1] == pytest.approx(4 / 60.0, abs=1e-12)  # double t_s
    assert args[2] == pytest.approx(5.0)  # x
    assert stream.stats()["osc_sent"] == 5


def test_osc_without_a_listener_never_blocks() -> None:
    stream = PoseStream(StreamConfig(osc=("127.0.0.1", 9), queue_size=4))
    t0 = time.perf_counter()
    for k in range(2000):
        stream.on_frame(make_pose(k))
    elapsed = time.perf_counter() - t0
    stream.close()
    stats = stream.stats()
    assert stats["osc_sent"] + stats["osc_dropped"] + stats["osc_errors"] <= 2000
    assert elapsed < 5.0  # a guard against hanging, not a timing assertion


def test_websocket_client_receives_and_disconnects() -> None:
    stream = PoseStream(StreamConfig(websocket=("127.0.0.1", 0), queue_size=4))
    port = stream.websocket_port
    try:
        with connect(f"ws://127.0.0.1:{port}", open_timeout=5) as ws:
            hello = json.loads(ws.recv(timeout=5))
            assert hello["hello"] is True
            _wait(lambda: stream.n_websocket_clients == 1)
            stream.on_frame(make_pose(1))
            msg = pose_from_json(str(ws.recv(timeout=5)))
            assert msg.frame == 1
        # The client is gone: the loop goes on without it, drops nothing it cannot send.
        _wait(lambda: stream.n_websocket_clients == 0)
        for k in range(100):
            stream.on_frame(make_pose(k))
        # A client that connects and never reads: its queue stays bounded, drops are counted.
        with connect(f"ws://127.0.0.1:{port}", open_timeout=5) as ws2:
            ws2.recv(timeout=5)
            _wait(lambda: stream.n_websocket_clients == 1)
            for k in range(200):
                stream.on_frame(make_pose(k))
            _wait(lambda: stream.stats()["websocket_sent"] > 1)
            last = None
            for _ in range(300):
                try:
                    last = pose_from_json(str(ws2.recv(timeout=0.5)))
                except TimeoutError:
                    break
            assert last is not None and last.frame == 199  # the newest arrives
    finally:
        stream.close()
    stats = stream.stats()
    assert stats["websocket_connections"] == 2
    assert stats["websocket_disconnects"] >= 1


def test_engine_conversions_map_forward_and_up() -> None:
    pose = make_pose(0, yaw_rad=0.0)
    yaw = 0.7
    object.__setattr__(pose, "head_q", q_from_euler(0.0, 0.0, yaw))
    object.__setattr__(pose, "yaw_rad", yaw)
    fwd_ros = q_rotate(pose.head_q, [1.0, 0.0, 0.0])  # (cos, sin, 0) in ENU
    unity = to_unity(pose)
    # Unity: rotate (0, 0, 1) by the left-handed quaternion -> (-y, z, x) of the ROS forward.
    x, y, z, w = unity["rotation_xyzw"]
    q_u = np.array([w, x, y, z])
    # The Unity quaternion's rotation matrix, read in the mirrored frame M: R_u = M R M.
    m = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    expected = m @ fwd_ros
    # Unity (left-handed) applies the same matrix formula to its own components.
    got = q_rotate(q_u, [0.0, 0.0, 1.0])
    assert np.allclose(got, expected, atol=1e-9)
    assert unity["body_yaw_deg"] == pytest.approx(-np.degrees(yaw))
    unreal = to_unreal(pose)
    assert unreal["location_cm"][1] == pytest.approx(-100.0 * pose.position_m[1])
    assert unreal["rotator_deg"]["yaw"] == pytest.approx(-np.degrees(yaw))


def test_clients_beyond_the_limit_are_refused_and_counted() -> None:
    from contextlib import ExitStack

    from websockets.exceptions import ConnectionClosed

    stream = PoseStream(StreamConfig(websocket=("127.0.0.1", 0), max_clients=2))
    url = f"ws://127.0.0.1:{stream.websocket_port}"
    try:
        with ExitStack() as stack:
            clients = [stack.enter_context(connect(url, open_timeout=5)) for _ in range(2)]
            for c in clients:
                assert json.loads(c.recv(timeout=5))["hello"] is True
            extra = stack.enter_context(connect(url, open_timeout=5))
            with pytest.raises(ConnectionClosed) as closed:
                extra.recv(timeout=5)
            assert closed.value.rcvd is not None and closed.value.rcvd.code == 1013
            _wait(lambda: stream.stats()["websocket_refused"] == 1)
            stream.on_frame(make_pose(1))
            for c in clients:  # the two served still get every pose
                assert json.loads(c.recv(timeout=5))["frame"] == 1
    finally:
        stream.close()
    stats = stream.stats()
    assert stats["websocket_connections"] == 2 and stats["websocket_refused"] == 1


def test_max_clients_must_be_positive() -> None:
    with pytest.raises(ConfigError):
        StreamConfig(max_clients=0)
