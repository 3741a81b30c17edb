"""The zero-velocity-aided error-state Kalman filter of OpenShoe / PyShoe, in our frames.

References: J.-O. Nilsson, I. Skog, P. Händel, K. V. S. Hari, "Foot-mounted INS for
everybody -- an open-source embedded implementation", IEEE/ION PLANS 2012 (OpenShoe);
B. Wagstaff, V. Peretroukhin, J. Kelly, "Improving foot-mounted inertial navigation
through real-time motion classification", IPIN 2017 (PyShoe, ``ins_tools/INS.py``);
I. Skog, P. Händel, J.-O. Nilsson, J. Rantakokko, "Zero-velocity detection -- an
algorithm evaluation", IEEE TBME 57(11), 2010 (the detectors feeding it).

**Frames.**  Body FLU, navigation frame level ENU (z up), accelerometer = specific
force (+g on the up axis at rest).  OpenShoe works in NED with the sensor's FRD
axes; every equation below keeps its form, only gravity's sign moves (eq. 2).

**Nominal state** x = (p, v, q, b_a, b_g), propagated with the bias-corrected
measurements f = f_m - b_a, w = w_m - b_g:

    q_k = q_{k-1} (x) exp(w dt / 2)                        (1) attitude, body -> ENU
    a   = R(q_k) f - (0, 0, g)                             (2) world acceleration
    v_k = v_{k-1} + a dt                                   (3)
    p_k = p_{k-1} + v_{k-1} dt + a dt^2 / 2                (4)

**Error state** dx = (dp, dv, dth, db_a, db_g) (15), with the attitude error in the
world frame, R_true = (I + [dth]x) R.  Linearising (1)-(4) (Nilsson 2012, eq. 5):

    d(dp)/dt  = dv
    d(dv)/dt  = -[R f]x dth - R db_a - R n_a               (5)
    d(dth)/dt = -R db_g - R n_g
    d(db)/dt  = n_b   (random walks)

discretised as Phi = I + F dt, and Q_d = diag(sigma_a^2 dt^2, sigma_g^2 dt^2,
sigma_ba^2 dt, sigma_bg^2 dt) (the noise is isotropic, so R n R^T has the same
covariance as n and needs no rotation).  P_k = Phi P Phi^T + Q_d.              (6)

**Measurements.**  In stance (the detector's flag) the velocity is zero (ZUPT),
z = 0 - v = H dx + n with H = [0 I 0 0 0] and sigma_zupt (OpenShoe: 0.01 m/s).
Optionally (``zaru``) a still foot also turns at zero rate (zero-angular-rate
update, ZARU): z = w_m - b_g with H = [0 0 0 0 I], only when |w_m - b_g| <
``zaru_max_rad_s`` (a stance foot rolls heel to toe, which is not zero rate).
The Kalman update K = P H^T (H P H^T + R)^-1, dx = K z, P = (I - K H) P  (7)
is followed by injection: p += dp, v += dv, q = exp(dth) (x) q, b += db, and dx
is reset to zero.  Yaw is unobservable from ZUPTs: it drifts with the gyro bias
about z, as in every foot-INS without a heading aid.

**Initialisation.**  Roll and pitch level the mean specific force of the first
``init_s`` seconds (yaw 0; or q0 when given); g is that mean's norm unless
``gravity_m_s2`` is set (it absorbs an accelerometer scale error, as in the
strapdown).  Defaults: OpenShoe/PyShoe's process noise (0.5 m/s^2, 0.5 deg/s)
and ZUPT noise (0.01 m/s); bias random walks are ours (small: biases are nearly
constant over a walk).

``ZuptEskf.step`` runs one sample (the streaming form); ``eskf_navigate`` runs a
series and returns the same ``ZuptResult`` as the strapdown with per-swing de-drift
(``strapdown.zupt_navigate``), so either can feed ``track`` and the runtime.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.core.messages import ImuSeries
from freewalk.core.types import BoolArray, FloatArray
from freewalk.errors import ConfigError
from freewalk.geometry.quaternion import q_from_euler
from freewalk.geometry.scalar import quat_mul
from freewalk.inertial.strapdown import ZuptResult, zupt_result


@dataclass(frozen=True)
class EskfConfig:
    """Noise densities and switches of the ZUPT error-state filter (OpenShoe / PyShoe values)."""

    sigma_acc_m_s2: float = 0.5  # process noise, PyShoe INS.py sigma_acc
    sigma_gyro_rad_s: float = math.radians(0.5)  # PyShoe sigma_gyro
    sigma_acc_bias_m_s3: float = 1e-4  # ours: random walk of the accelerometer bias
    sigma_gyro_bias_rad_s2: float = 1e-5  # ours: random walk of the gyro bias
    sigma_zupt_m_s: float = 0.01  # ZUPT measurement noise, OpenShoe sigma_vel
    zaru: bool = False  # zero-angular-rate updates in stance
    sigma_zaru_rad_s: float = math.radians(0.1)
    zaru_max_rad_s: float = 0.05
    init_p_m: float = 1e-5  # initial standard deviations (PyShoe init)
    init_v_m_s: float = 1e-5
    init_att_rad: float = math.radians(0.1)
    init_acc_bias_m_s2: float = 0.05
    init_gyro_bias_rad_s: float = math.radians(0.2)
    gravity_m_s2: float | None = None  # None: |mean specific force| over init_s
    init_s: float = 0.1
    max_dt_s: float = 0.1  # longer steps are integrated as this long and counted

    def validated(self) -> EskfConfig:
        pos = [
            self.sigma_acc_m_s2,
            self.sigma_gyro_rad_s,
            self.sigma_zupt_m_s,
            self.sigma_zaru_rad_s,
            self.init_s,
            self.max_dt_s,
        ]
        if not all(x > 0 for x in pos) or self.sigma_acc_bias_m_s3 < 0:
            raise ConfigError(f"EskfConfig noise levels and times must be > 0: {self}")
        if self.gravity_m_s2 is not None and not 5.0 < self.gravity_m_s2 < 15.0:
            raise ConfigError(f"gravity_m_s2 {self.gravity_m_s2} is not a plausible g")
        return self


def _inv3_sym(
    s00: float, s01: float, s02: float, s11: float, s12: float, s22: float
) -> list[list[float]]:
    """The inverse of a symmetric positive definite 3 x 3 matrix (cofactors, plain floats:
    np.linalg.inv costs several microseconds on a 3 x 3)."""
    c00 = s11 * s22 - s12 * s12
    c01 = s02 * s12 - s01 * s22
    c02 = s01 * s12 - s02 * s11
    det = s00 * c00 + s01 * c01 + s02 * c02
    if not det > 0.0:
        raise ConfigError(f"the innovation covariance is not positive definite (det {det})")
    k = 1.0 / det
    c11 = s00 * s22 - s02 * s02
    c12 = s01 * s02 - s00 * s12
    c22 = s00 * s11 - s01 * s01
    return [
        [k * c00, k * c01, k * c02],
        [k * c01, k * c11, k * c12],
        [k * c02, k * c12, k * c22],
    ]


def level_quaternion(accel_m_s2: FloatArray) -> FloatArray:
    """Roll and pitch that put a (FLU) specific force on +z of ENU, yaw 0."""
    ax, ay, az = (float(c) for c in accel_m_s2)
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if not n > 0:
        raise ConfigError("cannot level on a zero or NaN specific force")
    pitch = math.asin(max(-1.0, min(1.0, -ax / n)))
    roll = math.atan2(ay, az)
    return np.asarray(q_from_euler(roll, pitch, 0.0), dtype=float)


# the entries of Phi = I + F dt that change from sample to sample (eq. 5-6), row-major in
# the flat 15 x 15: -[dt R f]x in the velocity / attitude block (6 off-diagonal entries),
# then -dt R in the velocity / accelerometer-bias block and in the attitude / gyro-bias block
_SKEW = [(3, 7), (3, 8), (4, 6), (4, 8), (5, 6), (5, 7)]
_MDR = [(3 + i, 9 + j) for i in range(3) for j in range(3)]
_MDR += [(6 + i, 12 + j) for i in range(3) for j in range(3)]
_PHI_FLAT = np.array([15 * r + c for r, c in _SKEW + _MDR], dtype=np.intp)


class ZuptEskf:
    """Streaming ZUPT-aided ESKF: ``step(dt, f_m, w_m, stance)`` per sample (eq. 1-7).

    The nominal state lives in plain floats (``p``, ``v``, ``q``, ``b_a``, ``b_g`` are
    read as numpy copies); only the 15 x 15 covariance is numpy, with a fixed number of
    numpy calls per sample: Phi's 24 changing entries in one indexed store, two matmuls
    into preallocated buffers, Q_d on the diagonal.  The update inverts its 3 x 3
    innovation covariance in floats; a ZARU (3 more measurements with noise independent
    of the ZUPT's) is applied as a second, sequential 3 x 3 update, which equals the joint
    6 x 6 update for a block-diagonal R.
    """

    def __init__(self, q0: FloatArray, gravity_m_s2: float, config: EskfConfig = EskfConfig()):
        c = config.validated()
        self.config = c
        self.g = float(gravity_m_s2)
        qa = np.asarray(q0, dtype=float)
        qa = qa / np.linalg.norm(qa)
        w0, x0, y0, z0 = qa.tolist()
        self._q: tuple[float, float, float, float] = (w0, x0, y0, z0)
        self._pv = [0.0] * 6  # p (3), v (3)
        self._ba = [0.0, 0.0, 0.0]
        self._bg = [0.0, 0.0, 0.0]
        d0 = [c.init_p_m] * 3 + [c.init_v_m_s] * 3 + [c.init_att_rad] * 3
        d0 += [c.init_acc_bias_m_s2] * 3 + [c.init_gyro_bias_rad_s] * 3
        self.P = np.diag(np.square(d0))
        self._phi = np.eye(15)
        self._tmp = np.zeros((15, 15))
        self._tmp2 = np.zeros((15, 15))
        self._r_zupt = c.sigma_zupt_m_s**2
        self._r_zaru = c.sigma_zaru_rad_s**2
        self._zaru_max2 = c.zaru_max_rad_s**2
        self._dt_q = -1.0
        self._dt_phi = -1.0
        self._qd = np.zeros(15)
        # Q_d = diag(sigma_a^2 dt^2, sigma_g^2 dt^2, sigma_ba^2 dt, sigma_bg^2 dt) (eq. 6)
        self._q_dt2 = np.array(
            [0.0] * 3 + [c.sigma_acc_m_s2**2] * 3 + [c.sigma_gyro_rad_s**2] * 3 + [0.0] * 6
        )
        self._q_dt = np.array(
            [0.0] * 9 + [c.sigma_acc_bias_m_s3**2] * 3 + [c.sigma_gyro_bias_rad_s2**2] * 3
        )
        self._diag = np.arange(0, 225, 16)
        self.n_updates = 0

    # the nominal state, read as numpy copies
    @property
    def p(self) -> FloatArray:
        return np.array(self._pv[0:3])

    @property
    def v(self) -> FloatArray:
        return np.array(self._pv[3:6])

    @property
    def q(self) -> FloatArray:
        return np.array(self._q)

    @property
    def b_a(self) -> FloatArray:
        return np.array(self._ba)

    @property
    def b_g(self) -> FloatArray:
        return np.array(self._bg)

    def coast(self, dt: float) -> None:
        """A bad sample: hold the state, keep the clock (p += v dt)."""
        pv = self._pv
        pv[0] += pv[3] * dt
        pv[1] += pv[4] * dt
        pv[2] += pv[5] * dt

    def _process_noise(self, dt: float) -> FloatArray:
        if dt != self._dt_q:  # the discrete Q only changes with dt (eq. 6)
            self._qd = self._q_dt2 * (dt * dt) + self._q_dt * dt
            self._dt_q = dt
        return self._qd

    def step(self, dt: float, f_m: FloatArray, w_m: FloatArray, stance: bool) -> None:
        """Propagate one sample (eq. 1-6), then update when the foot is in stance (eq. 7)."""
        fx, fy, fz = f_m.tolist()
        wx, wy, wz = w_m.tolist()
        self.step_floats(dt, fx, fy, fz, wx, wy, wz, stance)

    def step_floats(
        self,
        dt: float,
        fx: float,
        fy: float,
        fz: float,
        wx: float,
        wy: float,
        wz: float,
        stance: bool,
    ) -> None:
        """``step`` on plain floats (the streaming path: no numpy on 3-vectors)."""
        ba, bg = self._ba, self._bg
        w_m = (wx, wy, wz)
        fx, fy, fz = fx - ba[0], fy - ba[1], fz - ba[2]
        wx, wy, wz = wx - bg[0], wy - bg[1], wz - bg[2]
        # (1) attitude
        rx, ry, rz = wx * dt, wy * dt, wz * dt
        ang = math.sqrt(rx * rx + ry * ry + rz * rz)
        if ang < 1e-12:
            dw, k = 1.0, 0.5
        else:
            dw, k = math.cos(0.5 * ang), math.sin(0.5 * ang) / ang
        w, x, y, z = quat_mul(self._q, (dw, k * rx, k * ry, k * rz))
        self._q = (w, x, y, z)
        # (2) world acceleration, R(q) f
        r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
        r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
        r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
        ax = r00 * fx + r01 * fy + r02 * fz
        ay = r10 * fx + r11 * fy + r12 * fz
        az = r20 * fx + r21 * fy + r22 * fz
        # (3)-(4) velocity and position
        pv = self._pv
        vx, vy, vz = pv[3], pv[4], pv[5]
        h = 0.5 * dt * dt
        azg = az - self.g
        self._pv = [
            pv[0] + vx * dt + h * ax,
            pv[1] + vy * dt + h * ay,
            pv[2] + vz * dt + h * azg,
            vx + ax * dt,
            vy + ay * dt,
            vz + azg * dt,
        ]
        # (5)-(6) error-state covariance: Phi = I + F dt, P = Phi P Phi^T + Q_d
        phi = self._phi
        if dt != self._dt_phi:
            phi[0, 3] = phi[1, 4] = phi[2, 5] = dt
            self._dt_phi = dt
        m = (-dt * r00, -dt * r01, -dt * r02, -dt * r10, -dt * r11)
        m2 = (-dt * r12, -dt * r20, -dt * r21, -dt * r22)
        phi.flat[_PHI_FLAT] = (
            dt * az,
            -dt * ay,
            -dt * az,
            dt * ax,
            dt * ay,
            -dt * ax,
            *m,
            *m2,
            *m,
            *m2,
        )
        np.matmul(phi, self.P, out=self._tmp)
        np.matmul(self._tmp, phi.T, out=self._tmp2)
        self._tmp2.flat[self._diag] += self._process_noise(dt)
        self.P, self._tmp2 = self._tmp2, self.P
        if stance:
            zaru = self.config.zaru and wx * wx + wy * wy + wz * wz < self._zaru_max2
            self._update(3, self._r_zupt, w_m)
            if zaru:
                self._update(12, self._r_zaru, w_m)

    def _update(self, i: int, r: float, w_m: tuple[float, float, float]) -> None:
        """(7) for H = [0 .. I .. 0] at state block i (3 rows, noise r each), then inject
        and reset.  i = 3: ZUPT, z = 0 - v; i = 12: ZARU, z = w_m - b_g (the bias as the
        ZUPT just corrected it: the sequential form of the joint update)."""
        P = self.P
        pht = P[:, i : i + 3]  # P H^T: three columns of P
        (s00, s01, s02), (_, s11, s12), (_, _, s22) = pht[i : i + 3].tolist()
        s_inv = _inv3_sym(s00 + r, s01, s02, s11 + r, s12, s22 + r)
        K = pht @ s_inv
        if i == 3:
            pv = self._pv
            res = (-pv[3], -pv[4], -pv[5])
        else:
            bg = self._bg
            res = (w_m[0] - bg[0], w_m[1] - bg[1], w_m[2] - bg[2])
        dx = (K @ res).tolist()
        np.matmul(K, pht.T, out=self._tmp)
        P -= self._tmp
        P += P.T
        P *= 0.5
        self._inject(dx)

    def _inject(self, dx: list[float]) -> None:
        pv = self._pv
        for j in range(6):
            pv[j] += dx[j]
        # q = exp(dth) (x) q, normalised
        rx, ry, rz = dx[6], dx[7], dx[8]
        a = math.sqrt(rx * rx + ry * ry + rz * rz)
        if a < 1e-12:
            e = (1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz)
        else:
            s = math.sin(0.5 * a) / a
            e = (math.cos(0.5 * a), s * rx, s * ry, s * rz)
        w, x, y, z = quat_mul(e, self._q)
        n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
        self._q = (w * n, x * n, y * n, z * n)
        ba, bg = self._ba, self._bg
        for j in range(3):
            ba[j] += dx[9 + j]
            bg[j] += dx[12 + j]
        self.n_updates += 1


def initial_state(
    imu: ImuSeries, config: EskfConfig, q0: FloatArray | None = None
) -> tuple[FloatArray, float]:
    """q0 (levelled on the first init_s seconds unless given) and g."""
    t = imu.t_s
    head = imu.accel_m_s2[t - t[0] <= config.init_s]
    head = head[np.all(np.isfinite(head), axis=1)]
    if not head.shape[0]:
        raise ConfigError("no finite accelerometer sample in the first init_s to level on")
    mean = head.mean(axis=0)
    g = config.gravity_m_s2 or float(np.linalg.norm(mean))
    q = level_quaternion(mean) if q0 is None else np.asarray(q0, dtype=float)
    return q, g


def eskf_navigate(
    imu: ImuSeries,
    stance: BoolArray,
    q: FloatArray | None = None,
    config: EskfConfig = EskfConfig(),
) -> ZuptResult:
    """Run the filter over a series; the same result type as ``strapdown.zupt_navigate``.

    ``q`` (N, 4), when given, only sets the initial attitude (its first row): the
    filter estimates its own.  The estimated attitude is in ``meta['q']`` and the
    final biases in ``meta['acc_bias_m_s2']`` / ``meta['gyro_bias_rad_s']``.
    """
    c = config.validated()
    n = len(imu)
    stance = np.asarray(stance, dtype=bool)
    if stance.shape != (n,):
        raise ValueError(f"stance {stance.shape} must match {n} samples")
    if n < 2:
        raise ConfigError(f"need at least 2 IMU samples, got {n}")
    q0, g = initial_state(imu, c, None if q is None else q[0])
    kf = ZuptEskf(q0, g, c)
    t = np.maximum.accumulate(imu.t_s)
    dt = np.diff(t)
    n_gaps = int(np.sum(dt > c.max_dt_s))
    dt = np.minimum(dt, c.max_dt_s)
    acc, gyr = imu.accel_m_s2, imu.gyro_rad_s
    finite = np.all(np.isfinite(acc), axis=1) & np.all(np.isfinite(gyr), axis=1)
    dts, st, ok = dt.tolist(), stance.tolist(), finite.tolist()
    acc_l, gyr_l = acc.tolist(), gyr.tolist()
    pv = [[0.0] * 6]
    qs = [kf._q]
    for k in range(1, n):
        if ok[k]:
            a, w = acc_l[k], gyr_l[k]
            kf.step_floats(dts[k - 1], a[0], a[1], a[2], w[0], w[1], w[2], st[k])
        else:  # a bad sample: hold the state, keep the clock
            kf.coast(dts[k - 1])
        pv.append(kf._pv[:])
        qs.append(kf._q)
    PV = np.array(pv)
    P, V, Q = PV[:, 0:3], PV[:, 3:6], np.array(qs)
    meta: dict[str, object] = {
        "n_gaps": n_gaps,
        "n_bad_samples": int((~finite).sum()),
        "q": Q,
        "acc_bias_m_s2": kf.b_a,
        "gyro_bias_rad_s": kf.b_g,
        "n_updates": kf.n_updates,
    }
    return zupt_result(t, P, V, stance, Q, g, meta)
