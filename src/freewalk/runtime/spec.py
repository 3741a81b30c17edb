"""The session description: what a run was (and what a replay needs to rerun it).

A :class:`SessionSpec` is written with every run (``RUN/session.json`` and the bag's
``/freewalk/session`` record) by ``freewalk demo`` and ``freewalk live``, and read back
by ``replay``, ``stream`` and ``view``; :func:`build_session` makes the very session it
describes.  Older records (an untyped dict) are read with the defaults below for what
they lack; a record that is not an object, or a field of the wrong type, is a
``FormatError`` naming the source.
"""

from __future__ import annotations

import functools
import json
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from freewalk import __version__
from freewalk.errors import FormatError
from freewalk.locomotion.interface import LocomotionConfig, LocomotionInterface
from freewalk.locomotion.smooth import SmoothConfig
from freewalk.logs.runfolder import RunFolder
from freewalk.mapping.linemap import LineMap
from freewalk.mapping.localize import Localizer
from freewalk.redirect.base import Controller, RoomBoundary
from freewalk.redirect.registry import make_controller
from freewalk.runtime.localization import AmortisedLocalizer, LocalizationSchedule
from freewalk.runtime.session import Session, SessionConfig, SessionSink
from freewalk.sim.srl_net import load_srl_policy
from freewalk.world.floorplan import FloorPlan

SESSION_SCHEMA = "freewalk.session/1"


@dataclass(frozen=True)
class SessionSpec:
    """Every setting of one session.

    room / room_plan: the floor plan's name and JSON form (None: no room known, e.g. a
    live run without --room); start_pose: the user's known start [x, y, yaw] in map;
    localize_every_n_scans: 1 = every scan (40 Hz), the default; localize_while_turning:
    "odometry" (the dead reckoning's prior, always), "predict" (the localiser's own
    prediction while turning) or "skip" (no fix while turning); latency_frames:
    a fix is applied this many frames after its scan; walking: "stride" (the continuous
    body, default) or "chv" (the literal Ch. V mechanism); t0_unix_s: the host clock at
    the run's start (live runs; every time in the run counts from it); devices: the
    live ports; map: the map's file name in the run folder.
    """

    controller: str = "potential-field"
    limits: str = "dissertation"
    reset: str = "2:1"
    reset_buffer_m: float = 1.0
    room: str | None = None
    room_plan: dict[str, Any] | None = None
    seed: int | None = None
    minutes: float = 10.0
    display_rate_hz: float = 60.0
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    localize_every_n_scans: int = 1
    localize_while_turning: str = "odometry"
    latency_frames: int = 2  # chosen on training runs (benchmarks/runtime.py)
    localizer: str = "process"
    walking: str = "stride"
    tf_every: int = 3
    walker: str | None = None
    faults: tuple[str, ...] = ()
    map: str = RunFolder.MAP
    devices: dict[str, str | None] | None = None
    t0_unix_s: float | None = None
    schema: str = SESSION_SCHEMA
    freewalk_version: str = field(default=__version__)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["start_pose"] = list(self.start_pose)
        d["faults"] = list(self.faults)
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1) + "\n"

    @classmethod
    def from_dict(cls, d: object, source: str = "session record") -> SessionSpec:
        """A spec from its JSON object; missing fields take the defaults of older runs."""
        if not isinstance(d, dict):
            raise FormatError(f"{source}: a session record must be a JSON object")
        known = {f.name for f in fields(cls)}
        kw: dict[str, Any] = {k: v for k, v in d.items() if k in known}
        if "localize_every_n_scans" not in d:
            kw["localize_every_n_scans"] = 8  # what runs before the typed spec used
        if "walking" not in d:
            kw["walking"] = "chv"  # runs before the continuous body walked the literal way
        if "localizer" not in d:
            kw["localizer"] = "thread"
        if "latency_frames" not in d:
            kw["latency_frames"] = 4  # what runs before the held-out choice used
        if "localize_while_turning" not in d:
            kw["localize_while_turning"] = "predict"
        try:
            if "start_pose" in kw:
                x, y, th = (float(v) for v in kw["start_pose"])
                kw["start_pose"] = (x, y, th)
            kw["faults"] = tuple(str(f) for f in kw.get("faults", ()))
            for name in ("reset_buffer_m", "minutes", "display_rate_hz"):
                if name in kw:
                    kw[name] = float(kw[name])
            for name in ("localize_every_n_scans", "latency_frames", "tf_every"):
                if name in kw:
                    kw[name] = int(kw[name])
            spec = cls(**kw)
        except (TypeError, ValueError) as exc:
            raise FormatError(f"{source}: bad session record ({exc})") from None
        return spec


def room_map(plan: FloorPlan) -> LineMap:
    """The line map of a floor plan, for a session that localises in the plan itself (the
    closed-loop benchmark: the chain measured without a mapping walk): every wall and
    obstacle edge, what the laser sees (``FloorPlan.segments``) -- not the edges of the
    walkable area (``boundary_segments``, what the controllers keep the user inside), which
    the laser does not see: in ``court`` they are the painted court, 3 m inside the walls,
    and a scan of the hall laid onto them is a wrong fix or none."""
    return LineMap(
        segments=plan.segments,
        frame="map",
        provenance={"builder": "floor plan", "room": plan.name},
    )


def session_controller(
    name: str, limits: str, plan: FloorPlan | None, reset: str, reset_buffer_m: float
) -> Controller:
    """A session's controller; ``srl`` loads OpenRDW's networks from $FREEWALK_SRL_MODELS
    (a session's spec names no folder: a replay on another machine finds its own)."""
    policy = functools.partial(load_srl_policy, None) if name == "srl" else None
    return make_controller(
        name, limits, room=plan, reset=reset, reset_buffer_m=reset_buffer_m, srl_policy=policy
    )


def build_session(
    spec: SessionSpec, plan: FloorPlan | None, line_map: LineMap, sinks: list[SessionSink]
) -> Session:
    """The session a spec describes (the demo, the live run and the replay build it alike)."""
    room = None if plan is None else RoomBoundary.from_plan(plan)
    controller = session_controller(
        spec.controller, spec.limits, plan, spec.reset, spec.reset_buffer_m
    )
    schedule = LocalizationSchedule(
        every_n_scans=spec.localize_every_n_scans,
        latency_frames=spec.latency_frames,
        while_turning=spec.localize_while_turning,
        worker=spec.localizer,
    )
    start = spec.start_pose
    localizer = AmortisedLocalizer(Localizer(line_map, T_init=start), schedule)
    config = SessionConfig(display_rate_hz=spec.display_rate_hz, start_pose=start)
    loco = LocomotionInterface(LocomotionConfig(smooth=SmoothConfig(mode=spec.walking)))
    return Session(controller, loco, config=config, localizer=localizer, room=room, sinks=sinks)
