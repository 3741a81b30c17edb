"""A walking person with a foot IMU and a head IMU, and ground truth (closed loop).

The body (frame ``base_link``, pose T_map_base = [x, y, yaw] in ENU) moves continuously as
commanded: a speed in a walking direction relative to its heading (0 forward, pi backward,
+-pi/2 side steps), a turn rate, and a head yaw rate relative to the body.  Commands pass
through first-order lags (a person does not jump to a new speed).

The instrumented (right) foot steps discretely.  Gait cycle T = 2 / cadence (cadence ~1.8
steps/s); the foot stands for ``stance_fraction`` of it and swings for the rest:

* stance: the foot is still and flat at its footprint (gyro 0, accel = +g on z);
* swing (s = (t - t0) / T_swing in [0, 1]): a tilt theta(s) = A sin^2(pi s) cos(pi s) about
  the horizontal axis e_z x d, where d is the step direction in the foot's heading frame:
  the foot first tips toward the step (heel-off, toe-off), then the other way (heel
  strike).  The translation runs over the middle of the swing, u = (s - l) / (1 - 2 l) in
  [0, 1] with the lead l = 0.1 (the tilt starts before it and ends after it, as heel-off
  and foot-flat do): position p0 + (p1 - p0) h(u) with the minimum-jerk
  h(u) = 10 u^3 - 15 u^4 + 6 u^5, clearance c 64 u^3 (1 - u)^3, yaw blended by h(u).
  Accelerations are the analytic second derivatives.

Sign at swing start, in our FLU frame: e_z x d is +y for a forward step, so the gyro reads
omega_y > 0 (nose down; the dissertation's FRD omega_y < 0), omega_y < 0 for a backward step,
omega_x > 0 for a step to the right (-y; the right edge goes down) and omega_x < 0 to the left.

Each swing lands where the body will be at the middle of the next stance (predicted with
the current command), offset sideways by the foot's place under the hip, so the footprints
follow the body.  When the command stops the person keeps stepping until the foot is back
under the body.  The gyro of sample k is the constant rate that carries the true orientation
of sample k-1 to sample k, so integrating it reproduces the truth exactly (before noise).

The head (frame ``head_imu``) sits above the body: yaw = body yaw + relative yaw (clamped to
a human +-80 deg), with bobbing (vertical, twice per cycle), pitch nod and roll sway scaled
by the walking speed.  Simplification: the foot IMU rotates about its own origin (no toe or
heel pivot lever arm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from freewalk.core.messages import ImuSample
from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError, InputError
from freewalk.geometry.angles import wrap_angle
from freewalk.sim.imu import (
    EARTH_FIELD_ENU_T,
    GX3_25,
    INERTIACUBE2_PLUS,
    ImuSpec,
    ImuSynth,
    MagneticDisturbance,
    Quat,
    Vec3,
    quat_mul,
)

DEG = math.pi / 180.0


@dataclass(frozen=True)
class WalkerGaitParams:
    """The walker's body, gait and head motion (values of normal adult walking)."""

    cadence_steps_hz: float = 1.8  # steps per second, both feet
    stance_fraction: float = 0.6  # of the instrumented foot's gait cycle
    clearance_m: float = 0.12  # peak foot height in swing
    toe_off_tilt_deg: float = 28.0  # forward step: peak tilt toward the step
    back_tilt_deg: float = 16.0
    side_tilt_deg: float = 14.0
    in_place_tilt_deg: float = 12.0  # heel lift of a step on the spot (turn in place)
    in_place_threshold_m: float = 0.1  # shorter footprint moves are "in_place" steps
    tilt_lead: float = 0.1  # share of the swing the tilt leads/trails the move
    foot_lateral_m: float = -0.1  # the right foot, under the right hip (+y is left)
    speed_lag_s: float = 0.3
    turn_lag_s: float = 0.2
    head_height_m: float = 1.65
    bob_amplitude_m: float = 0.02  # at 1.2 m/s; scales with speed
    bob_pitch_deg: float = 1.5
    sway_roll_deg: float = 1.0
    head_yaw_limit_deg: float = 80.0
    jitter: float = 0.04  # relative step-to-step variation
    move_threshold_m_s: float = 0.05
    turn_threshold_rad_s: float = 0.05
    foot_tolerance_m: float = 0.15  # keep stepping until the foot is this close
    foot_yaw_tolerance_deg: float = 4.0


@dataclass(frozen=True)
class StepTruth:
    """One swing of the instrumented foot, start to landing."""

    index: int
    t_start_s: float
    t_end_s: float
    start_xy_m: tuple[float, float]
    end_xy_m: tuple[float, float]
    yaw_start_rad: float
    yaw_end_rad: float
    delta_foot_m: tuple[float, float]  # (forward, left) in the foot's heading at start
    direction: str  # forward | backward | left | right | in_place

    @property
    def length_m(self) -> float:
        return math.hypot(*self.delta_foot_m)


@dataclass
class PersonStep:
    """What one ``advance`` produced: new samples and the truth at its end."""

    t_s: float
    foot: list[ImuSample]
    head: list[ImuSample]
    T_map_base: FloatArray
    q_map_head: FloatArray
    head_yaw_rel_body_rad: float
    in_stance: bool
    foot_xyz_m: FloatArray
    foot_yaw_rad: float
    steps: list[StepTruth] = field(default_factory=list)


def _qz(yaw: float) -> Quat:
    return (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))


def _rate(q_prev: Quat, q: Quat, dt: float) -> Vec3:
    """The body-frame rate that turns q_prev into q in dt: log(q_prev^-1 q) / dt."""
    w, x, y, z = quat_mul((q_prev[0], -q_prev[1], -q_prev[2], -q_prev[3]), q)
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    k = 2.0 if n < 1e-12 else 2.0 * math.atan2(n, w) / n
    return (k * x / dt, k * y / dt, k * z / dt)


@dataclass
class _Swing:
    t0: float
    T: float
    x0: float
    y0: float
    dx: float
    dy: float
    yaw0: float
    dyaw: float
    ax: float  # tilt axis in the foot's heading frame
    ay: float
    amp: float  # A of theta(s) = A sin^2(pi s) cos(pi s)
    clearance: float
    step: StepTruth


class WalkingPerson:
    """A closed-loop walker: ``advance(dt, speed, turn_rate)`` -> new IMU samples + truth."""

    def __init__(
        self,
        seed: int = 0,
        foot_rate_hz: float = 200.0,
        head_rate_hz: float = 100.0,
        start_pose: tuple[float, float, float] | FloatArray = (0.0, 0.0, 0.0),
        params: WalkerGaitParams | None = None,
        foot_spec: ImuSpec = GX3_25,
        head_spec: ImuSpec = INERTIACUBE2_PLUS,
        noise: bool = True,
        mag_field_enu_t: Vec3 = EARTH_FIELD_ENU_T,
        disturbances: tuple[MagneticDisturbance, ...] = (),
        record_truth: bool = False,
    ) -> None:
        if not (foot_rate_hz > 0 and head_rate_hz > 0):
            raise ConfigError(
                f"IMU rates must be positive, got foot {foot_rate_hz} Hz and head {head_rate_hz} Hz"
            )
        self.p = params or WalkerGaitParams()
        self.foot_rate_hz = float(foot_rate_hz)
        self.head_rate_hz = float(head_rate_hz)
        self._rng = np.random.default_rng(seed)
        self._foot_imu = ImuSynth(
            foot_spec,
            foot_rate_hz,
            seed * 7919 + 1,
            "foot_imu",
            mag_field_enu_t,
            disturbances,
            noise,
        )
        self._head_imu = ImuSynth(
            head_spec,
            head_rate_hz,
            seed * 7919 + 2,
            "head_imu",
            mag_field_enu_t,
            disturbances,
            noise,
        )
        x, y, yaw = (float(v) for v in start_pose)
        self.t_s = 0.0
        self._x, self._y, self._yaw = x, y, yaw
        self._vf = self._vl = self._w = 0.0  # body-frame velocity, turn rate
        self._af = self._al = 0.0  # body-frame acceleration (for the head)
        self._head_rel = 0.0
        self._phase = 0.0  # gait cycle phase (cycles), for bobbing
        self._cmd = (0.0, 0.0, 0.0, 0.0)  # speed, turn, head yaw rate, direction
        self._t_cycle = 2.0 / self.p.cadence_steps_hz
        fx, fy = self._nominal_foot(x, y, yaw)
        self._fx, self._fy, self._fz, self._fyaw = fx, fy, 0.0, yaw
        self._swing: _Swing | None = None
        self._stance_start = -1e9
        self._n_steps = 0
        self._kf = 0
        self._kh = 0
        self._qf_prev: Quat = _qz(yaw)
        self._qh_prev: Quat = self._head_q()
        self._new_steps: list[StepTruth] = []
        self.steps: list[StepTruth] = []
        self.record_truth = record_truth
        self._truth_f: list[tuple[float, ...]] = []
        self._truth_h: list[tuple[float, ...]] = []

    # ---- public ---------------------------------------------------------------------------

    def advance(
        self,
        dt_s: float,
        speed_m_s: float,
        turn_rate_rad_s: float,
        head_yaw_rate_rad_s: float = 0.0,
        walk_direction_rad: float = 0.0,
    ) -> PersonStep:
        """Walk the commanded motion for dt_s; return the samples of that interval + truth.

        speed_m_s may be negative (= walking backward); walk_direction_rad turns the walking
        direction relative to the heading (pi/2: side step to the left, -pi/2: to the right).
        """
        if not (dt_s >= 0.0 and math.isfinite(dt_s)):
            raise InputError(f"dt_s must be a finite non-negative number, got {dt_s}")
        for name, v in (
            ("speed_m_s", speed_m_s),
            ("turn_rate_rad_s", turn_rate_rad_s),
            ("head_yaw_rate_rad_s", head_yaw_rate_rad_s),
            ("walk_direction_rad", walk_direction_rad),
        ):
            if not math.isfinite(v):
                raise InputError(f"{name} must be finite, got {v}")
        self._cmd = (
            float(speed_m_s),
            float(turn_rate_rad_s),
            float(head_yaw_rate_rad_s),
            float(walk_direction_rad),
        )
        t_end = self.t_s + dt_s
        foot: list[ImuSample] = []
        head: list[ImuSample] = []
        self._new_steps = []
        while True:
            tf = (self._kf + 1) / self.foot_rate_hz
            th = (self._kh + 1) / self.head_rate_hz
            t_next = min(tf, th)
            if t_next > t_end + 1e-9:
                break
            self._body_to(t_next)
            if tf <= t_next + 1e-12:
                self._kf += 1
                foot.append(self._foot_sample(t_next))
            if th <= t_next + 1e-12:
                self._kh += 1
                head.append(self._head_sample(t_next))
        self._body_to(t_end)
        qh = self._head_q()
        return PersonStep(
            t_s=self.t_s,
            foot=foot,
            head=head,
            T_map_base=np.array([self._x, self._y, wrap_angle(self._yaw)]),
            q_map_head=np.array(qh),
            head_yaw_rel_body_rad=self._head_rel,
            in_stance=self._swing is None,
            foot_xyz_m=np.array([self._fx, self._fy, self._fz]),
            foot_yaw_rad=wrap_angle(self._fyaw),
            steps=list(self._new_steps),
        )

    @property
    def T_map_base(self) -> FloatArray:
        return np.array([self._x, self._y, wrap_angle(self._yaw)])

    def truth_arrays(self) -> dict[str, FloatArray]:
        """Recorded truth (record_truth=True): per foot sample and per head sample."""
        f = np.array(self._truth_f, dtype=float).reshape(-1, 13)
        h = np.array(self._truth_h, dtype=float).reshape(-1, 6)
        return {
            "t_foot_s": f[:, 0],
            "body_pose": f[:, 1:4],
            "foot_xyz_m": f[:, 4:7],
            "foot_q": f[:, 7:11],
            "in_stance": f[:, 11],
            "foot_yaw_rad": f[:, 12],
            "t_head_s": h[:, 0],
            "head_q": h[:, 1:5],
            "head_yaw_rel_body_rad": h[:, 5],
        }

    # ---- body -------------------------------------------------------------------------------

    def _body_to(self, t: float) -> None:
        """Integrate the body (lagged command) from self.t_s to t."""
        h = t - self.t_s
        if h <= 0.0:
            return
        p = self.p
        speed, turn, head_rate, direction = self._cmd
        tf = speed * math.cos(direction)
        tl = speed * math.sin(direction)
        ks = 1.0 - math.exp(-h / p.speed_lag_s)
        kw = 1.0 - math.exp(-h / p.turn_lag_s)
        vf0, vl0 = self._vf, self._vl
        self._vf += (tf - self._vf) * ks
        self._vl += (tl - self._vl) * ks
        self._af, self._al = (self._vf - vf0) / h, (self._vl - vl0) / h
        self._w += (turn - self._w) * kw
        yaw_mid = self._yaw + 0.5 * self._w * h
        c, s = math.cos(yaw_mid), math.sin(yaw_mid)
        self._x += (c * self._vf - s * self._vl) * h
        self._y += (s * self._vf + c * self._vl) * h
        self._yaw += self._w * h
        lim = p.head_yaw_limit_deg * DEG
        self._head_rel = min(lim, max(-lim, self._head_rel + head_rate * h))
        if self._swing is not None or self._moving():
            self._phase += h / self._t_cycle
        self.t_s = t

    def _moving(self) -> bool:
        speed, turn, _, _ = self._cmd
        return abs(speed) > self.p.move_threshold_m_s or abs(turn) > self.p.turn_threshold_rad_s

    def _nominal_foot(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        lat = self.p.foot_lateral_m
        return (x - math.sin(yaw) * lat, y + math.cos(yaw) * lat)

    def _predict_body(self, horizon_s: float) -> tuple[float, float, float]:
        """The body pose after horizon_s under the current command (lag model, 20 steps)."""
        p = self.p
        speed, turn, _, direction = self._cmd
        tf, tl = speed * math.cos(direction), speed * math.sin(direction)
        x, y, yaw, vf, vl, w = self._x, self._y, self._yaw, self._vf, self._vl, self._w
        h = horizon_s / 20.0
        ks = 1.0 - math.exp(-h / p.speed_lag_s)
        kw = 1.0 - math.exp(-h / p.turn_lag_s)
        for _ in range(20):
            vf += (tf - vf) * ks
            vl += (tl - vl) * ks
            w += (turn - w) * kw
            ym = yaw + 0.5 * w * h
            x += (math.cos(ym) * vf - math.sin(ym) * vl) * h
            y += (math.sin(ym) * vf + math.cos(ym) * vl) * h
            yaw += w * h
        return x, y, yaw

    # ---- foot ---------------------------------------------------------------------------------

    def _stance_s(self) -> float:
        return self.p.stance_fraction * self._t_cycle

    def _swing_s(self) -> float:
        return (1.0 - self.p.stance_fraction) * self._t_cycle

    def _needs_step(self) -> bool:
        if self._moving():
            return True
        nx, ny = self._nominal_foot(*self._predict_body(3.0 * self.p.speed_lag_s))
        off = math.hypot(nx - self._fx, ny - self._fy)
        dyaw = abs(wrap_angle(self._yaw - self._fyaw))
        return off > self.p.foot_tolerance_m or dyaw > self.p.foot_yaw_tolerance_deg * DEG

    def _start_swing(self, t: float) -> None:
        p = self.p
        j = p.jitter
        T = self._swing_s() * (1.0 + j * float(self._rng.uniform(-0.5, 0.5)))
        horizon = T + 0.5 * self._stance_s() if self._moving() else T + 3.0 * p.speed_lag_s
        bx, by, byaw = self._predict_body(horizon)
        x1, y1 = self._nominal_foot(bx, by, byaw)
        dx, dy = x1 - self._fx, y1 - self._fy
        dyaw = wrap_angle(byaw - self._fyaw)
        c, s = math.cos(self._fyaw), math.sin(self._fyaw)
        df, dl = c * dx + s * dy, -s * dx + c * dy  # in the foot's heading frame
        n = math.hypot(df, dl)
        if n < p.in_place_threshold_m:
            label, uf, ul, tilt = "in_place", 1.0, 0.0, p.in_place_tilt_deg
        else:
            uf, ul = df / n, dl / n
            if abs(df) >= abs(dl):
                label, tilt = (
                    ("forward", p.toe_off_tilt_deg) if df > 0 else ("backward", p.back_tilt_deg)
                )
            else:
                label, tilt = ("left" if dl > 0 else "right"), p.side_tilt_deg
        tilt *= 1.0 + j * float(self._rng.uniform(-1.0, 1.0))
        # Peak of sin^2 cos is 2/(3 sqrt 3) at tan^2(pi s) = 2.
        amp = tilt * DEG / (2.0 / (3.0 * math.sqrt(3.0)))
        step = StepTruth(
            self._n_steps,
            t,
            t + T,
            (self._fx, self._fy),
            (x1, y1),
            self._fyaw,
            self._fyaw + dyaw,
            (df, dl),
            label,
        )
        self._n_steps += 1
        clearance = p.clearance_m * (1.0 + j * float(self._rng.uniform(-1.0, 1.0)))
        # Tilt axis e_z x d = (-d_l, d_f) in the foot's heading frame.
        self._swing = _Swing(
            t, T, self._fx, self._fy, dx, dy, self._fyaw, dyaw, -ul, uf, amp, clearance, step
        )

    def _land(self) -> None:
        sw = self._swing
        assert sw is not None
        self._fx, self._fy, self._fz = sw.x0 + sw.dx, sw.y0 + sw.dy, 0.0
        self._fyaw = sw.yaw0 + sw.dyaw
        self._stance_start = sw.t0 + sw.T
        self.steps.append(sw.step)
        self._new_steps.append(sw.step)
        self._swing = None

    def _foot_pose(self, t: float) -> tuple[Quat, Vec3]:
        """Orientation and linear acceleration (ENU) of the foot at t; updates its position."""
        sw = self._swing
        if sw is None:
            return _qz(self._fyaw), (0.0, 0.0, 0.0)
        s = (t - sw.t0) / sw.T
        # translation runs on u in [0, 1] over the middle of the swing: the tilt starts
        # before it (heel-off) and ends after it (foot-flat)
        lead = self.p.tilt_lead
        Tu = sw.T * (1.0 - 2.0 * lead)
        u = min(1.0, max(0.0, (s - lead) / (1.0 - 2.0 * lead)))
        u2, u3 = u * u, u * u * u
        hs = u3 * (10.0 - 15.0 * u + 6.0 * u2)  # min-jerk position
        hdd = (60.0 * u - 180.0 * u2 + 120.0 * u3) / (Tu * Tu)  # its second derivative
        zs = 64.0 * u3 * (1.0 - u) ** 3
        zdd = 64.0 * (6.0 * u - 36.0 * u2 + 60.0 * u3 - 30.0 * u2 * u2) / (Tu * Tu)
        self._fx, self._fy = sw.x0 + sw.dx * hs, sw.y0 + sw.dy * hs
        self._fz = sw.clearance * zs
        self._fyaw = sw.yaw0 + sw.dyaw * hs
        sp, cp = math.sin(math.pi * s), math.cos(math.pi * s)
        th = sw.amp * sp * sp * cp
        st = math.sin(0.5 * th)
        q = quat_mul(_qz(self._fyaw), (math.cos(0.5 * th), sw.ax * st, sw.ay * st, 0.0))
        return q, (sw.dx * hdd, sw.dy * hdd, sw.clearance * zdd)

    def _foot_sample(self, t: float) -> ImuSample:
        if self._swing is not None and t >= self._swing.t0 + self._swing.T:
            self._land()
        if (
            self._swing is None
            and t - self._stance_start >= self._stance_s()
            and self._needs_step()
        ):
            self._start_swing(t)
        q, a = self._foot_pose(t)
        w = _rate(self._qf_prev, q, 1.0 / self.foot_rate_hz)
        self._qf_prev = q
        if self.record_truth:
            self._truth_f.append(
                (
                    t,
                    self._x,
                    self._y,
                    wrap_angle(self._yaw),
                    self._fx,
                    self._fy,
                    self._fz,
                    *q,
                    float(self._swing is None),
                    self._fyaw,
                )
            )
        return self._foot_imu.sample(t, q, w, a, (self._fx, self._fy))

    # ---- head ---------------------------------------------------------------------------------

    def _walk_scale(self) -> float:
        return min(1.5, math.hypot(self._vf, self._vl) / 1.2)

    def _head_q(self) -> Quat:
        p = self.p
        k = self._walk_scale()
        ph = 2.0 * math.pi * self._phase
        pitch = k * p.bob_pitch_deg * DEG * math.sin(2.0 * ph)
        roll = k * p.sway_roll_deg * DEG * math.sin(ph)
        yaw = self._yaw + self._head_rel
        qy = (math.cos(0.5 * pitch), 0.0, math.sin(0.5 * pitch), 0.0)
        qx = (math.cos(0.5 * roll), math.sin(0.5 * roll), 0.0, 0.0)
        return quat_mul(quat_mul(_qz(yaw), qy), qx)

    def _head_sample(self, t: float) -> ImuSample:
        p = self.p
        q = self._head_q()
        w = _rate(self._qh_prev, q, 1.0 / self.head_rate_hz)
        self._qh_prev = q
        # Body acceleration (tangential + centripetal) plus the vertical bob.
        af, al = self._af - self._w * self._vl, self._al + self._w * self._vf
        c, s = math.cos(self._yaw), math.sin(self._yaw)
        wb = 4.0 * math.pi / self._t_cycle
        az = (
            -self._walk_scale()
            * p.bob_amplitude_m
            * wb
            * wb
            * math.cos(4.0 * math.pi * self._phase)
        )
        if self.record_truth:
            self._truth_h.append((t, *q, self._head_rel))
        return self._head_imu.sample(
            t, q, w, (c * af - s * al, s * af + c * al, az), (self._x, self._y)
        )
