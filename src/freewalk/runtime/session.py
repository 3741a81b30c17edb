"""The integrated per-frame loop (dissertation Ch. VI-C): sensors in, a VirtualPose per frame out.

Each display frame (60 Hz by default) the session

1. takes the sensor events that arrived since the last frame (foot IMU, head IMU,
   laser), drops and counts corrupt ones and notices streams that stopped
   (:mod:`freewalk.runtime.health`);
2. feeds the IMU samples to the locomotion interface (Ch. V) and reads the body's
   pose in ``odom`` and the head's angles relative to the body;
3. folds in the localisation fixes due at this frame (``map -> odom``,
   :mod:`freewalk.runtime.localization`) and offers the new scan for the next one;
4. asks the redirection controller (Ch. VI) for the injected rotation -- relative
   controllers read the scan, absolute ones the pose in the map -- or carries out
   a reset; the world rotation turns ``T_virtual_world_odom`` about the user
   (``freewalk.redirect.base.rotate_world_about_user``: the virtual heading
   decreases by rate x dt, so the user turns the other way to keep their path);
5. emits the VirtualPose: ``T_virtual_world_base = T_virtual_world_odom * T_odom_base``.

Frames (REP 105): ``virtual_world -> map -> odom -> base_link``.  ``odom`` is the
foot's dead reckoning, equal to ``map`` at the start (the user starts at the
known pose ``start_pose``); ``T_virtual_world_map`` starts at the identity, so the
real and the virtual path start together (Fig. 73-78).

What the controller sees is the user's REAL motion, never the stepwise body yaw D of
Ch. V (which the head's discrepancy correction moves by up to a step's turn in one
sample, by design): the yaw rate is the head's (continuous; derived from its
orientation, so orientation-only trackers work), the speed that of the real dead
reckoning's continuous track (``locomotion.smooth``), the heading the real heading in
the map.  Every frame the loop clamps the world rotation to what the active limits
allow for that frame's motion (``frames_clamped``; ``limit_violations`` re-checks the
result and must stay 0), and a reset turns the world by exactly the real turn the head
measured times the reset's ratio.  A laser beam with no return (NaN from a real
UTM-30LX, +inf from the simulator) is "far" (+inf) for every consumer.

Fallbacks: no laser -- the baseline rotation only (the controller's 1 deg/s, in the
last steering direction), and resets from the dead-reckoned pose when the room
boundary is known; no foot IMU -- the virtual body stops (no translation).
Outputs are sinks (``on_frame``/``on_events``/``close``); the loop never branches on
which are plugged in (NullSink stands in).  Deterministic: frame times are integer
nanoseconds, every input is used in a fixed order, and no result depends on timing.
"""

from __future__ import annotations

import gc
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from freewalk.core.messages import ImuSample, LaserScan
from freewalk.core.pose import ResetState, VirtualPose
from freewalk.core.types import FloatArray
from freewalk.geometry import scalar
from freewalk.geometry.angles import wrap_angle
from freewalk.geometry.quaternion import q_from_euler
from freewalk.locomotion.interface import LocomotionFrame, LocomotionInterface
from freewalk.redirect.base import (
    Controller,
    Observation,
    ResetRequest,
    RoomBoundary,
    Steering,
    UserMotion,
)
from freewalk.redirect.limits import Limits
from freewalk.redirect.resets import ResetExecution
from freewalk.runtime.health import HealthConfig, StreamHealth
from freewalk.runtime.localization import AmortisedLocalizer

SensorEvent = tuple[str, LaserScan | ImuSample]  # (stream: "foot" | "head" | "laser", message)
_RANK = {"foot": 0, "head": 1, "laser": 2}


class SensorSource(Protocol):
    """Time-ordered sensor events from a simulation, a recording or live devices."""

    def poll(self, t_s: float) -> Sequence[SensorEvent]:
        """Every event stamped <= t_s not returned before."""
        ...

    def observe(self, pose: VirtualPose) -> None:
        """The pose the system shows (a closed-loop simulation steers by it; others ignore)."""
        ...

    @property
    def finished(self) -> bool: ...


if sys.platform == "linux":
    from resource import RUSAGE_THREAD, getrusage

    def _switches() -> tuple[int, int]:
        """This thread's (voluntary, involuntary) context switches so far."""
        r = getrusage(RUSAGE_THREAD)
        return (r.ru_nvcsw, r.ru_nivcsw)

else:

    def _switches() -> tuple[int, int]:
        """Not counted per thread on this system."""
        return (0, 0)


class SessionSink(Protocol):
    """An output: a recorder, a pose stream, a viewer feed."""

    def on_events(self, events: Sequence[SensorEvent]) -> None: ...

    def on_frame(self, pose: VirtualPose) -> None: ...

    def close(self) -> None: ...


class NullSink:
    """The do-nothing output (kiss-icp's null visualiser)."""

    def on_events(self, events: Sequence[SensorEvent]) -> None:
        """Ignore."""

    def on_frame(self, pose: VirtualPose) -> None:
        """Ignore."""

    def close(self) -> None:
        """Nothing to close."""


@dataclass(frozen=True)
class SessionConfig:
    """The loop's parameters.

    display_rate_hz: the frame rate (60 Hz, the dissertation's Panda3D default);
    start_pose: the user's known start pose in ``map`` [x, y, yaw] (Ch. VI-C: both
    paths start at the origin); eye_height_m: camera height above the virtual feet;
    reset_timeout_s: give up a reset the user does not make (counted as a fault);
    scan_safety_reset: controllers that do not read the scan still get the scan's reset
    trigger (a wall ahead within the reset buffer), counted as ``safety_reset_from_scan``;
    localize_turn_rate_deg_s / localize_settle_s: until the head gyro's yaw rate has stayed
    below the threshold for the settle time, a scan is localised from the localiser's own
    constant-velocity prediction rather than from the dead reckoning -- while the user
    turns, the foot's body yaw (eq. 5.3-5.4, updated step by step) lags the true heading
    by up to a step's turn, and a prior that far off makes the map match fail (a choice);
    split_cpus: at wall-clock pace, keep the frame loop on one CPU and the localisation
    process on the others (``Session._split_cpus``).
    """

    display_rate_hz: float = 60.0
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    eye_height_m: float = 1.7
    reset_timeout_s: float = 20.0
    scan_safety_reset: bool = True
    localize_turn_rate_deg_s: float = 20.0
    localize_settle_s: float = 0.6
    health: HealthConfig = field(default_factory=HealthConfig)
    split_cpus: bool = True


Pose = tuple[float, float, float]


def _pose(T: FloatArray) -> Pose:
    return (float(T[0]), float(T[1]), float(T[2]))


def compose(a: Pose, b: Pose) -> Pose:
    """T_a_c = T_a_b * T_b_c (``freewalk.geometry.scalar.se2_compose``, the plain-float twin
    of ``geometry.se2``: eq. 3.10-3.11 on the few poses of a frame)."""
    return scalar.se2_compose(a, b)


def inverse(a: Pose) -> Pose:
    """T_b_a (``geometry.scalar.se2_inverse``)."""
    return scalar.se2_inverse(a)


def rotate_world(T_vw_odom: Pose, T_odom_base: Pose, dyaw_rad: float) -> Pose:
    """``freewalk.redirect.base.rotate_world_about_user`` on plain floats: the world turns
    CCW by dyaw about the user; their virtual position stays, their virtual heading
    decreases by dyaw."""
    x, y, th = compose(T_vw_odom, T_odom_base)
    return compose((x, y, th - dyaw_rad), inverse(T_odom_base))


def _between(a: Pose, b: Pose, t_a: float, t_b: float, t: float) -> Pose:
    """The pose at time t between a (at t_a) and b (at t_b), linearly (a frame apart)."""
    k = 0.0 if t_b <= t_a else min(1.0, max(0.0, (t - t_a) / (t_b - t_a)))
    return (
        a[0] + k * (b[0] - a[0]),
        a[1] + k * (b[1] - a[1]),
        a[2] + k * math.remainder(b[2] - a[2], 2.0 * math.pi),
    )


def far_no_returns(scan: LaserScan) -> LaserScan:
    """The scan with every beam without a return as +inf ("far").  A real UTM-30LX reports
    no return as an error code, which the SCIP decoder gives as NaN; the simulator gives
    +inf.  Both mean open space to the potential field, the resets and the localiser."""
    r = scan.ranges_m
    nan = np.isnan(r)
    if not nan.any():
        return scan
    return replace(scan, ranges_m=np.where(nan, np.inf, r))


def frame_time_ns(frame: int, rate_hz: float, t0_ns: int = 0) -> int:
    """The stamp of display frame k in integer nanoseconds (exact, no drift)."""
    return t0_ns + round(frame * 1e9 / rate_hz)


def head_quaternion(yaw_rad: float, roll_rad: float, pitch_rad: float) -> FloatArray:
    """The head in virtual_world from its heading and the roll and pitch (Z-Y-X, REP 103)."""
    return q_from_euler(roll_rad, pitch_rad, yaw_rad)


def allowed_rate_rad_s(limits: Limits, motion: UserMotion) -> float:
    """The largest world rotation rate the limits allow for this motion (rad/s): the
    baseline, the walking term and the turning term (with the user's turn), whichever is
    largest -- eq. 6.4-6.5 and the presets' caps.  Every controller draws from these."""
    walk = limits.walking_rate_rad_s(motion.linear_speed_m_s)
    turn = limits.turning_rate_rad_s(motion.angular_speed_rad_s, motion.angular_speed_rad_s)
    return max(limits.baseline_rad_s, walk, turn)


@dataclass
class FrameTrace:
    """Per-frame signals the summary's figures are computed from (one entry per frame)."""

    t_s: list[float] = field(default_factory=list)
    world_rad: list[float] = field(default_factory=list)  # world rotation injected this frame
    allowed_rad: list[float] = field(default_factory=list)  # what the limits allowed for it
    speed_m_s: list[float] = field(default_factory=list)  # the controller's speed input
    yaw_rate_rad_s: list[float] = field(default_factory=list)  # its yaw-rate input (head)
    camera_yaw_rad: list[float] = field(default_factory=list)  # virtual head yaw, unwrapped
    virtual_step_m: list[float] = field(default_factory=list)  # virtual body move this frame
    resetting: list[bool] = field(default_factory=list)  # the rotation was a reset's


class Session:
    """The per-frame loop: ``step(t_s, events)`` once per display frame, or ``run(source)``."""

    def __init__(
        self,
        controller: Controller,
        locomotion: LocomotionInterface | None = None,
        config: SessionConfig | None = None,
        localizer: AmortisedLocalizer | None = None,
        room: RoomBoundary | None = None,
        sinks: Sequence[SessionSink] = (),
    ) -> None:
        self.config = config or SessionConfig()
        self.controller = controller
        self.locomotion = locomotion or LocomotionInterface()
        self.localizer = localizer
        self.room = room  # the boundary for resets from the pose while the laser is out
        self.sinks: list[SessionSink] = list(sinks) or [NullSink()]
        # held to the wall clock (a live client): the loop never waits for a late fix, and it
        # keeps a CPU of its own (``_split_cpus``)
        self.paced = any(getattr(k, "paces_wall_clock", False) for k in sinks)
        if localizer is not None and self.paced:
            localizer.wait_for_late = False
        self.health = StreamHealth(self.config.health)
        self._resetter = controller.resetter
        self.limits: Limits = controller.limits
        start = tuple(float(v) for v in self.config.start_pose)
        self.T_odom_start: Pose = (start[0], start[1], start[2])  # odom = map at the start
        self.T_odom_start_real: Pose = self.T_odom_start
        self.T_map_odom: Pose = (0.0, 0.0, 0.0)
        self.T_vw_odom: Pose = (0.0, 0.0, 0.0)  # the virtual world = map at the start
        self.T_odom_base: Pose = self.T_odom_start  # the virtual body (Ch. V: yaw D)
        self.T_odom_real: Pose = self.T_odom_start  # the real dead reckoning (head heading)
        self.frame = 0
        self.t_s = math.nan
        self.t_prev_s = math.nan
        self._scan: LaserScan | None = None
        self._new_scan: LaserScan | None = None
        self._turning_until_s = -math.inf
        self._turn_rate = math.radians(self.config.localize_turn_rate_deg_s)
        self._execution: ResetExecution | None = None
        self._reset_started_s = 0.0
        self._gain = 1.0
        self._last_sign = 1.0
        self._heading_prev = math.nan
        self._reset_frame = False  # this frame's world rotation is a reset's
        self._camera_prev = math.nan
        self._camera_unwrapped = 0.0
        self.counts: dict[str, float] = {
            "resets": 0,
            "frames": 0,
            "frames_clamped": 0,
            "limit_violations": 0,
        }
        self.injected_total_rad = 0.0  # signed world rotation, steering + resets
        self.injected_abs_rad = 0.0  # |steering| only (summary's injected_rotation_deg)
        self.reset_abs_rad = 0.0
        self.reset_kinds: dict[str, int] = {}
        self.frame_s: list[float] = []  # wall time of each frame's work
        self.frame_cpu_s: list[float] = []  # this thread's CPU time of it (no preemption)
        # the thread's context switches during each frame's work: involuntary ones (the
        # scheduler gave the core away: the machine's load) and voluntary ones (it waited:
        # for a lock, the interpreter lock or I/O), so a slow frame says why it was slow
        self.frame_preempted: list[int] = []
        self.frame_blocked: list[int] = []
        self.frame_waited_fix: list[bool] = []  # waited for a late fix (unpaced runs only)
        self.cpu_split: dict[str, object] | None = None  # the CPUs of the loop / localiser
        self.trace = FrameTrace()

    # ---- one frame ---------------------------------------------------------------------------

    def step(self, t_s: float, events: Sequence[SensorEvent]) -> VirtualPose:
        """Process one display frame at t_s with the events that arrived for it."""
        t0, c0, sw0 = time.perf_counter(), time.thread_time(), _switches()
        dt = 1.0 / self.config.display_rate_hz if math.isnan(self.t_s) else t_s - self.t_s
        self.t_prev_s = t_s - dt
        self.t_s = t_s
        foot_was_out = self.health.out["foot"] and self.frame > 0
        for stream, msg in sorted(events, key=lambda e: (e[1].t_s, _RANK.get(e[0], 3))):
            self._route(stream, msg)
        self.health.check(t_s)
        # Locomotion: the virtual body (Ch. V) and the real dead reckoning, both in odom.
        lf = self.locomotion.frame(t_s)
        T_loco_base: Pose = (lf.position_xy_m[0], lf.position_xy_m[1], lf.body_yaw_rad)
        T_loco_real: Pose = (*lf.real_position_xy_m, lf.real_heading_rad)
        T_odom_base_prev, T_odom_real_prev = self.T_odom_base, self.T_odom_real
        if foot_was_out or self.health.out["foot"]:
            # No foot IMU: the virtual body stops, and resumes from where it stands
            # (the frame the stream comes back in is skipped: its first step spans the gait).
            self.T_odom_start = compose(T_odom_base_prev, inverse(T_loco_base))
            self.T_odom_start_real = compose(T_odom_real_prev, inverse(T_loco_real))
        self.T_odom_base = compose(self.T_odom_start, T_loco_base)
        self.T_odom_real = compose(self.T_odom_start_real, T_loco_real)
        dx = self.T_odom_base[0] - T_odom_base_prev[0]
        dy = self.T_odom_base[1] - T_odom_base_prev[1]
        self._apply_gain(dx, dy)
        # Localisation fixes due now (map -> odom).
        if self.localizer is not None:
            waits = self.localizer.counts["waits"]
            for T_map_odom in self.localizer.collect(self.frame, t_s):
                self.T_map_odom = _pose(T_map_odom)
            waited = self.localizer.counts["waits"] > waits
        else:
            waited = False
        T_map_base = compose(self.T_map_odom, self.T_odom_real)
        # The user's real motion: the head's continuous yaw, the real track's speed.
        # (the turn from the head's own heading: a localisation fix moves map -> odom, not
        # the user)
        heading = self.T_map_odom[2] + lf.real_heading_rad
        h = lf.real_heading_rad  # unwrapped
        d_heading = 0.0 if math.isnan(self._heading_prev) else h - self._heading_prev
        self._heading_prev = h
        omega = d_heading / dt if dt > 0 else 0.0
        if abs(omega) > self._turn_rate:
            self._turning_until_s = t_s + self.config.localize_settle_s
        if self.localizer is not None and self._new_scan is not None:
            # While turning, the localiser may predict from its own last fixes instead.
            turning = t_s < self._turning_until_s
            mode = self.localizer.schedule.while_turning
            if not (turning and mode == "skip"):
                # the dead reckoning at the scan's own time (between the last two frames)
                T_odom_scan = _between(
                    T_odom_real_prev, self.T_odom_real, self.t_prev_s, t_s, self._new_scan.t_s
                )
                prior = (
                    None if turning and mode == "predict" else compose(self.T_map_odom, T_odom_scan)
                )
                self.localizer.offer(
                    self.frame,
                    self._new_scan,
                    None if prior is None else np.array(prior),
                    np.array(T_odom_scan),
                )
        self._new_scan = None
        real_step = math.hypot(
            self.T_odom_real[0] - T_odom_real_prev[0], self.T_odom_real[1] - T_odom_real_prev[1]
        )
        motion = UserMotion(
            t_s=t_s,
            dt_s=dt,
            linear_speed_m_s=real_step / dt if dt > 0 else 0.0,
            angular_speed_rad_s=omega,
            heading_rad=wrap_angle(heading),
        )
        # Redirection: a reset in progress, or the controller's injected rate -- bounded.
        rate = self._redirect(motion, T_map_base, d_heading)
        pose = self._pose(t_s, lf.head_roll_rad, lf.head_pitch_rad, lf, rate, T_map_base)
        self._trace(t_s, motion, pose, T_odom_base_prev)
        self.frame_s.append(time.perf_counter() - t0)
        self.frame_cpu_s.append(time.thread_time() - c0)
        sw1 = _switches()
        self.frame_blocked.append(sw1[0] - sw0[0])
        self.frame_preempted.append(sw1[1] - sw0[1])
        self.frame_waited_fix.append(waited)
        self.frame += 1
        self.counts["frames"] += 1
        for sink in self.sinks:
            sink.on_events(events)
            sink.on_frame(pose)
        return pose

    def _trace(
        self, t_s: float, motion: UserMotion, pose: VirtualPose, T_odom_base_prev: Pose
    ) -> None:
        tr = self.trace
        tr.t_s.append(t_s)
        tr.speed_m_s.append(motion.linear_speed_m_s)
        tr.yaw_rate_rad_s.append(motion.angular_speed_rad_s)
        cam = pose.yaw_rad + float(pose.extras.get("head_yaw_rel_rad", 0.0))
        if not math.isnan(self._camera_prev):
            self._camera_unwrapped += wrap_angle(cam - self._camera_prev)
        self._camera_prev = cam
        tr.camera_yaw_rad.append(self._camera_unwrapped)
        tr.virtual_step_m.append(
            math.hypot(
                self.T_odom_base[0] - T_odom_base_prev[0], self.T_odom_base[1] - T_odom_base_prev[1]
            )
            * self._gain
        )
        tr.resetting.append(self._reset_frame)

    def _route(self, stream: str, msg: LaserScan | ImuSample) -> None:
        if not self.health.accept(stream, msg):
            return
        if isinstance(msg, LaserScan):
            msg = far_no_returns(msg)
            self._scan = msg
            self._new_scan = msg
        elif stream == "foot":
            self.locomotion.feed_foot(msg)
        else:
            self.locomotion.feed_head(msg)

    def _apply_gain(self, dx: float, dy: float) -> None:
        """A translation gain (virtual / real distance) scales this frame's virtual move."""
        if self._gain == 1.0:
            return
        x, y, th = self.T_vw_odom
        c, s = math.cos(th), math.sin(th)
        k = self._gain - 1.0
        self.T_vw_odom = (x + k * (c * dx - s * dy), y + k * (s * dx + c * dy), th)

    def _rotate_world(self, dtheta: float, allowed: float) -> None:
        """Turn the world by dtheta (rad) about the user; a rotation beyond ``allowed`` (rad,
        what this frame's motion permits) is a violation -- counted, and never expected."""
        if abs(dtheta) > allowed * (1.0 + 1e-9) + 1e-12:
            self.counts["limit_violations"] += 1
        self.T_vw_odom = rotate_world(self.T_vw_odom, self.T_odom_base, dtheta)
        self.injected_total_rad += dtheta
        self.trace.world_rad.append(dtheta)
        self.trace.allowed_rad.append(allowed)

    def _redirect(self, motion: UserMotion, T_map_base: Pose, d_heading: float) -> float:
        """Carry out a reset or the controller's steering; returns the injected rate (rad/s)."""
        self._reset_frame = self._execution is not None
        if self._execution is not None:
            # The world turns by exactly the real turn (the head's) times the reset's ratio.
            ex = self._execution
            world = ex.step(d_heading)
            self._rotate_world(world, abs(d_heading) * abs(1.0 - ex.ratio))
            self.reset_abs_rad += abs(world)
            if ex.done:
                self._execution = None
            elif motion.t_s - self._reset_started_s > self.config.reset_timeout_s:
                self._count_fault("reset_timeout")
                self._execution = None
            return world / motion.dt_s if motion.dt_s > 0 else 0.0
        # Resets come first: a wall ahead in the scan resets whatever the controller
        # (absolute ones steer on an estimated pose that may be off by a metre).
        if (
            self.config.scan_safety_reset
            and not self.health.out["laser"]
            and self._scan is not None
            and not self.controller.needs_scan
        ):
            request = self._resetter.check_scan(self._scan)
            if request is not None:
                self._count_fault("safety_reset_from_scan")
                self._start_reset(request, motion.t_s)
                self._rotate_world(0.0, 0.0)
                return 0.0
        steering = self._steer(motion, T_map_base)
        if steering.fault:
            self._count_fault(f"controller_{steering.fault}")
        if steering.reset is not None:
            self._start_reset(steering.reset, motion.t_s)
            self._rotate_world(0.0, 0.0)
            return 0.0
        # Every frame within the limits, whatever the controller asked.
        allowed = allowed_rate_rad_s(self.limits, motion)
        rate = steering.injected_yaw_rate_rad_s
        if not math.isfinite(rate):
            self._count_fault("controller_non_finite_rate")
            rate = 0.0
        if abs(rate) > allowed:
            self.counts["frames_clamped"] += 1
            rate = math.copysign(allowed, rate)
        if rate != 0.0:
            self._last_sign = 1.0 if rate > 0 else -1.0
        self._gain = steering.translation_gain
        self._rotate_world(rate * motion.dt_s, allowed * motion.dt_s)
        self.injected_abs_rad += abs(rate) * motion.dt_s
        return rate

    def _steer(self, motion: UserMotion, T_map_base: Pose) -> Steering:
        if not self.health.out["laser"]:
            return self.controller.step(
                motion, Observation(scan=self._scan, T_map_base=np.array(T_map_base))
            )
        # No laser: the baseline rotation only; resets from the dead-reckoned pose.
        reset = None
        room = self.room if self.room is not None else getattr(self.controller, "room", None)
        if isinstance(room, RoomBoundary):
            reset = self._resetter.check_pose(np.array(T_map_base[:2]), T_map_base[2], room)
        return Steering(self._last_sign * self.limits.baseline_rad_s, reset=reset)

    def _start_reset(self, request: ResetRequest, t_s: float) -> None:
        self._execution = ResetExecution(request)
        self._reset_started_s = t_s
        self._gain = 1.0
        self.counts["resets"] += 1
        self.reset_kinds[request.kind] = self.reset_kinds.get(request.kind, 0) + 1

    def _count_fault(self, key: str) -> None:
        self.health.faults[key] = self.health.faults.get(key, 0.0) + 1.0

    def _pose(
        self,
        t_s: float,
        roll: float,
        pitch: float,
        lf: LocomotionFrame,
        rate: float,
        T_map_base: Pose,
    ) -> VirtualPose:
        T_vw_base = compose(self.T_vw_odom, self.T_odom_base)
        # virtual_world -> map such that it carries the real user onto the virtual one, both
        # as their head's heading (the virtual head turns with the real one, D does not)
        yaw_head = T_vw_base[2] + lf.head_yaw_rel_body_rad
        T_vw_map = compose((T_vw_base[0], T_vw_base[1], yaw_head), inverse(T_map_base))
        ex = self._execution
        reset = ResetState(
            active=ex is not None,
            kind="" if ex is None else ex.request.kind,
            count=int(self.counts["resets"]),
            remaining_rad=0.0 if ex is None else ex.direction * ex.remaining_rad,
        )
        yaw = float(T_vw_base[2])
        return VirtualPose(
            t_s=t_s,
            frame=self.frame,
            position_m=np.array([T_vw_base[0], T_vw_base[1], 0.0]),
            yaw_rad=yaw,
            head_q=head_quaternion(yaw_head, roll, pitch),
            injected_yaw_rate_rad_s=float(rate),
            injected_yaw_total_rad=self.injected_total_rad,
            reset=reset,
            T_virtual_world_map=np.array(T_vw_map),
            T_map_base=np.array(T_map_base),
            in_stance=lf.in_stance,
            walking_enabled=not self.health.out["foot"],
            steering_ok=not self.health.out["laser"],
            eye_height_m=self.config.eye_height_m,
            extras={"head_yaw_rel_rad": lf.head_yaw_rel_body_rad},
        )

    # ---- the whole loop ----------------------------------------------------------------------

    def run(
        self,
        source: SensorSource,
        duration_s: float,
        t0_s: float = 0.0,
        on_frame: Callable[[VirtualPose], None] | None = None,
    ) -> list[VirtualPose]:
        """Run frames from t0_s until duration_s has passed or the source is finished."""
        poses: list[VirtualPose] = []
        t0_ns = round(t0_s * 1e9)
        n_frames = math.floor(duration_s * self.config.display_rate_hz + 1e-9) + 1
        # No garbage-collector pause inside a frame: what exists now is frozen (never
        # scanned again), automatic collection is off, and the young generations are
        # collected after a frame's pose is out, once a second (the session's own objects
        # die by reference counting; a cycle lives at most until the run ends).
        prepare = getattr(self.controller, "prepare", None)
        if callable(prepare):  # a controller's one-off set-up (lookahead's tables), not in a frame
            prepare()
        gc_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        unpin = self._split_cpus()
        try:
            for k in range(n_frames):
                t = frame_time_ns(k, self.config.display_rate_hz, t0_ns) / 1e9
                events = source.poll(t)
                pose = self.step(t, events)
                poses.append(pose)
                source.observe(pose)
                if on_frame is not None:
                    on_frame(pose)
                if source.finished:
                    break
                if k % 60 == 59:
                    gc.collect(1)
        finally:
            unpin()
            gc.unfreeze()
            if gc_enabled:
                gc.enable()
        self.health.finish(self.t_s)
        return poses

    def _split_cpus(self) -> Callable[[], None]:
        """At wall-clock pace, the frame loop keeps one CPU and the localisation process the
        others; returns what undoes it. Left to itself the kernel often wakes the localiser
        on the loop's CPU (the loop just wrote its scan to it), and the frame waits for the
        core: on the 2-core machine, frame wall p99 3.7-5.3 ms unsplit against 0.8-1.1 ms
        split (``benchmarks/frame_timing.py``). Only paced sessions (an unpaced run waits
        for its fixes anyway, and parallel runs would share the one CPU), on Linux, with
        the localiser in its own process and two CPUs or more to use."""
        pid = self.localizer.worker_pid if self.localizer is not None and self.paced else None
        if pid is None or not self.config.split_cpus or not hasattr(os, "sched_setaffinity"):
            return lambda: None
        cpus = os.sched_getaffinity(0)
        if len(cpus) < 2:
            return lambda: None
        loop_cpu = min(cpus)
        try:
            os.sched_setaffinity(pid, cpus - {loop_cpu})
            os.sched_setaffinity(0, {loop_cpu})  # this thread: the frame loop
        except OSError:  # not allowed here (a container's policy): leave it to the kernel
            return lambda: None
        self.cpu_split = {"loop": loop_cpu, "localizer": sorted(cpus - {loop_cpu})}

        def undo() -> None:
            try:
                os.sched_setaffinity(0, cpus)
            except OSError:
                pass

        return undo

    def close(self) -> None:
        """Stop the localisation worker and close every sink."""
        if self.localizer is not None:
            self.localizer.close()
        for sink in self.sinks:
            sink.close()

    @property
    def faults(self) -> dict[str, float]:
        return dict(sorted(self.health.faults.items()))
