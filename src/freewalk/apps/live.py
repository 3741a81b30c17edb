"""A SensorSource over live devices: the Hokuyo, the MicroStrain IMUs, the InterSense tracker.

The drivers (``freewalk.sensors``, another part) decode their own streams and stamp
each message with the device time mapped onto the host clock.  Each display frame
the session polls them without blocking: ``driver.poll(0.0)`` (serial drivers)
or ``driver.read()`` (the InterSense library, polled), every message stamped up to
the frame time goes to the loop and later ones wait for the next frame.  A device
that fails (``DeviceError``: unplugged, stopped answering) is closed and dropped;
the session notices the silent stream (health.py) and falls back -- no laser:
baseline rotation; no foot IMU: the virtual body stops.

Time: a live run's clock counts from its own start, like a demo's.  The source takes
the host clock at the start (``t0_unix_s``, kept in the run's SessionSpec) and hands
every message to the loop stamped ``t - t0``, so the bag, the trajectories, replay and
stream all see a run that starts at 0 s.  A replay delivers each event at the first
frame at or after its stamp; live, an event that arrives late (a loaded machine, a
slow device) reaches a later frame, so a live run's replay follows the same walk but
is not bit-identical to it (a simulated run's is).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

from freewalk.core.messages import LaserScan
from freewalk.core.pose import VirtualPose
from freewalk.errors import DeviceError
from freewalk.logsetup import get_logger
from freewalk.runtime.session import SensorEvent
from freewalk.runtime.simsource import canonical_imu, canonical_scan

log = get_logger(__name__)


class DeviceSource:
    """Non-blocking polls of live drivers, by stream ("foot", "head", "laser")."""

    def __init__(self, devices: Mapping[str, Any], t0_s: float = 0.0) -> None:
        self.devices = dict(devices)
        self.t0_s = t0_s  # the host clock at the run's start; messages are stamped t - t0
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

    def _rebased(self, msg: Any) -> Any:
        """On the run's clock, and bag-canonical (ns stamps, float32 laser fields), so the
        loop sees exactly what the bag will hold."""
        if self.t0_s != 0.0:
            msg = replace(msg, t_s=msg.t_s - self.t0_s)
        return canonical_scan(msg) if isinstance(msg, LaserScan) else canonical_imu(msg)

    def poll(self, t_s: float) -> Sequence[SensorEvent]:
        for stream, driver in list(self.devices.items()):
            try:
                self._held.extend(
                    (stream, self._rebased(msg)) for msg in self._read(stream, driver)
                )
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
    walking: str = "stride",
) -> dict[str, Any]:
    """A session on live devices (the ports of ``freewalk record``), written like a demo run.

    The run folder holds the same files as the demo's (no truth), so ``freewalk replay``,
    ``stream`` and ``view`` work on it.  Ends after ``minutes`` or when every device is lost.
    """
    import json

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
    from freewalk.logs.runfolder import RunFolder
    from freewalk.runtime.outputs import SessionRun, write_outputs
    from freewalk.runtime.recorder import BagRecorderProcess
    from freewalk.runtime.spec import SessionSpec, build_session
    from freewalk.runtime.stream import RealtimePacer

    folder = RunFolder.at(claim_output_folder(out_dir, force))
    if not (laser or foot_imu):
        raise ConfigError("a live session needs at least --foot-imu (and --laser to steer)")
    line_map = read_map(map_path)
    plan = load_room(room) if room else None
    sources = _open_sources(
        RecordConfig(out=folder.bag, laser=laser, foot_imu=foot_imu, head_imu=head_imu)
    )
    t0_unix_s = time.time()
    spec = SessionSpec(
        room=plan.name if plan else None,
        room_plan=json.loads(room_to_json(plan)) if plan else None,
        controller=controller,
        limits=limits,
        minutes=minutes,
        walking=walking,
        start_pose=start_pose,
        map=RunFolder.MAP,
        devices={"laser": laser, "foot_imu": foot_imu, "head_imu": head_imu},
        t0_unix_s=t0_unix_s,
    )
    stream_of = {"laser": "laser", "foot_imu": "foot", "head_imu": "head"}
    source = DeviceSource({stream_of[s.name]: s.driver for s in sources}, t0_s=t0_unix_s)
    folder.root.mkdir(parents=True, exist_ok=True)
    if force and folder.bag.is_dir():
        import shutil

        shutil.rmtree(folder.bag)  # asked for: the old recording goes
    write_map(folder.map, line_map)
    if plan is not None:
        write_text_atomic(folder.room, room_to_json(plan) + "\n")
    write_text_atomic(folder.spec, spec.to_json())
    sinks: list[Any] = [
        BagRecorderProcess(folder.bag, spec.to_dict(), spec.tf_every),
        *(extra_sinks or []),
        RealtimePacer(),
    ]
    session = build_session(spec, plan, read_map(folder.map), sinks)
    # The frames start on the devices' clock: starting the localiser and the recorder took
    # time since t0 (seconds on a loaded machine), and a first frame at 0 would hold every
    # sample back by that long for the whole session.
    start_s = max(0.0, time.time() - t0_unix_s)
    t0 = time.perf_counter()
    try:
        poses, interrupted = run_until_interrupted(session, source, minutes * 60.0, t0_s=start_s)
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
        summary = write_outputs(folder, run, plan, read_map(folder.map), spec)
    if interrupted:
        raise Interrupted(f"interrupted; wrote the run so far to {folder.root}", last_signal())
    return summary
