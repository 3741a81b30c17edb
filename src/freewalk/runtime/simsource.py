"""The closed loop for simulation: a simulated person walks a virtual path in a real room.

Each display frame the person decides what to do from the VIRTUAL pose the system
shows them (the last VirtualPose, :meth:`ClosedLoopSource.observe`) -- exactly the
information a real user has: the walker (``freewalk.sim.walkers``) turns the
bearing to the next virtual waypoint into a commanded speed and turn rate, and
during a reset the person stops and turns in place the way the system asks.
``WalkingPerson.advance`` (``freewalk.sim.gait``) then walks that command in the
room, stepping, and synthesises the foot and head IMU samples of the interval;
``SimulatedLaser`` scans the room from the true pose at 40 Hz.  The session sees
only these synthesized signals, never the truth; the truth (the real body pose at
every frame) is kept here for the report.

Every message is made *bag-canonical* as it is created: time stamps are rounded to
integer nanoseconds and the laser's fields to float32, as a ROS 2 bag stores them
(``freewalk.logs.rosbag_codec``), so a replay of the recording sees the very same
numbers and reproduces the session bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from freewalk.core.messages import ImuSample, LaserScan
from freewalk.core.pose import VirtualPose
from freewalk.core.types import FloatArray
from freewalk.runtime.session import SensorEvent
from freewalk.sim.gait import WalkingPerson
from freewalk.sim.laser import LaserConfig, SimulatedLaser
from freewalk.sim.paths import VirtualPath, random_turns
from freewalk.sim.walkers import HumanWalker, ToolkitWalker, place_path
from freewalk.world.floorplan import FloorPlan


def canonical_time(t_s: float) -> float:
    """t_s as a bag stores it: integer nanoseconds (``rosbag_codec.stamp_ns``/``from_time``)."""
    return round(t_s * 1e9) / 1e9


def _f32(x: float) -> float:
    return float(np.float32(x))


def canonical_scan(scan: LaserScan) -> LaserScan:
    """A LaserScan with the precision of sensor_msgs/LaserScan (float32 fields, ns stamp)."""
    return LaserScan(
        t_s=canonical_time(scan.t_s),
        angle_min_rad=_f32(scan.angle_min_rad),
        angle_increment_rad=_f32(scan.angle_increment_rad),
        ranges_m=np.asarray(scan.ranges_m, dtype=np.float32).astype(np.float64),
        range_min_m=_f32(scan.range_min_m),
        range_max_m=_f32(scan.range_max_m),
        time_increment_s=_f32(scan.time_increment_s),
        scan_time_s=_f32(scan.scan_time_s),
        frame_id=scan.frame_id,
    )


def canonical_imu(sample: ImuSample) -> ImuSample:
    """An ImuSample with a nanosecond stamp (sensor_msgs/Imu keeps float64 values)."""
    t = canonical_time(sample.t_s)
    return sample if t == sample.t_s else replace(sample, t_s=t)


@dataclass(frozen=True)
class ClosedLoopConfig:
    """The simulated user.

    reset_turn_rate_deg_s: how fast the person turns during a reset (the toolkits'
    90 deg/s); path_segment_m / path_turn_deg: the random virtual path (OpenRDW's
    RandomTurn, segments U(2, 8) m and turns U(-180, 180) deg), long enough for
    the whole session.
    """

    foot_rate_hz: float = 200.0
    head_rate_hz: float = 100.0
    reset_turn_rate_deg_s: float = 90.0
    path_segment_m: tuple[float, float] = (2.0, 8.0)
    path_turn_deg: tuple[float, float] = (-180.0, 180.0)
    walker: str = "human"


class ClosedLoopSource:
    """A SensorSource driven by the poses the session shows (see the module docstring)."""

    def __init__(
        self,
        plan: FloorPlan,
        start_pose: Sequence[float],
        duration_s: float,
        seed: int = 0,
        config: ClosedLoopConfig | None = None,
        path: VirtualPath | None = None,
        laser_config: LaserConfig | None = None,
    ) -> None:
        self.config = cfg = config or ClosedLoopConfig()
        self.plan = plan
        self.duration_s = float(duration_s)
        start = np.asarray(start_pose, dtype=float)
        self.person = WalkingPerson(
            seed=seed,
            foot_rate_hz=cfg.foot_rate_hz,
            head_rate_hz=cfg.head_rate_hz,
            start_pose=start,
        )
        self.laser = SimulatedLaser(plan, laser_config, seed=seed + 101)
        self.walker: HumanWalker | ToolkitWalker = (
            HumanWalker() if cfg.walker == "human" else ToolkitWalker()
        )
        speed = getattr(self.walker, "speed_m_s", 1.0)
        if path is None:
            path = random_turns(
                max(50.0, 1.5 * speed * self.duration_s + 50.0),
                segment_m=cfg.path_segment_m,
                turn_deg=cfg.path_turn_deg,
                seed=seed,
                name="random",
            )
        self.path = path
        # The virtual world coincides with the map at the start: place the path there.
        self.waypoints_xy = place_path(path.waypoints_xy, start)
        self.waypoint = 1
        self._virtual = start.copy()
        self._reset: tuple[bool, float] = (False, 0.0)
        self._cmd = (0.0, 0.0)
        self._k_scan = 0
        self._t_s = 0.0
        self._held: list[SensorEvent] = []
        self.truth_t_s: list[float] = []
        self.truth_poses: list[FloatArray] = []
        self._t_pose = math.nan
        self.virtual_distance_m = 0.0

    @property
    def finished(self) -> bool:
        return self.waypoint >= len(self.waypoints_xy)

    def observe(self, pose: VirtualPose) -> None:
        """Decide the next command from the pose the system shows."""
        self._virtual = pose.T_virtual_world_base
        self._reset = (pose.reset.active, pose.reset.remaining_rad)
        dt = pose.t_s - self._t_pose if pose.t_s > self._t_pose else 1.0 / 60.0
        self._t_pose = pose.t_s
        if pose.reset.active:
            # Reset: stop and turn in place the way the system asks.
            w = math.radians(self.config.reset_turn_rate_deg_s)
            self._cmd = (0.0, math.copysign(w, pose.reset.remaining_rad))
            return
        if self.finished:
            self._cmd = (0.0, 0.0)
            return
        wp = self.waypoints_xy[self.waypoint]
        if self.walker.reached(self._virtual, wp):
            self.waypoint += 1
            if self.finished:
                self._cmd = (0.0, 0.0)
                return
            wp = self.waypoints_xy[self.waypoint]
        self._cmd = self.walker.command(self._virtual, wp, dt)

    def _advance_to(self, t_s: float, out: list[SensorEvent]) -> None:
        step = self.person.advance(max(0.0, t_s - self.person.t_s), *self._cmd)
        out.extend(("foot", canonical_imu(s)) for s in step.foot)
        out.extend(("head", canonical_imu(s)) for s in step.head)

    def poll(self, t_s: float) -> Sequence[SensorEvent]:
        """Walk the current command up to t_s; every event stamped <= t_s, in time order."""
        events: list[SensorEvent] = list(self._held)
        period = self.laser.config.scan_period_s
        # Scans at k * period from the true pose at that instant.
        while self._k_scan * period <= t_s + 1e-9:
            t_scan = self._k_scan * period
            self._advance_to(t_scan, events)
            scan = self.laser.scan(t_scan, self.person.T_map_base)
            events.append(("laser", canonical_scan(scan)))
            self._k_scan += 1
        self._advance_to(t_s, events)
        events.sort(key=lambda e: e[1].t_s)
        ready = [e for e in events if e[1].t_s <= t_s]
        self._held = [e for e in events if e[1].t_s > t_s]
        self.truth_t_s.append(t_s)
        self.truth_poses.append(self.person.T_map_base)
        return ready

    def truth(self) -> tuple[FloatArray, FloatArray]:
        """(t_s (N,), true T_map_base (N, 3)) at every frame."""
        return np.array(self.truth_t_s), np.array(self.truth_poses).reshape(-1, 3)
