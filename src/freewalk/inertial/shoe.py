"""SHOE: the stance-hypothesis optimal (GLRT) zero-velocity detector (Skog et al. 2010).

Skog, Händel, Nilsson, Rantakokko, "Zero-velocity detection — an algorithm
evaluation", IEEE TBME 57(11), 2657-2666, 2010; the statistic as in OpenShoe's
``GLRT.m``.  Over a window of W samples

    T_k = 1/W sum_j ( |a_j - g abar / |abar||^2 / sigma_a^2 + |omega_j|^2 / sigma_w^2 )

with abar the window's mean specific force; the foot is still when T_k < gamma.
The statistic uses only norms and the direction of abar, so it is frame-free:
FRD and FLU give the same T (no sign to translate).

Defaults: OpenShoe's noise levels (sigma_a = 0.01 m/s^2, sigma_w = 0.1 deg/s),
W = 5 (pyshoe at 200 Hz) and gamma = 3e5 (OpenShoe forks' value); gamma is
sensor-dependent, so it is a parameter.  The batch detector centres the window
on each sample; the streaming detector uses the W most recent samples, so its
answer for sample k is the batch answer for sample k - W//2 (a delay of W//2).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from freewalk.core.messages import ImuSample, ImuSeries
from freewalk.core.types import BoolArray, FloatArray
from freewalk.errors import ConfigError


@dataclass(frozen=True)
class ShoeConfig:
    """Window (samples), noise levels and threshold of the GLRT (Skog 2010, eq. of T_k)."""

    window: int = 5
    sigma_a_m_s2: float = 0.01
    sigma_w_rad_s: float = float(np.radians(0.1))
    gamma: float = 3e5
    gravity_m_s2: float = 9.80665

    def validated(self) -> ShoeConfig:
        if self.window < 1 or self.sigma_a_m_s2 <= 0 or self.sigma_w_rad_s <= 0 or self.gamma <= 0:
            raise ConfigError(f"invalid SHOE parameters: {self}")
        return self


def _statistic(acc_w: FloatArray, gyr_w: FloatArray, c: ShoeConfig) -> FloatArray:
    """T for windows of shape (..., 3, W) (sliding_window_view layout)."""
    abar = acc_w.mean(axis=-1)
    u = abar / np.linalg.norm(abar, axis=-1, keepdims=True)
    da = acc_w - c.gravity_m_s2 * u[..., None]
    ta = np.sum(da * da, axis=(-2, -1)) / c.sigma_a_m_s2**2
    tw = np.sum(gyr_w * gyr_w, axis=(-2, -1)) / c.sigma_w_rad_s**2
    return np.asarray((ta + tw) / acc_w.shape[-1], dtype=float)


def shoe_statistic(imu: ImuSeries, config: ShoeConfig = ShoeConfig()) -> FloatArray:
    """T_k for every sample, with the window centred on it (edges padded)."""
    c = config.validated()
    n = len(imu)
    if n == 0:
        return np.zeros(0)
    lo = (c.window - 1) // 2
    hi = c.window - 1 - lo
    acc = np.pad(imu.accel_m_s2, ((lo, hi), (0, 0)), mode="edge")
    gyr = np.pad(imu.gyro_rad_s, ((lo, hi), (0, 0)), mode="edge")
    aw = sliding_window_view(acc, c.window, axis=0)
    gw = sliding_window_view(gyr, c.window, axis=0)
    return _statistic(aw, gw, c)


def detect_zero_velocity(imu: ImuSeries, config: ShoeConfig = ShoeConfig()) -> BoolArray:
    """Stance (zero-velocity) flags: T_k < gamma; NaN samples count as motion."""
    with np.errstate(invalid="ignore"):
        return np.asarray(shoe_statistic(imu, config) < config.gamma, dtype=bool)


class ShoeWindow:
    """T_k of the W most recent samples, in plain floats (the per-sample path of the
    streaming detectors: no numpy on 3-vectors).  The same sums as ``_statistic``:
    abar the window's mean, u = abar / |abar|, T = 1/W sum_j (|a_j - g u|^2 / sigma_a^2
    + |omega_j|^2 / sigma_w^2).  A NaN anywhere in the window gives NaN (motion)."""

    def __init__(self, config: ShoeConfig = ShoeConfig()) -> None:
        c = config.validated()
        self.config = c
        self._acc: deque[tuple[float, float, float]] = deque(maxlen=c.window)
        self._gyr2: deque[float] = deque(maxlen=c.window)
        self._ia = 1.0 / c.sigma_a_m_s2**2
        self._iw = 1.0 / c.sigma_w_rad_s**2

    def push(self, ax: float, ay: float, az: float, wx: float, wy: float, wz: float) -> float:
        acc = self._acc
        acc.append((ax, ay, az))
        self._gyr2.append(wx * wx + wy * wy + wz * wz)
        sx = sy = sz = 0.0
        for x, y, z in acc:
            sx += x
            sy += y
            sz += z
        n = len(acc)
        norm = math.sqrt(sx * sx + sy * sy + sz * sz)
        if not norm > 0.0:
            return math.nan
        k = self.config.gravity_m_s2 / norm
        ux, uy, uz = k * sx, k * sy, k * sz
        ta = 0.0
        for x, y, z in acc:
            dx, dy, dz = x - ux, y - uy, z - uz
            ta += dx * dx + dy * dy + dz * dz
        return (ta * self._ia + sum(self._gyr2) * self._iw) / n


class ShoeDetector:
    """Streaming SHOE: ``update(sample) -> bool`` over the W most recent samples."""

    def __init__(self, config: ShoeConfig = ShoeConfig()) -> None:
        self.config = config.validated()
        self._win = ShoeWindow(self.config)

    def update(self, sample: ImuSample) -> bool:
        ax, ay, az = sample.accel_m_s2.tolist()
        wx, wy, wz = sample.gyro_rad_s.tolist()
        return bool(self._win.push(ax, ay, az, wx, wy, wz) < self.config.gamma)
