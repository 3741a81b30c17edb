"""Faults: streams that stop, corrupt samples, a client that leaves, a killed process."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from freewalk.core.pose import VirtualPose
from freewalk.errors import ConfigError
from freewalk.logs.rooms import load_room
from freewalk.redirect.registry import make_controller
from freewalk.runtime.faults import Fault, FaultInjectingSource, parse_fault
from freewalk.runtime.session import Session, SessionConfig
from freewalk.runtime.simsource import ClosedLoopSource

PLAN = load_room("square-10")
START = (5.0, 5.0, 0.0)


def _run(
    faults: list[Fault], seconds: float = 8.0, sinks: list | None = None
) -> tuple[Session, list[VirtualPose], FaultInjectingSource]:
    session = Session(
        make_controller("potential-field"),
        config=SessionConfig(start_pose=START),
        sinks=sinks or [],
    )
    source = FaultInjectingSource(ClosedLoopSource(PLAN, START, seconds, seed=5), faults, seed=5)
    poses = session.run(source, seconds)
    session.close()
    return session, poses, source


def test_laser_unplugged_for_5_s_falls_back_to_the_baseline() -> None:
    session, poses, _ = _run([Fault("laser-unplug", 1.5, 5.0)], seconds=9.0)
    faults = session.faults
    assert faults["laser_outage"] == 1
    assert faults["laser_outage_s"] == pytest.approx(5.0, abs=0.35)
    during = [p for p in poses if 2.0 <= p.t_s <= 6.3]
    assert during and not any(p.steering_ok for p in during)
    baseline = math.radians(1.0)
    assert all(
        abs(abs(p.injected_yaw_rate_rad_s) - baseline) < 1e-12 for p in during if not p.reset.active
    )
    after = [p for p in poses if p.t_s > 7.0]
    assert all(p.steering_ok for p in after)  # it came back


def test_foot_imu_dropout_stops_the_virtual_body() -> None:
    session, poses, _ = _run([Fault("foot-dropout", 2.0, 2.0)])
    assert session.faults["foot_outage"] == 1
    stopped = [p for p in poses if 2.2 <= p.t_s <= 3.9]
    assert stopped and not any(p.walking_enabled for p in stopped)
    xy = np.array([p.position_m[:2] for p in stopped])
    assert np.ptp(xy, axis=0).max() < 1e-9  # still (up to round-off)
    later = np.array([p.position_m[:2] for p in poses if p.t_s > 4.5])
    assert np.ptp(later, axis=0).max() > 0.3  # walking again


def test_head_imu_dropout_is_counted() -> None:
    session, poses, _ = _run([Fault("head-dropout", 2.0, 1.0)], seconds=5.0)
    assert session.faults["head_outage"] == 1
    assert len(poses) == 5 * 60 + 1


@pytest.mark.parametrize("kind", ["corrupt-foot", "corrupt-head", "corrupt-laser"])
def test_corrupt_samples_are_dropped_and_counted(kind: str) -> None:
    session, poses, source = _run([Fault(kind, 1.0, 3.0, rate=0.2)], seconds=5.0)
    stream = kind.split("-")[1]
    injected = source.injected[kind]
    assert injected > 0
    assert session.faults[f"{stream}_corrupt"] == injected
    assert all(np.all(np.isfinite(p.position_m)) for p in poses)


def test_fault_specs_parse_and_reject() -> None:
    f = parse_fault("laser-unplug@60+5")
    assert (f.kind, f.start_s, f.duration_s, f.rate) == ("laser-unplug", 60.0, 5.0, 1.0)
    assert parse_fault(f.to_text()) == f
    assert parse_fault("corrupt-foot@1+2:0.5").rate == 0.5
    for bad in ("laser@1+2", "laser-unplug@x", "corrupt-foot@1+2:3"):
        with pytest.raises(ConfigError):
            parse_fault(bad)


def test_a_client_that_disconnects_does_not_stop_the_session() -> None:
    from websockets.sync.client import connect

    from freewalk.runtime.stream import PoseStream, StreamConfig

    stream = PoseStream(StreamConfig(websocket=("127.0.0.1", 0)))
    # max_queue=None: the client buffers what it does not read, so its close is prompt.
    client = connect(
        f"ws://127.0.0.1:{stream.websocket_port}", open_timeout=5, max_queue=None
    ).__enter__()
    client.recv(timeout=5)

    class _Leaver:
        """Closes the client a second into the session."""

        def on_events(self, events: object) -> None:
            pass

        def on_frame(self, pose: VirtualPose) -> None:
            if pose.frame == 60:
                client.close()

        def close(self) -> None:
            pass

    _, poses, _ = _run([], seconds=3.0, sinks=[stream, _Leaver()])
    assert len(poses) == 3 * 60 + 1
    deadline = time.monotonic() + 5.0
    while stream.stats()["websocket_disconnects"] < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    stats = stream.stats()
    assert stats["websocket_connections"] == 1 and stats["websocket_disconnects"] == 1
