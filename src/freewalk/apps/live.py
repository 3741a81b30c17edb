"""A SensorSource over live devices: the Hokuyo, the MicroStrain IMUs, the InterSense tracker.

The drivers (``freewalk.sensors``, another part) decode their own streams and stamp
each message with the device time mapped onto the host clock.  Each display frame
the session polls them without blocking: ``driver.poll(0.0)`` (serial drivers)
or ``driver.read()`` (the InterSense library, polled), every message stamped up to
the frame time goes to the loop and later ones wait for the next frame.  A device
that fails (``DeviceError``: unplugged, stopped answering) is closed and dropped;
the session notices the silent stream (health.py) and falls back -- no laser:
baseline rotation; no foot IMU: the virtual body stops.  Run it with the session's
frame clock on the host clock (``t0_s = time.time()``) and a ``RealtimePacer`` sink.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from freewalk.core.pose import VirtualPose
from freewalk.errors import DeviceError
from freewalk.logsetup import get_logger
from freewalk.runtime.session import SensorEvent

log = get_logger(__name__)


class DeviceSource:
    """Non-blocking polls of live drivers, by stream ("foot", "head", "laser")."""

    def __init__(self, devices: Mapping[str, Any]) -> None:
        self.devices = dict(devices)
        self._held: list[SensorEvent] = []
        self.lost: dict[str, str] = {}

    @property
    def finished(self) -> bool:
        return not self.devices

    def observe(self, pose: VirtualPose) -> None:
        """Live devices do not react to the pose."""

    def _read(self, stream: str, driver: Any) -> list[Any]:
        if hasattr(driver, "poll"):
            return list(driver.poll(0.0))
        sample = driver.read()
        return [] if sample is None else [sample]

    def poll(self, t_s: float) -> Sequence[SensorEvent]:
        for stream, driver in list(self.devices.items()):
            try:
                self._held.extend((stream, msg) for msg in self._read(stream, driver))
            except DeviceError as exc:
                log.warning("%s device lost: %s", stream, exc)
                self.lost[stream] = str(exc)
                del self.devices[stream]
                try:
                    driver.close()
                except (DeviceError, OSError):
                    pass
        self._held.sort(key=lambda e: e[1].t_s)
        ready = [e for e in self._held if e[1].t_s <= t_s]
        self._held = [e for e in self._held if e[1].t_s > t_s]
        return ready

    def close(self) -> None:
        for driver in self.devices.values():
            driver.close()
        self.devices.clear()


def run_live(
    laser: str | None,
    foot_imu: str | None,
    head_imu: str | None,
    map_path: str,
    start_pose: tuple[float, float, float],
    out_dir: str,
    controller: str = "potential-field",
    limits: str = "dissertation",
    minutes: float = 10.0,
    room: str | None = None,
    extra_sinks: list[Any] | None = None,
    force: bool = False,
) -> dict[str, Any]:
    """A session on live devices (the ports of ``freewalk record``), written like a demo run.

    The run folder holds the same files as the demo's (no truth), so ``freewalk replay``
    and ``freewalk view`` work on it.  Ends after ``minutes`` or when every device is lost.
    """
    import json
    import time

    from freewalk.apps.demo import SESSION_SCHEMA, build_session
    from freewalk.apps.interrupt import (
        Interrupted,
        holding_interrupts,
        last_signal,
        run_until_interrupted,
    )
    from freewalk.apps.record import RecordConfig, _open_sources
    from freewalk.errors import ConfigError
    from freewalk.logs.atomic import claim_output_folder, write_text_atomic
    from freewalk.logs.mapfile import read_map, write_map
    from freewalk.logs.rooms import load_room, room_to_json
    from freewalk.runtime.outputs import SessionRun, write_outputs
    from freewalk.runtime.recorder import BagRecorderProcess
    from freewalk.runtime.stream import RealtimePacer

    out = claim_output_folder(out_dir, force)
    if not (laser or foot_imu):
        raise ConfigError("a live session needs at least --foot-imu (and --laser to steer)")
    line_map = read_map(map_path)
    plan = load_room(room) if room else None
    meta: dict[str, Any] = {
        "schema": SESSION_SCHEMA,
        "room": plan.name if plan else None,
        "room_plan": json.loads(room_to_json(plan)) if plan else None,
        "controller": controller,
        "limits": limits,
        "reset": "2:1",
        "reset_buffer_m": 1.0,
        "minutes": minutes,
        "display_rate_hz": 60.0,
        "start_pose": list(start_pose),
        "localize_every_n_scans": 8,
        "localize_while_turning": "predict",
        "latency_frames": 12,
        "tf_every": 3,
        "faults": [],
        "map": "map.json",
        "devices": {"laser": laser, "foot_imu": foot_imu, "head_imu": head_imu},
    }
    sources = _open_sources(
        RecordConfig(out=out / "session", laser=laser, foot_imu=foot_imu, head_imu=head_imu)
    )
    stream_of = {"laser": "laser", "foot_imu": "foot", "head_imu": "head"}
    source = DeviceSource({stream_of[s.name]: s.driver for s in sources})
    out.mkdir(parents=True, exist_ok=True)
    if force and (out / "session").is_dir():
        import shutil

        shutil.rmtree(out / "session")  # asked for: the old recording goes
    write_map(out / "map.json", line_map)
    write_text_atomic(out / "session.json", json.dumps(meta, indent=1) + "\n")
    sinks: list[Any] = [
        BagRecorderProcess(out / "session", meta),
        *(extra_sinks or []),
        RealtimePacer(),
    ]
    session = build_session(meta, plan, read_map(out / "map.json"), sinks)
    t0 = time.perf_counter()
    try:
        poses, interrupted = run_until_interrupted(
            session, source, minutes * 60.0, t0_s=time.time()
        )
    finally:
        with holding_interrupts():
            session.close()
            source.close()
    run = SessionRun(
        poses,
        session,
        time.perf_counter() - t0,
        extra={"devices_lost": source.lost, "interrupted": interrupted},
    )
    with holding_interrupts():
        summary = write_outputs(out, run, plan, line_map, meta)
    if interrupted:
        raise Interrupted(f"interrupted; wrote the run so far to {out}", last_signal())
    return summary
