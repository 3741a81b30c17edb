"""Sensor stream health: drop and count corrupt samples, notice streams that stop.

Every event the session receives passes :meth:`StreamHealth.accept` first.  A
sample is *corrupt* when a number is not finite or out of the device's range, a
scan has the wrong beam count or impossible ranges, or a time stamp does not
advance; it is dropped and counted (``<stream>_corrupt``, ``<stream>_out_of_order``)
and the stream goes on.  A stream whose last good sample is older than its
timeout is *out*: the outage is counted once (``<stream>_outage``), logged once as a
warning, and its duration summed (``<stream>_outage_s``) until samples come back.

An orientation-only head tracker (the InterSense library gives no rate or acceleration:
NaN there) is accepted when its quaternion is good.

Ranges (a choice, parameters): 20 g and 50 rad/s cover the 3DM-GX3-25 (+-5 g,
+-300 deg/s standard; +-18 g, +-1200 deg/s options) and the InertiaCube2+; a
laser range below -0 or above 1000 m is corrupt (REP 117 keeps +-inf and nan).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.core.messages import ImuSample, LaserScan
from freewalk.logsetup import get_logger

log = get_logger(__name__)
STREAMS = ("foot", "head", "laser")


@dataclass(frozen=True)
class HealthConfig:
    """Timeouts after which a stream counts as out, and the plausible value ranges."""

    foot_timeout_s: float = 0.1  # 20 samples at 200 Hz
    head_timeout_s: float = 0.2  # 20 samples at 100 Hz
    laser_timeout_s: float = 0.25  # 10 scans at 40 Hz
    accel_limit_m_s2: float = 196.0  # 20 g
    gyro_limit_rad_s: float = 50.0
    mag_limit_t: float = 1e-2
    range_limit_m: float = 1000.0


class StreamHealth:
    """Validation and outage tracking for the foot, head and laser streams."""

    def __init__(self, config: HealthConfig | None = None) -> None:
        self.config = config or HealthConfig()
        c = self.config
        self.timeout_s = {
            "foot": c.foot_timeout_s,
            "head": c.head_timeout_s,
            "laser": c.laser_timeout_s,
        }
        self.last_t: dict[str, float] = {}
        self.accepted: dict[str, int] = {}  # good samples per stream
        self.out = {s: False for s in STREAMS}
        self._out_since: dict[str, float] = {}
        self.faults: dict[str, float] = {}
        self._beams: int | None = None

    def _count(self, key: str, amount: float = 1.0) -> None:
        self.faults[key] = self.faults.get(key, 0.0) + amount

    def accept(self, stream: str, msg: LaserScan | ImuSample) -> bool:
        """True for a good sample; a bad one is counted under its stream and dropped."""
        if stream not in self.timeout_s:
            self._count("unknown_stream")
            return False
        t = msg.t_s
        if not math.isfinite(t):
            self._count(f"{stream}_corrupt")
            return False
        ok = self._laser_ok(msg) if isinstance(msg, LaserScan) else self._imu_ok(msg)
        if not ok:
            self._count(f"{stream}_corrupt")
            return False
        last = self.last_t.get(stream)
        if last is not None and t <= last:
            self._count(f"{stream}_out_of_order")
            return False
        self.last_t[stream] = t
        self.accepted[stream] = self.accepted.get(stream, 0) + 1
        return True

    def _imu_ok(self, s: ImuSample) -> bool:
        # Plain floats: numpy is slow on 3-vectors and this runs for every sample.
        c = self.config
        a, g = s.accel_m_s2, s.gyro_rad_s
        if a.shape != (3,) or g.shape != (3,):
            return False
        a_lim, g_lim = c.accel_limit_m_s2, c.gyro_limit_rad_s
        al, gl = a.tolist(), g.tolist()
        if s.quaternion is not None and _all_nan(al) and _all_nan(gl):
            # an orientation-only tracker (the InterSense library): rate and acceleration
            # "not measured"; the quaternion below is what counts
            al = gl = []
        for v in al:
            if not -a_lim <= v <= a_lim:  # also False for nan
                return False
        for v in gl:
            if not -g_lim <= v <= g_lim:
                return False
        if s.mag_t is not None:
            m_lim = c.mag_limit_t
            if s.mag_t.shape != (3,) or not all(-m_lim <= v <= m_lim for v in s.mag_t.tolist()):
                return False
        if s.quaternion is not None:
            if s.quaternion.shape != (4,):
                return False
            n2 = sum(v * v for v in s.quaternion.tolist())
            if not 0.81 < n2 < 1.21:  # |q| within 1 +- 0.1; False for nan
                return False
        return True

    def _laser_ok(self, scan: LaserScan) -> bool:
        r = scan.ranges_m
        if r.ndim != 1 or r.shape[0] < 3:
            return False
        if self._beams is None:
            self._beams = int(r.shape[0])
        if r.shape[0] != self._beams:
            return False
        if np.all(np.isnan(r)):
            return False  # a failed sweep: nothing to steer on
        finite = r[np.isfinite(r)]
        return not (
            finite.size
            and (float(finite.min()) < 0.0 or float(finite.max()) > self.config.range_limit_m)
        )

    def check(self, t_s: float) -> None:
        """Start or end outages at frame time t_s (a stream never seen is out from the start)."""
        for stream in STREAMS:
            last = self.last_t.get(stream, -math.inf)
            late = t_s - last > self.timeout_s[stream]
            if late and not self.out[stream]:
                self.out[stream] = True
                self._out_since[stream] = t_s
                if last > -math.inf:
                    self._count(f"{stream}_outage")
                    log.warning(
                        "%s stream stopped at t=%.2f s; %s", stream, last, _FALLBACK[stream]
                    )
            elif not late and self.out[stream]:
                self.out[stream] = False
                if stream in self._out_since and self.faults.get(f"{stream}_outage"):
                    self._count(f"{stream}_outage_s", t_s - self._out_since[stream])
                    log.warning("%s stream is back at t=%.2f s", stream, t_s)

    def finish(self, t_s: float) -> None:
        """Close the outages still open at the end of the session."""
        for stream in STREAMS:
            if self.out[stream] and self.faults.get(f"{stream}_outage"):
                self._count(f"{stream}_outage_s", t_s - self._out_since[stream])


def _all_nan(values: list[float]) -> bool:
    return all(v != v for v in values)


_FALLBACK = {
    "foot": "the virtual body stops until it is back",
    "head": "the virtual head keeps its last orientation",
    "laser": "redirection falls back to the baseline rotation only",
}
