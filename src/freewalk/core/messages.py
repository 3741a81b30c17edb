"""The two message types every source yields: LaserScan and ImuSample.

They follow sensor_msgs/LaserScan and sensor_msgs/Imu in ROS frames (REP 103):
body FLU, world ENU, angles counter-clockwise about +z; SI units; time in float
seconds from the source's own clock.  Ranges: +inf = no return, nan = invalid,
-inf = too close (REP 117).  ImuSeries is the column form of many ImuSamples for
batch algorithms.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from freewalk.core.types import FloatArray


@dataclass(frozen=True, slots=True, eq=False)
class LaserScan:
    """One sweep of a 2D laser scanner, in the frame ``frame_id`` (default ``laser``)."""

    t_s: float
    angle_min_rad: float
    angle_increment_rad: float
    ranges_m: FloatArray
    range_min_m: float = 0.1
    range_max_m: float = 30.0
    time_increment_s: float = 0.0
    scan_time_s: float = 0.025
    frame_id: str = "laser"

    @property
    def n_beams(self) -> int:
        return int(self.ranges_m.shape[0])

    @property
    def angle_max_rad(self) -> float:
        return self.angle_min_rad + self.angle_increment_rad * (self.n_beams - 1)

    def angles_rad(self) -> FloatArray:
        """The beam angles, counter-clockwise from the scanner's +x."""
        steps = np.arange(self.n_beams, dtype=float)
        return np.asarray(self.angle_min_rad + self.angle_increment_rad * steps, dtype=float)

    def valid_mask(self) -> NDArray[np.bool_]:
        """Beams with a real return inside [range_min, range_max]."""
        r = self.ranges_m
        with np.errstate(invalid="ignore"):
            return np.isfinite(r) & (r >= self.range_min_m) & (r <= self.range_max_m)

    def points_xy(self) -> FloatArray:
        """The valid returns as points (N, 2) in the scanner frame."""
        m = self.valid_mask()
        a = self.angles_rad()[m]
        r = self.ranges_m[m]
        return np.column_stack([r * np.cos(a), r * np.sin(a)])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LaserScan):
            return NotImplemented
        return (
            self.t_s == other.t_s
            and self.angle_min_rad == other.angle_min_rad
            and self.angle_increment_rad == other.angle_increment_rad
            and self.range_min_m == other.range_min_m
            and self.range_max_m == other.range_max_m
            and self.time_increment_s == other.time_increment_s
            and self.scan_time_s == other.scan_time_s
            and self.frame_id == other.frame_id
            and np.array_equal(self.ranges_m, other.ranges_m, equal_nan=True)
        )

    __hash__ = None  # type: ignore[assignment]


def _opt_equal(a: FloatArray | None, b: FloatArray | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return bool(np.array_equal(a, b, equal_nan=True))


@dataclass(frozen=True, slots=True, eq=False)
class ImuSample:
    """One IMU reading in the sensor's FLU frame.

    accel_m_s2 is the specific force (+g on the up axis at rest), gyro_rad_s the
    angular rate, mag_t the magnetic field in tesla (optional), quaternion the
    device's own orientation estimate [w, x, y, z] of the sensor in ENU (optional).
    """

    t_s: float
    accel_m_s2: FloatArray
    gyro_rad_s: FloatArray
    mag_t: FloatArray | None = None
    quaternion: FloatArray | None = None
    frame_id: str = "imu"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ImuSample):
            return NotImplemented
        return (
            self.t_s == other.t_s
            and self.frame_id == other.frame_id
            and np.array_equal(self.accel_m_s2, other.accel_m_s2, equal_nan=True)
            and np.array_equal(self.gyro_rad_s, other.gyro_rad_s, equal_nan=True)
            and _opt_equal(self.mag_t, other.mag_t)
            and _opt_equal(self.quaternion, other.quaternion)
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class ImuSeries:
    """Many IMU samples as columns: t_s (N,), accel/gyro (N, 3), mag (N, 3) or None."""

    t_s: FloatArray
    accel_m_s2: FloatArray
    gyro_rad_s: FloatArray
    mag_t: FloatArray | None = None
    quaternion: FloatArray | None = None
    frame_id: str = "imu"
    meta: dict[str, object] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def __iter__(self) -> Iterator[ImuSample]:
        for i in range(len(self)):
            yield self.sample(i)

    def sample(self, i: int) -> ImuSample:
        return ImuSample(
            t_s=float(self.t_s[i]),
            accel_m_s2=self.accel_m_s2[i],
            gyro_rad_s=self.gyro_rad_s[i],
            mag_t=None if self.mag_t is None else self.mag_t[i],
            quaternion=None if self.quaternion is None else self.quaternion[i],
            frame_id=self.frame_id,
        )

    @property
    def rate_hz(self) -> float:
        """The median sample rate."""
        if len(self) < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.t_s)))

    @staticmethod
    def from_samples(samples: Iterable[ImuSample]) -> ImuSeries:
        s = list(samples)
        if not s:
            z = np.zeros((0, 3))
            return ImuSeries(np.zeros(0), z, z.copy())
        has_mag = all(x.mag_t is not None for x in s)
        has_q = all(x.quaternion is not None for x in s)
        return ImuSeries(
            t_s=np.array([x.t_s for x in s]),
            accel_m_s2=np.array([x.accel_m_s2 for x in s]),
            gyro_rad_s=np.array([x.gyro_rad_s for x in s]),
            mag_t=np.array([x.mag_t for x in s]) if has_mag else None,
            quaternion=np.array([x.quaternion for x in s]) if has_q else None,
            frame_id=s[0].frame_id,
        )
