"""IMU sensor models: true motion -> accelerometer, gyroscope, magnetometer samples (FLU).

A sensor at orientation ``q_enu_s`` (sensor FLU -> world ENU), angular rate ``omega_s``
(sensor frame) and linear acceleration ``a_enu`` reads

    accel = R^T (a_enu + g e_z) + b_a + n_a     specific force: +g on the up axis at rest
    gyro  = omega_s + b_g + n_g
    mag   = R^T (B_enu + B_disturbance(p)) + n_m

with white noise of the datasheet noise density (sigma per sample = density * sqrt(rate),
the usual continuous-to-discrete rule), a turn-on bias drawn once per seed, and an in-run
bias drift modelled as a first-order Gauss-Markov process whose steady deviation is the
datasheet's bias (in)stability.  Readings are clipped at the sensor's range.  Devices that
output their own orientation (the InertiaCube2+) also report ``quaternion`` = truth times
a slowly varying error of the datasheet's accuracy (a magnetic disturbance reaches the raw
magnetometer only, not this orientation output - a simplification).

Datasheet values: neither datasheet is in shared/reference, so every number below is
from recollection of the public MicroStrain 3DM-GX3-25 and InterSense InertiaCube2+
datasheets and is marked as an assumption; each is a parameter.

The per-sample path uses plain floats (``math``), not tiny numpy arrays: the closed-loop
walker synthesises ~300 samples per simulated second and must stay fast.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.core.messages import ImuSample
from freewalk.geometry.scalar import Quat, Vec3, quat_mul, quat_rotate_inv

G_M_S2 = 9.80665
DEG = math.pi / 180.0


@dataclass(frozen=True)
class ImuSpec:
    """Noise, bias and range of one IMU model (SI units)."""

    name: str
    accel_noise_m_s2_rthz: float
    accel_turn_on_bias_m_s2: float
    accel_bias_instability_m_s2: float
    accel_range_m_s2: float
    gyro_noise_rad_s_rthz: float
    gyro_turn_on_bias_rad_s: float
    gyro_bias_instability_rad_s: float
    gyro_range_rad_s: float
    mag_noise_t_rthz: float
    mag_range_t: float
    bias_correlation_s: float = 100.0
    outputs_orientation: bool = False
    orientation_tilt_error_rad: float = 0.0
    orientation_yaw_error_rad: float = 0.0
    orientation_error_correlation_s: float = 30.0


# MicroStrain 3DM-GX3-25 (foot).  [assumption: recollection of the datasheet, not in the
# references] accel +-5 g, 80 ug/sqrt(Hz), in-run bias stability 0.04 mg, turn-on bias
# ~2 mg; gyro 0.03 deg/s/sqrt(Hz), in-run bias stability 18 deg/h, turn-on bias 0.25 deg/s;
# mag +-2.5 G, 100 uG/sqrt(Hz).  Gyro range: the +-1200 deg/s option (the standard
# +-300 deg/s would clip a walking foot's swing; the dissertation does not say which).
GX3_25 = ImuSpec(
    name="MicroStrain 3DM-GX3-25",
    accel_noise_m_s2_rthz=80e-6 * G_M_S2,
    accel_turn_on_bias_m_s2=2e-3 * G_M_S2,
    accel_bias_instability_m_s2=0.04e-3 * G_M_S2,
    accel_range_m_s2=5.0 * G_M_S2,
    gyro_noise_rad_s_rthz=0.03 * DEG,
    gyro_turn_on_bias_rad_s=0.25 * DEG,
    gyro_bias_instability_rad_s=18.0 / 3600.0 * DEG,
    gyro_range_rad_s=1200.0 * DEG,
    mag_noise_t_rthz=100e-6 * 1e-4,
    mag_range_t=2.5e-4,
)

# InterSense InertiaCube2+ (head).  Orientation accuracy 1 deg yaw, 0.25 deg pitch/roll
# RMS, max angular rate 1200 deg/s, update up to 180 Hz [assumption: recollection of the
# datasheet].  Its raw-sensor noise is not published: the values below are assumptions
# of a MEMS unit of that era (accel 200 ug/sqrt(Hz), gyro 0.1 deg/s/sqrt(Hz)).
INERTIACUBE2_PLUS = ImuSpec(
    name="InterSense InertiaCube2+",
    accel_noise_m_s2_rthz=200e-6 * G_M_S2,
    accel_turn_on_bias_m_s2=5e-3 * G_M_S2,
    accel_bias_instability_m_s2=0.2e-3 * G_M_S2,
    accel_range_m_s2=6.0 * G_M_S2,
    gyro_noise_rad_s_rthz=0.1 * DEG,
    gyro_turn_on_bias_rad_s=0.5 * DEG,
    gyro_bias_instability_rad_s=50.0 / 3600.0 * DEG,
    gyro_range_rad_s=1200.0 * DEG,
    mag_noise_t_rthz=200e-6 * 1e-4,
    mag_range_t=5e-4,
    outputs_orientation=True,
    orientation_tilt_error_rad=0.25 * DEG,
    orientation_yaw_error_rad=1.0 * DEG,
)

# A mid-latitude Earth field in ENU (tesla): 22 uT north, 42 uT down (dip ~62 deg).
# [assumption: a representative value, not a site measurement]
EARTH_FIELD_ENU_T: Vec3 = (0.0, 22e-6, -42e-6)


@dataclass(frozen=True)
class MagneticDisturbance:
    """A local field (e.g. steel furniture) added with weight exp(-r^2 / radius^2)."""

    center_xy_m: tuple[float, float]
    radius_m: float
    field_enu_t: Vec3


def quat_small(rx: float, ry: float, rz: float) -> Quat:
    """exp of the rotation vector (rx, ry, rz), plain floats."""
    a = math.sqrt(rx * rx + ry * ry + rz * rz)
    if a < 1e-12:
        return (1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz)
    s = math.sin(0.5 * a) / a
    return (math.cos(0.5 * a), s * rx, s * ry, s * rz)


class _Normals:
    """A stream of standard normal draws, generated in blocks (fast scalar access)."""

    def __init__(self, rng: np.random.Generator, block: int = 8192) -> None:
        self._rng = rng
        self._block = block
        self._buf: list[float] = []
        self._i = 0

    def take(self, n: int) -> list[float]:
        if self._i + n > len(self._buf):
            self._buf = self._rng.standard_normal(self._block).tolist()
            self._i = 0
        out = self._buf[self._i : self._i + n]
        self._i += n
        return out


def _clip(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


class ImuSynth:
    """Turns true motion into one sensor's samples, sample by sample (see module docstring)."""

    def __init__(
        self,
        spec: ImuSpec,
        rate_hz: float,
        seed: int,
        frame_id: str,
        mag_field_enu_t: Vec3 = EARTH_FIELD_ENU_T,
        disturbances: tuple[MagneticDisturbance, ...] = (),
        noise: bool = True,
    ) -> None:
        self.spec = spec
        self.rate_hz = rate_hz
        self.frame_id = frame_id
        self.mag_field_enu_t = mag_field_enu_t
        self.disturbances = disturbances
        self._n = _Normals(np.random.default_rng(seed))
        k = 1.0 if noise else 0.0
        root = math.sqrt(rate_hz)
        self._sa = k * spec.accel_noise_m_s2_rthz * root
        self._sg = k * spec.gyro_noise_rad_s_rthz * root
        self._sm = k * spec.mag_noise_t_rthz * root
        dt = 1.0 / rate_hz
        self._phi = math.exp(-dt / spec.bias_correlation_s)
        drive = math.sqrt(1.0 - self._phi * self._phi)
        self._da = k * spec.accel_bias_instability_m_s2 * drive
        self._dg = k * spec.gyro_bias_instability_rad_s * drive
        # Turn-on bias (constant) plus the Gauss-Markov drift (starts at its steady spread).
        z = self._n.take(12)
        self._ba0 = [k * spec.accel_turn_on_bias_m_s2 * z[i] for i in range(3)]
        self._bg0 = [k * spec.gyro_turn_on_bias_rad_s * z[3 + i] for i in range(3)]
        self._ba = [k * spec.accel_bias_instability_m_s2 * z[6 + i] for i in range(3)]
        self._bg = [k * spec.gyro_bias_instability_rad_s * z[9 + i] for i in range(3)]
        # Orientation-output error (tilt x, tilt y, yaw), Gauss-Markov.
        self._oe = [0.0, 0.0, 0.0]
        self._ophi = math.exp(-dt / spec.orientation_error_correlation_s)
        od = math.sqrt(1.0 - self._ophi * self._ophi)
        self._osig = (
            k * spec.orientation_tilt_error_rad,
            k * spec.orientation_tilt_error_rad,
            k * spec.orientation_yaw_error_rad,
        )
        self._od = od
        if spec.outputs_orientation:
            z = self._n.take(3)
            self._oe = [self._osig[i] * z[i] for i in range(3)]

    def field_enu_t(self, x_m: float, y_m: float) -> Vec3:
        """Earth field plus the local disturbances at (x, y)."""
        bx, by, bz = self.mag_field_enu_t
        for d in self.disturbances:
            r2 = (x_m - d.center_xy_m[0]) ** 2 + (y_m - d.center_xy_m[1]) ** 2
            w = math.exp(-r2 / (d.radius_m * d.radius_m))
            bx += w * d.field_enu_t[0]
            by += w * d.field_enu_t[1]
            bz += w * d.field_enu_t[2]
        return (bx, by, bz)

    def sample(
        self, t_s: float, q_enu_s: Quat, omega_s: Vec3, a_enu: Vec3, xy_m: tuple[float, float]
    ) -> ImuSample:
        """One reading of the sensor at true orientation, rate, acceleration and position."""
        sp = self.spec
        z = self._n.take(15)
        # Bias drift: b_k = phi b_{k-1} + sigma sqrt(1 - phi^2) n.
        ba, bg = self._ba, self._bg
        for i in range(3):
            ba[i] = self._phi * ba[i] + self._da * z[9 + i]
            bg[i] = self._phi * bg[i] + self._dg * z[12 + i]
        # Specific force: R^T (a + g e_z).
        f = quat_rotate_inv(q_enu_s, (a_enu[0], a_enu[1], a_enu[2] + G_M_S2))
        accel = np.array(
            [
                _clip(f[i] + self._ba0[i] + ba[i] + self._sa * z[i], sp.accel_range_m_s2)
                for i in range(3)
            ]
        )
        gyro = np.array(
            [
                _clip(omega_s[i] + self._bg0[i] + bg[i] + self._sg * z[3 + i], sp.gyro_range_rad_s)
                for i in range(3)
            ]
        )
        m = quat_rotate_inv(q_enu_s, self.field_enu_t(xy_m[0], xy_m[1]))
        mag = np.array([_clip(m[i] + self._sm * z[6 + i], sp.mag_range_t) for i in range(3)])
        quat = None
        if sp.outputs_orientation:
            zo = self._n.take(3)
            oe = self._oe
            for i in range(3):
                oe[i] = self._ophi * oe[i] + self._osig[i] * self._od * zo[i]
            # The device's estimate: a small world-frame error rotation times the truth.
            qe = quat_mul(quat_small(oe[0], oe[1], oe[2]), q_enu_s)
            quat = np.array(qe if qe[0] >= 0.0 else tuple(-c for c in qe))
        return ImuSample(
            t_s=t_s,
            accel_m_s2=accel,
            gyro_rad_s=gyro,
            mag_t=mag,
            quaternion=quat,
            frame_id=self.frame_id,
        )
