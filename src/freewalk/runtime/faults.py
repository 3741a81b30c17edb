"""Fault injection: a source wrapper that unplugs streams and corrupts samples on a schedule.

Faults, each active from ``start_s`` for ``duration_s``:

- ``laser-unplug``, ``foot-dropout``, ``head-dropout``: the stream's events are
  swallowed (a cable pulled out, a radio link lost);
- ``corrupt-laser``, ``corrupt-foot``, ``corrupt-head``: a share ``rate`` of the
  stream's events (seeded) has its values replaced, alternately, by NaN and by
  an out-of-range number (1e6), as a garbled packet would.

The text form (CLI ``--fault``) is ``KIND@START+DURATION[:RATE]`` in seconds, e.g.
``laser-unplug@60+5`` or ``corrupt-foot@10+30:0.02``.  The faults happen before
anything is recorded, so a replay sees the same damaged streams.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from freewalk.core.messages import ImuSample, LaserScan
from freewalk.core.pose import VirtualPose
from freewalk.errors import ConfigError
from freewalk.runtime.session import SensorEvent, SensorSource

KINDS = (
    "laser-unplug",
    "foot-dropout",
    "head-dropout",
    "corrupt-laser",
    "corrupt-foot",
    "corrupt-head",
)
_STREAM = {
    "laser-unplug": "laser",
    "foot-dropout": "foot",
    "head-dropout": "head",
    "corrupt-laser": "laser",
    "corrupt-foot": "foot",
    "corrupt-head": "head",
}
_SPEC = re.compile(r"^([a-z-]+)@([0-9.]+)\+([0-9.]+)(?::([0-9.]+))?$")


@dataclass(frozen=True)
class Fault:
    """One fault: kind (KINDS), the window [start_s, start_s + duration_s), corruption rate."""

    kind: str
    start_s: float
    duration_s: float
    rate: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"unknown fault '{self.kind}'; choose one of {', '.join(KINDS)}")
        if self.duration_s < 0 or self.start_s < 0 or not 0.0 <= self.rate <= 1.0:
            raise ConfigError(
                f"fault {self.kind}: start and duration must be >= 0 s and the rate in [0, 1]"
            )

    @property
    def stream(self) -> str:
        return _STREAM[self.kind]

    def active(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.start_s + self.duration_s

    def to_text(self) -> str:
        rate = "" if self.rate == 1.0 else f":{self.rate:g}"
        return f"{self.kind}@{self.start_s:g}+{self.duration_s:g}{rate}"


def parse_fault(text: str) -> Fault:
    """'KIND@START+DURATION[:RATE]' -> Fault; ConfigError naming the problem."""
    m = _SPEC.match(text.strip())
    if m is None:
        raise ConfigError(
            f"fault '{text}' is not KIND@START+DURATION[:RATE] "
            f"(e.g. laser-unplug@60+5); kinds: {', '.join(KINDS)}"
        )
    kind, start, duration, rate = m.groups()
    try:
        return Fault(kind, float(start), float(duration), 1.0 if rate is None else float(rate))
    except ValueError as exc:
        raise ConfigError(f"fault '{text}': {exc}") from exc


def _corrupt(msg: LaserScan | ImuSample, nan: bool) -> LaserScan | ImuSample:
    bad = np.nan if nan else 1e6
    if isinstance(msg, LaserScan):
        return replace(msg, ranges_m=np.full_like(msg.ranges_m, bad))
    # (the orientation too: NaN rate and acceleration alone is an orientation-only tracker)
    q = None if msg.quaternion is None else np.full(4, bad)
    return replace(msg, accel_m_s2=np.full(3, bad), gyro_rad_s=np.full(3, bad), quaternion=q)


class FaultInjectingSource:
    """Wraps a SensorSource; events of a faulty stream are dropped or corrupted."""

    def __init__(self, source: SensorSource, faults: Sequence[Fault], seed: int = 0) -> None:
        self.source = source
        self.faults = list(faults)
        self._rng = np.random.default_rng(seed + 7)
        self._flip = False
        self.injected: dict[str, int] = {}

    @property
    def finished(self) -> bool:
        return self.source.finished

    def observe(self, pose: VirtualPose) -> None:
        self.source.observe(pose)

    def poll(self, t_s: float) -> Sequence[SensorEvent]:
        out: list[SensorEvent] = []
        for stream, msg in self.source.poll(t_s):
            event: SensorEvent | None = (stream, msg)
            for fault in self.faults:
                if event is None or fault.stream != stream or not fault.active(msg.t_s):
                    continue
                if fault.kind.startswith("corrupt"):
                    if self._rng.random() < fault.rate:
                        self._flip = not self._flip
                        event = (stream, _corrupt(msg, self._flip))
                        self.injected[fault.kind] = self.injected.get(fault.kind, 0) + 1
                else:
                    event = None
                    self.injected[fault.kind] = self.injected.get(fault.kind, 0) + 1
            if event is not None:
                out.append(event)
        return out
