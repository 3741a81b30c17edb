"""The combined locomotion interface: IMU samples in, one state per display frame out.

Feed the foot and head IMU samples as they arrive (each at its own rate, 100-1000 Hz) and
ask for a :class:`LocomotionFrame` at each display frame (60-90 Hz).  Per foot sample:
gait phase (eq. 5.2, :mod:`freewalk.inertial.gait`), orientation (the adaptive
complementary filter, :mod:`freewalk.inertial.complementary`), then the foot mechanism
(:mod:`freewalk.locomotion.foot`).  Per head sample: the device's orientation (or, when a
sample has none, a gyro + FQA complementary filter) and the head mechanism
(:mod:`freewalk.locomotion.head`), whose discrepancy correction adjusts the body's yaw.

Frames: the interface's world is its own level frame ``locomotion`` (z up, x along the
virtual body's initial facing); ``delta_world_xy_m`` is the move since the previous frame in
it, ``delta_body_xy_m`` the same move in the body's heading frame at the frame time
(x forward, y left), which a redirection controller composes with its own rotation.
The step functions are pure over small NamedTuple states; this class only holds them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from freewalk.core.messages import ImuSample, ImuSeries
from freewalk.errors import InputError
from freewalk.geometry.angles import wrap_angle
from freewalk.inertial.complementary import (
    ComplementaryConfig,
    ComplementaryFilter,
    complementary_batch,
)
from freewalk.inertial.gait import GaitConfig, GaitPhaseDetector, detect_stance
from freewalk.locomotion.foot import (
    DIRECTIONS,
    FootConfig,
    FootState,
    foot_step,
    horizontal_accel,
    quat_yaw,
)
from freewalk.locomotion.head import HeadConfig, HeadState, head_step, quat_euler
from freewalk.locomotion.smooth import SmoothConfig, StrideSmoother

Quat = tuple[float, float, float, float]


@dataclass(frozen=True)
class LocomotionConfig:
    """All of Ch. V's parameters: foot, head, gait phase and the foot's orientation filter.

    head_filter: used only for head samples that carry no orientation of their own
    (a constant gain: the head has no stance; our choice).
    foot_mount_yaw_deg: how the foot IMU is strapped on - the yaw of the foot's forward
    direction in the sensor frame (180 = the sensor's x points to the heel); the foot
    samples are rotated by it about z before anything else, since the step signs need x
    along the foot.
    """

    foot: FootConfig = field(default_factory=FootConfig)
    head: HeadConfig = field(default_factory=HeadConfig)
    gait: GaitConfig = field(default_factory=GaitConfig)
    orientation: ComplementaryConfig = field(default_factory=ComplementaryConfig)
    head_filter: ComplementaryConfig = field(
        default_factory=lambda: ComplementaryConfig(gain_stance_per_s=0.5, gain_swing_per_s=0.5)
    )
    foot_mount_yaw_deg: float = 0.0
    smooth: SmoothConfig = field(default_factory=SmoothConfig)


@dataclass(frozen=True)
class LocomotionFrame:
    """The state at one display frame (angles in rad, ENU/FLU conventions).

    delta_world_xy_m: move since the previous frame in the ``locomotion`` frame;
    delta_body_xy_m: the same move in the body's heading frame (forward, left);
    body_yaw_rad: the virtual body's facing D (counter-clockwise, 0 = initial facing);
    body_yaw_delta_rad: its change since the previous frame;
    head_*: the virtual head relative to the body (pitch > 0 nose down, REP 103);
    step_direction: the current or last swing's direction (forward/backward/left/right,
    "none" before the first step); n_steps: swings so far;
    position_xy_m: the virtual body (smoothed unless ``smooth.mode="chv"``);
    step_position_xy_m: the literal Ch. V foot-driven position;
    real_position_xy_m / real_heading_rad: the user's REAL dead reckoning in the same
    frame (0 = the start facing): each swing's increment turned by the foot's own yaw
    (not by D, which the head's discrepancy correction moves by design), smoothed the
    same way, and the heading from the head's orientation (continuous; the foot's yaw
    while no head sample has come) -- what redirection and localisation need.
    """

    t_s: float
    delta_world_xy_m: tuple[float, float]
    delta_body_xy_m: tuple[float, float]
    body_yaw_rad: float
    body_yaw_delta_rad: float
    head_roll_rad: float
    head_pitch_rad: float
    head_yaw_rel_body_rad: float
    in_stance: bool
    step_direction: str
    n_steps: int
    position_xy_m: tuple[float, float]
    step_position_xy_m: tuple[float, float] = (0.0, 0.0)
    real_position_xy_m: tuple[float, float] = (0.0, 0.0)
    real_heading_rad: float = 0.0


class LocomotionInterface:
    """Streaming interface: ``feed_foot`` / ``feed_head`` per sample, ``frame(t)`` per frame."""

    def __init__(self, config: LocomotionConfig | None = None) -> None:
        self.config = config or LocomotionConfig()
        self._fcfg = self.config.foot.validated()
        self._hcfg = self.config.head.validated()
        self._gait = GaitPhaseDetector(self.config.gait)
        self._ori = ComplementaryFilter(self.config.orientation)
        self._head_ori = ComplementaryFilter(self.config.head_filter)
        m = math.radians(self.config.foot_mount_yaw_deg)
        self._mount: tuple[float, float] | None = (
            None if self.config.foot_mount_yaw_deg == 0.0 else (math.cos(m), math.sin(m))
        )
        self.foot_state = FootState()
        self.head_state = HeadState()
        self._in_stance = True
        self._foot_yaw: float | None = None
        self._t_foot = math.nan
        self._t_head = math.nan
        self._yaw_at_head = 0.0  # D when the head was last updated
        self._last = (0.0, 0.0, 0.0)  # x, y, D at the previous frame
        self._smooth_virtual = StrideSmoother(self.config.smooth)
        self._smooth_real = StrideSmoother(self.config.smooth)
        self._yaw0: float | None = None  # the foot's yaw at the first stance (real frame)
        self._head_yaw_prev = math.nan
        self._head_heading = 0.0  # the real head's yaw, unwrapped, from 0 at its first sample
        self._head_rate = 0.0  # its rate over the last head interval (rad/s)
        self._head_v = (0.0, 0.0)  # its horizontal velocity, leaky (m/s, head IMU's level frame)
        self._head_yaw_world = 0.0
        self.counts = {"foot": 0, "head": 0, "foot_dropped": 0, "head_dropped": 0, "frames": 0}

    # ---- samples -------------------------------------------------------------------------

    def feed_foot(self, sample: ImuSample) -> None:
        """One foot-IMU sample (FLU, specific force); bad or repeated ones are counted."""
        if self._mount is not None:
            sample = _remount(sample, self._mount)
        a = sample.accel_m_s2
        g = sample.gyro_rad_s
        in_stance = self._gait.update(sample)
        q = self._ori.update_tuple(sample, in_stance)
        self.foot_core(
            sample.t_s,
            in_stance,
            q,
            (float(g[0]), float(g[1]), float(g[2])),
            (float(a[0]), float(a[1]), float(a[2])),
        )

    def foot_core(
        self,
        t: float,
        in_stance: bool,
        q: Quat,
        gyro: tuple[float, float, float],
        accel: tuple[float, float, float],
    ) -> None:
        """The foot mechanism on a sample whose phase and orientation are known."""
        self.counts["foot"] += 1
        # one finiteness test for all: a NaN or an infinity anywhere makes the sum non-finite
        if math.isnan(q[0]) or not math.isfinite(
            t + accel[0] + accel[1] + accel[2] + gyro[0] + gyro[1] + gyro[2]
        ):
            self.counts["foot_dropped"] += 1
            return
        dt = t - self._t_foot if not math.isnan(self._t_foot) else 0.0
        if dt < 0.0:
            self.counts["foot_dropped"] += 1
            return
        self._t_foot = t
        was_stance = self._in_stance
        self._in_stance = in_stance
        self._foot_yaw = quat_yaw(q)
        fs = self.foot_state = foot_step(self.foot_state, q, gyro, accel, dt, in_stance, self._fcfg)
        if self._yaw0 is None and not math.isnan(fs.yaw_ref_rad):
            self._yaw0 = fs.yaw_ref_rad
        # gait events for the continuous body track
        if in_stance and not was_stance:
            self._smooth_virtual.heel_strike(t, (fs.x_m, fs.y_m), self._virtual_heading())
            self._smooth_real.heel_strike(t, self._real_foot_xy(), self.real_heading())
        elif was_stance and not in_stance:
            self._smooth_virtual.toe_off(t, (fs.x_m, fs.y_m))
            self._smooth_real.toe_off(t, self._real_foot_xy())

    def _real_foot_xy(self) -> tuple[float, float]:
        """The real foot's dead reckoning turned into the start facing's frame."""
        fs, a0 = self.foot_state, self._yaw0 or 0.0
        c, s = math.cos(a0), math.sin(a0)
        return (c * fs.xr_m + s * fs.yr_m, -s * fs.xr_m + c * fs.yr_m)

    def _virtual_heading(self) -> float:
        """The virtual head's yaw D + Y: continuous (the discrepancy correction moves D and Y
        by opposite amounts), so the virtual track turns smoothly with the user.  Without a
        head: D plus the foot's turn not yet applied to it (its yaw minus the reference)."""
        fs = self.foot_state
        if not math.isnan(self._head_yaw_prev):
            return fs.body_yaw_rad + self._head_yaw_rel()
        if math.isnan(fs.yaw_ref_rad):
            return fs.body_yaw_rad
        return fs.body_yaw_rad + (fs.yaw_unwrapped_rad - fs.yaw_ref_rad)

    def _head_yaw_rel(self) -> float:
        """Y as of now: the head's yaw relative to the body, less the body's turn since the
        last head sample (eq. 5.15 applies it at the next one), so D + Y does not move
        with the foot's samples in between; 0 without a head."""
        if math.isnan(self._head_yaw_prev):
            return 0.0
        return self.head_state.yaw_rel_rad - (self.foot_state.body_yaw_rad - self._yaw_at_head)

    def real_heading(self, t_s: float | None = None) -> float:
        """The user's real heading (rad, unwrapped, 0 = the start facing): the head's yaw
        change since its first sample, or the foot's yaw while there is no head.  At a
        frame time t_s it is carried on from the last head sample at the head's last rate
        (for at most two head intervals): frames and head samples come at different rates,
        and a per-frame difference of the samples alone would alias (54 / 108 deg/s for a
        steady 90 deg/s at 60 Hz frames and 100 Hz samples)."""
        if not math.isnan(self._head_yaw_prev):
            if t_s is None or math.isnan(self._t_head):
                return self._head_heading
            ahead = min(max(t_s - self._t_head, 0.0), 0.05)
            return self._head_heading + self._head_rate * ahead
        if self._yaw0 is None:
            return 0.0
        return self.foot_state.yaw_unwrapped_rad - self._yaw0

    def feed_head(self, sample: ImuSample) -> None:
        """One head-IMU sample; uses ``sample.quaternion`` when the device provides one."""
        if sample.quaternion is not None:
            qa = sample.quaternion
            q: Quat = (float(qa[0]), float(qa[1]), float(qa[2]), float(qa[3]))
        else:
            q = self._head_ori.update_tuple(sample, False)
        a = sample.accel_m_s2
        self.head_core(sample.t_s, q, (float(a[0]), float(a[1]), float(a[2])))

    def head_core(self, t: float, q: Quat, accel: tuple[float, float, float] | None = None) -> None:
        """The head mechanism on a sample whose orientation is known (accel: its specific
        force, FLU, when the device measures one; NaN or None: an orientation-only head)."""
        self.counts["head"] += 1
        if not math.isfinite(t + q[0] + q[1] + q[2] + q[3]):
            self.counts["head_dropped"] += 1
            return
        dt = t - self._t_head if not math.isnan(self._t_head) else 0.0
        if dt < 0.0:
            self.counts["head_dropped"] += 1
            return
        self._t_head = t
        yaw = quat_euler(q)[2]
        if not math.isnan(self._head_yaw_prev):
            d = wrap_angle(yaw - self._head_yaw_prev)
            self._head_heading += d
            self._head_rate = d / dt if dt > 0 else 0.0
        self._head_yaw_prev = yaw
        self._head_yaw_world = yaw
        if accel is not None and 0.0 < dt <= 0.2 and math.isfinite(accel[0] + accel[1] + accel[2]):
            # the head's horizontal acceleration in its level frame (eq. 5.1's rows: gravity
            # is vertical), leakily integrated into a velocity (a start's first sign)
            ax, ay = horizontal_accel(q, accel)
            k = math.exp(-dt / self.config.smooth.head_velocity_leak_s)
            self._head_v = (k * self._head_v[0] + ax * dt, k * self._head_v[1] + ay * dt)
        fs = self.foot_state
        d_body = fs.body_yaw_rad - self._yaw_at_head
        self.head_state, corr = head_step(
            self.head_state, q, dt, d_body, self._foot_yaw, self._in_stance, self._hcfg
        )
        if corr != 0.0:
            self.foot_state = fs._replace(body_yaw_rad=fs.body_yaw_rad + corr)
        self._yaw_at_head = self.foot_state.body_yaw_rad

    def _head_velocity(self, heading_rad: float) -> tuple[float, float]:
        """The head's horizontal velocity turned into a track whose facing is heading_rad
        (the head's own yaw taken out, the track's put in)."""
        vx, vy = self._head_v
        d = heading_rad - self._head_yaw_world
        c, s = math.cos(d), math.sin(d)
        return (c * vx - s * vy, s * vx + c * vy)

    # ---- frames --------------------------------------------------------------------------

    def frame(self, t_s: float) -> LocomotionFrame:
        """The state after every sample fed so far, stamped t_s; deltas since the last frame."""
        fs, hs = self.foot_state, self.head_state
        x0, y0, d0 = self._last
        d = fs.body_yaw_rad
        heading = self.real_heading(t_s)
        v_heading = self._virtual_heading()
        x, y = self._smooth_virtual.update(
            t_s, (fs.x_m, fs.y_m), v_heading, self._head_velocity(v_heading)
        )
        real = self._smooth_real.update(
            t_s, self._real_foot_xy(), heading, self._head_velocity(heading)
        )
        dx, dy = x - x0, y - y0
        c, s = math.cos(d), math.sin(d)
        self._last = (x, y, d)
        self.counts["frames"] += 1
        return LocomotionFrame(
            t_s=float(t_s),
            delta_world_xy_m=(dx, dy),
            delta_body_xy_m=(c * dx + s * dy, -s * dx + c * dy),
            body_yaw_rad=d,
            body_yaw_delta_rad=d - d0,
            head_roll_rad=hs.roll_rad,
            head_pitch_rad=hs.pitch_rad,
            head_yaw_rel_body_rad=self._head_yaw_rel() + heading - self.real_heading(),
            in_stance=self._in_stance,
            step_direction=DIRECTIONS[fs.direction],
            n_steps=fs.n_steps,
            position_xy_m=(x, y),
            step_position_xy_m=(fs.x_m, fs.y_m),
            real_position_xy_m=real,
            real_heading_rad=heading,
        )


def run_locomotion(
    foot: ImuSeries,
    head: ImuSeries | None,
    frame_times_s: ArrayLike,
    config: LocomotionConfig | None = None,
) -> list[LocomotionFrame]:
    """The batch helper: both series in time order, one frame per frame time.

    At each frame time every sample with t <= frame time has been fed (foot before head
    at equal times), exactly as the streaming interface would see them; the gait phase and
    the orientation filters run vectorised / in one pass first (the same rules, sample for
    sample), then the mechanisms.  Frame times must be finite and non-decreasing.
    """
    ft = np.asarray(frame_times_s, dtype=float)
    if ft.ndim != 1 or not np.all(np.isfinite(ft)) or np.any(np.diff(ft) < 0):
        raise InputError("frame times must be a finite, non-decreasing 1-D sequence")
    loco = LocomotionInterface(config)
    cfg = loco.config
    if loco._mount is not None:
        foot = _remount_series(foot, loco._mount)
    # the gait detector never steps back in time (a NaN time holds the last one)
    t_clean = np.fmax.accumulate(np.where(np.isfinite(foot.t_s), foot.t_s, np.nan))
    t_clean = np.where(np.isnan(t_clean), -np.inf, t_clean)
    stance = detect_stance(ImuSeries(t_clean, foot.accel_m_s2, foot.gyro_rad_s), cfg.gait)
    q_foot = complementary_batch(foot, stance, cfg.orientation).tolist()
    acc, gyr, st = foot.accel_m_s2.tolist(), foot.gyro_rad_s.tolist(), stance.tolist()
    q_head: list[list[float]] = []
    if head is not None and len(head):
        q_head = (
            head.quaternion.tolist()
            if head.quaternion is not None
            else complementary_batch(
                head, np.zeros(len(head), dtype=bool), cfg.head_filter
            ).tolist()
        )
    # a non-finite time sorts first; the mechanisms then drop and count it
    tf = [t if math.isfinite(t) else -math.inf for t in foot.t_s.tolist()]
    th = [] if head is None else [t if math.isfinite(t) else -math.inf for t in head.t_s.tolist()]
    raw_tf, raw_th = foot.t_s.tolist(), [] if head is None else head.t_s.tolist()
    acc_head = [] if head is None else head.accel_m_s2.tolist()
    i = j = 0
    nf, nh = len(tf), len(th)
    out: list[LocomotionFrame] = []
    for t in ft.tolist():
        while True:
            a = tf[i] if i < nf else math.inf
            b = th[j] if j < nh else math.inf
            if (a if a < b else b) > t:
                break
            if a <= b:
                loco.foot_core(raw_tf[i], st[i], tuple(q_foot[i]), tuple(gyr[i]), tuple(acc[i]))
                i += 1
            else:
                loco.head_core(raw_th[j], tuple(q_head[j]), tuple(acc_head[j]))  # type: ignore[arg-type]
                j += 1
        out.append(loco.frame(t))
    return out


def _rot_z(v: NDArray[np.float64], cs: tuple[float, float]) -> NDArray[np.float64]:
    """Rotate vectors (..., 3) about z by the angle with (cos, sin) = cs."""
    c, s = cs
    out = np.array(v, dtype=float)
    out[..., 0] = c * v[..., 0] - s * v[..., 1]
    out[..., 1] = s * v[..., 0] + c * v[..., 1]
    return out


def _remount(sample: ImuSample, cs: tuple[float, float]) -> ImuSample:
    """The sample in the foot's frame (sensor vectors rotated by the mounting yaw)."""
    return ImuSample(
        sample.t_s,
        _rot_z(sample.accel_m_s2, cs),
        _rot_z(sample.gyro_rad_s, cs),
        None if sample.mag_t is None else _rot_z(sample.mag_t, cs),
        None,
        sample.frame_id,
    )


def _remount_series(imu: ImuSeries, cs: tuple[float, float]) -> ImuSeries:
    return ImuSeries(
        imu.t_s,
        _rot_z(imu.accel_m_s2, cs),
        _rot_z(imu.gyro_rad_s, cs),
        None if imu.mag_t is None else _rot_z(imu.mag_t, cs),
        None,
        imu.frame_id,
        imu.meta,
    )
