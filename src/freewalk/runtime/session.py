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

Fallbacks: no laser -- the baseline rotation only (the controller's 1 deg/s, in the
last steering direction), and resets from the dead-reckoned pose when the room
boundary is known; no foot IMU -- the virtual body stops (no translation).
Outputs are sinks (``on_frame``/``on_events``/``close``); the loop never branches on
which are plugged in (NullSink stands in).  Deterministic: frame times are integer
nanoseconds, every input is used in a fixed order, and no result depends on timing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from freewalk.core.messages import ImuSample, LaserScan
from freewalk.core.pose import ResetState, VirtualPose
from freewalk.core.types import FloatArray
from freewalk.geometry.quaternion import q_from_euler
from freewalk.locomotion.interface import LocomotionInterface
from freewalk.redirect.base import (
    Controller,
    Observation,
    ResetRequest,
    RoomBoundary,
    Steering,
    UserMotion,
)
from freewalk.redirect.resets import ResetExecution, Resetter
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
    by up to a step's turn, and a prior that far off makes the map match fail (a choice).
    """

    display_rate_hz: float = 60.0
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    eye_height_m: float = 1.7
    reset_timeout_s: float = 20.0
    scan_safety_reset: bool = True
    localize_turn_rate_deg_s: float = 20.0
    localize_settle_s: float = 0.6
    health: HealthConfig = field(default_factory=HealthConfig)


Pose = tuple[float, float, float]
_TWO_PI = 2.0 * math.pi


def compose(a: Pose, b: Pose) -> Pose:
    """T_a_c = T_a_b * T_b_c on plain floats (``freewalk.geometry.se2.se2_compose``, eq. 3.10-3.11;
    numpy is slow on 3-vectors and the loop composes several poses per frame)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (
        a[0] + c * b[0] - s * b[1],
        a[1] + s * b[0] + c * b[1],
        math.remainder(a[2] + b[2], _TWO_PI),
    )


def inverse(a: Pose) -> Pose:
    """T_b_a on plain floats (``se2_inverse``)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], math.remainder(-a[2], _TWO_PI))


def rotate_world(T_vw_odom: Pose, T_odom_base: Pose, dyaw_rad: float) -> Pose:
    """``freewalk.redirect.base.rotate_world_about_user`` on plain floats: the world turns
    CCW by dyaw about the user; their virtual position stays, their virtual heading
    decreases by dyaw."""
    x, y, th = compose(T_vw_odom, T_odom_base)
    return compose((x, y, th - dyaw_rad), inverse(T_odom_base))


def frame_time_ns(frame: int, rate_hz: float, t0_ns: int = 0) -> int:
    """The stamp of display frame k in integer nanoseconds (exact, no drift)."""
    return t0_ns + round(frame * 1e9 / rate_hz)


def head_quaternion(yaw_rad: float, roll_rad: float, pitch_rad: float) -> FloatArray:
    """The head in virtual_world from its heading and the roll and pitch (Z-Y-X, REP 103)."""
    return q_from_euler(roll_rad, pitch_rad, yaw_rad)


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
        self.health = StreamHealth(self.config.health)
        self._resetter = getattr(controller, "resetter", None) or Resetter()
        limits = getattr(controller, "limits", None)
        self._baseline_rad_s = limits.baseline_rad_s if limits is not None else math.radians(1.0)
        start = tuple(float(v) for v in self.config.start_pose)
        self.T_odom_start: Pose = (start[0], start[1], start[2])  # odom = map at the start
        self.T_map_odom: Pose = (0.0, 0.0, 0.0)
        self.T_vw_odom: Pose = (0.0, 0.0, 0.0)  # the virtual world = map at the start
        self.T_odom_base: Pose = self.T_odom_start
        self.frame = 0
        self.t_s = math.nan
        self._scan: LaserScan | None = None
        self._new_scan: LaserScan | None = None
        self._turning_until_s = -math.inf
        self._turn_rate = math.radians(self.config.localize_turn_rate_deg_s)
        self._execution: ResetExecution | None = None
        self._reset_started_s = 0.0
        self._gain = 1.0
        self._last_sign = 1.0
        self.counts: dict[str, float] = {"resets": 0, "frames": 0}
        self.injected_total_rad = 0.0  # signed world rotation, steering + resets
        self.injected_abs_rad = 0.0  # |steering| only (summary's injected_rotation_deg)
        self.reset_abs_rad = 0.0
        self.reset_kinds: dict[str, int] = {}
        self.frame_s: list[float] = []  # wall time of each frame's work
        self.frame_cpu_s: list[float] = []  # this thread's CPU time of it (no preemption)

    # ---- one frame ---------------------------------------------------------------------------

    def step(self, t_s: float, events: Sequence[SensorEvent]) -> VirtualPose:
        """Process one display frame at t_s with the events that arrived for it."""
        t0, c0 = time.perf_counter(), time.thread_time()
        dt = 1.0 / self.config.display_rate_hz if math.isnan(self.t_s) else t_s - self.t_s
        self.t_s = t_s
        foot_was_out = self.health.out["foot"] and self.frame > 0
        for stream, msg in sorted(events, key=lambda e: (e[1].t_s, _RANK.get(e[0], 3))):
            self._route(stream, msg)
        self.health.check(t_s)
        # Locomotion: the body's pose in odom and the head's angles (Ch. V).
        lf = self.locomotion.frame(t_s)
        T_loco_base: Pose = (lf.position_xy_m[0], lf.position_xy_m[1], lf.body_yaw_rad)
        T_odom_base_prev = self.T_odom_base
        if foot_was_out or self.health.out["foot"]:
            # No foot IMU: the virtual body stops, and resumes from where it stands
            # (the frame the stream comes back in is skipped: its first step spans the gap).
            self.T_odom_start = compose(T_odom_base_prev, inverse(T_loco_base))
        self.T_odom_base = compose(self.T_odom_start, T_loco_base)
        dx = self.T_odom_base[0] - T_odom_base_prev[0]
        dy = self.T_odom_base[1] - T_odom_base_prev[1]
        dyaw = math.remainder(self.T_odom_base[2] - T_odom_base_prev[2], _TWO_PI)
        self._apply_gain(T_odom_base_prev, dx, dy)
        # Localisation fixes due now (map -> odom).
        if self.localizer is not None:
            for T_map_odom in self.localizer.collect(self.frame):
                self.T_map_odom = (float(T_map_odom[0]), float(T_map_odom[1]), float(T_map_odom[2]))
        T_map_base = compose(self.T_map_odom, self.T_odom_base)
        if self.localizer is not None and self._new_scan is not None:
            # While turning, the localiser predicts from its own last fixes instead of
            # the dead reckoning, whose step-wise body yaw lags the turn.
            turning = t_s < self._turning_until_s
            if not (turning and self.localizer.schedule.while_turning == "skip"):
                self.localizer.offer(
                    self.frame,
                    self._new_scan,
                    None if turning else np.array(T_map_base),
                    np.array(self.T_odom_base),
                )
        self._new_scan = None
        # Redirection: a reset in progress, or the controller's injected rate.
        speed = math.hypot(dx, dy) / dt if dt > 0 else 0.0
        motion = UserMotion(
            t_s=t_s,
            dt_s=dt,
            linear_speed_m_s=speed,
            angular_speed_rad_s=dyaw / dt if dt > 0 else 0.0,
            heading_rad=float(T_map_base[2]),
        )
        rate = self._redirect(motion, T_map_base, dyaw)
        pose = self._pose(
            t_s,
            lf.head_roll_rad,
            lf.head_pitch_rad,
            lf.head_yaw_rel_body_rad,
            rate,
            T_map_base,
            lf.in_stance,
        )
        self.frame_s.append(time.perf_counter() - t0)
        self.frame_cpu_s.append(time.thread_time() - c0)
        self.frame += 1
        self.counts["frames"] += 1
        for sink in self.sinks:
            sink.on_events(events)
            sink.on_frame(pose)
        return pose

    def _route(self, stream: str, msg: LaserScan | ImuSample) -> None:
        if not self.health.accept(stream, msg):
            return
        if isinstance(msg, LaserScan):
            self._scan = msg
            self._new_scan = msg
        elif stream == "foot":
            self.locomotion.feed_foot(msg)
        else:
            if abs(float(msg.gyro_rad_s[2])) > self._turn_rate:
                self._turning_until_s = msg.t_s + self.config.localize_settle_s
            self.locomotion.feed_head(msg)

    def _apply_gain(self, T_prev: Pose, dx: float, dy: float) -> None:
        """A translation gain (virtual / real distance) scales this frame's virtual move."""
        if self._gain == 1.0:
            return
        th = self.T_vw_odom[2]
        c, s = math.cos(th), math.sin(th)
        k = self._gain - 1.0
        x, y, th = self.T_vw_odom
        self.T_vw_odom = (x + k * (c * dx - s * dy), y + k * (s * dx + c * dy), th)

    def _rotate_world(self, dtheta: float) -> None:
        self.T_vw_odom = rotate_world(self.T_vw_odom, self.T_odom_base, dtheta)
        self.injected_total_rad += dtheta

    def _redirect(self, motion: UserMotion, T_map_base: Pose, dyaw: float) -> float:
        """Carry out a reset or the controller's steering; returns the injected rate (rad/s)."""
        if self._execution is not None:
            world = self._execution.step(dyaw)
            self._rotate_world(world)
            self.reset_abs_rad += abs(world)
            if self._execution.done:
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
                return 0.0
        steering = self._steer(motion, T_map_base)
        if steering.fault:
            self._count_fault(f"controller_{steering.fault}")
        if steering.reset is not None:
            self._start_reset(steering.reset, motion.t_s)
            return 0.0
        rate = steering.injected_yaw_rate_rad_s
        if rate != 0.0:
            self._last_sign = 1.0 if rate > 0 else -1.0
        self._gain = steering.translation_gain
        self._rotate_world(rate * motion.dt_s)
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
        return Steering(self._last_sign * self._baseline_rad_s, reset=reset)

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
        head_yaw_rel: float,
        rate: float,
        T_map_base: Pose,
        in_stance: bool,
    ) -> VirtualPose:
        T_vw_base = compose(self.T_vw_odom, self.T_odom_base)
        T_vw_map = compose(self.T_vw_odom, inverse(self.T_map_odom))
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
            head_q=head_quaternion(yaw + head_yaw_rel, roll, pitch),
            injected_yaw_rate_rad_s=float(rate),
            injected_yaw_total_rad=self.injected_total_rad,
            reset=reset,
            T_virtual_world_map=np.array(T_vw_map),
            T_map_base=np.array(T_map_base),
            in_stance=in_stance,
            walking_enabled=not self.health.out["foot"],
            steering_ok=not self.health.out["laser"],
            eye_height_m=self.config.eye_height_m,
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
        self.health.finish(self.t_s)
        return poses

    def close(self) -> None:
        """Stop the localisation worker and close every sink."""
        if self.localizer is not None:
            self.localizer.close()
        for sink in self.sinks:
            sink.close()

    @property
    def faults(self) -> dict[str, float]:
        return dict(sorted(self.health.faults.items()))
