"""LORD MicroStrain SensorConnect CSV (3DM-GX3/GX5) -> ImuLog in FLU and SI units.

Columns carry a device prefix (``inertial-6253.76535:scaledAccelX``): ``Time`` (s),
``scaledAccelX/Y/Z`` (g, sensor FRD: about -1 g on z when level and still, i.e.
the specific force), ``scaledGyroX/Y/Z`` (rad/s, FRD), ``scaledMagX/Y/Z`` (gauss,
FRD, optional) and the device's own ``roll``, ``pitch``, ``yaw`` (rad, FRD in
NED, optional).  Converted at the edge (docs/conventions.md): body vectors
FRD -> FLU are (x, -y, -z); g -> m/s^2 x 9.80665; gauss -> tesla x 1e-4; the
device's orientation becomes q_enu_flu = q_P q_ned_frd q_D, where q_P (180 deg
about (1, 1, 0)/sqrt 2) maps NED to ENU and q_D (180 deg about x) FLU to FRD.

Ground truth: a ``.mat`` file beside the CSV (same stem) with ``GCP_meters``
(K x 2 footprint positions, m) at ``GCP_stride_numbers`` goes into
``meta['footprints_m']`` / ``meta['footprint_strides']``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from freewalk.core.messages import ImuSeries
from freewalk.errors import FormatError
from freewalk.geometry.quaternion import q_from_euler, q_mul
from freewalk.logs.imu_csv import (
    checked_timeline,
    count_saturated,
    read_table,
    require_columns,
)
from freewalk.logs.sources import ImuLog

G0_M_S2 = 9.80665
GAUSS_T = 1e-4
ACCEL_RANGE_G = 16.0  # 3DM-GX5-25 widest accelerometer range (datasheet: +-2..16 g)
# The gyro range is configurable (datasheet: +-75..900 deg/s); the shared GX5 walks clip at
# about 8.7-8.9 rad/s, i.e. the +-500 deg/s setting, so that is the limit counted here.
GYRO_RANGE_RAD_S = math.radians(500.0)
_H = math.sqrt(0.5)
Q_ENU_NED = np.array([0.0, _H, _H, 0.0])
Q_FRD_FLU = np.array([0.0, 1.0, 0.0, 0.0])


def _strip(name: str) -> str:
    """Drop the device prefix: 'inertial-6253.76535:scaledAccelX' -> 'scaledAccelX'."""
    return name.rsplit(":", 1)[-1].strip()


def sniff(head_text: str) -> bool:
    """A SensorConnect CSV: a header with Time and (prefixed) scaledAccelX columns."""
    first = head_text.splitlines()[0] if head_text else ""
    names = [_strip(c) for c in first.split(",")]
    return "Time" in names and "scaledAccelX" in names and "scaledGyroX" in names


def _frd_to_flu(x: np.ndarray) -> np.ndarray:
    return np.column_stack([x[:, 0], -x[:, 1], -x[:, 2]])


def quaternion_enu_flu_from_euler_ned_frd(rpy_rad: np.ndarray) -> np.ndarray:
    """The device's (roll, pitch, yaw) of FRD in NED -> [w, x, y, z] of FLU in ENU."""
    q_ned = np.array([q_from_euler(r, p, y) for r, p, y in rpy_rad]).reshape(-1, 4)
    q = q_mul(q_mul(Q_ENU_NED, q_ned), Q_FRD_FLU)
    return np.asarray(q * np.where(q[:, :1] < 0, -1.0, 1.0), dtype=float)


def read_footprints(mat_path: Path) -> dict[str, object]:
    """Footprints from the .mat beside the CSV (empty dict when there is none)."""
    if not mat_path.is_file():
        return {}
    import scipy.io

    try:
        m = scipy.io.loadmat(mat_path)
    except (ValueError, OSError, NotImplementedError) as exc:
        raise FormatError(f"cannot read the footprint file ({exc})", path=mat_path) from exc
    if "GCP_meters" not in m or "GCP_stride_numbers" not in m:
        raise FormatError("no GCP_meters / GCP_stride_numbers in the footprint file", path=mat_path)
    xy = np.asarray(m["GCP_meters"], dtype=float).reshape(-1, 2)
    k = np.asarray(m["GCP_stride_numbers"]).ravel().astype(np.int64)
    if k.shape[0] != xy.shape[0]:
        raise FormatError(
            f"{xy.shape[0]} footprints but {k.shape[0]} stride numbers", path=mat_path
        )
    out: dict[str, object] = {
        "footprints_m": xy,
        "footprint_strides": k,
        "footprints_file": str(mat_path),
    }
    if "numberOfStrides" in m:
        out["n_strides_truth"] = int(np.asarray(m["numberOfStrides"]).ravel()[0])
    return out


def read_sensorconnect(path: str | Path, topic: str | None = None) -> ImuLog:
    """Read a SensorConnect CSV (.csv or .csv.gz); ``topic`` is ignored (one device)."""
    p = Path(path)
    table = read_table(p)
    table.header = [_strip(h) for h in table.header]
    axes = ("X", "Y", "Z")
    need = ["Time", *[f"scaledAccel{a}" for a in axes], *[f"scaledGyro{a}" for a in axes]]
    require_columns(table.header, need, p)
    has_mag = all(f"scaledMag{a}" in table.header for a in axes)
    has_rpy = all(c in table.header for c in ("roll", "pitch", "yaw"))
    t = table.column("Time")
    acc = np.column_stack([table.column(f"scaledAccel{a}") for a in axes])
    gyr = np.column_stack([table.column(f"scaledGyro{a}") for a in axes])
    mag = np.column_stack([table.column(f"scaledMag{a}") for a in axes]) if has_mag else None
    vals = np.hstack([acc, gyr] + ([mag] if mag is not None else []))
    keep, counts, longest = checked_timeline(table, t, vals, p)
    t, acc, gyr = t[keep], acc[keep], gyr[keep]
    counts.update(
        saturated_accel=count_saturated(acc, ACCEL_RANGE_G),
        saturated_gyro=count_saturated(gyr, GYRO_RANGE_RAD_S),
    )
    quat = None
    if has_rpy:
        rpy = np.column_stack([table.column(c) for c in ("roll", "pitch", "yaw")])[keep]
        if np.all(np.isfinite(rpy)):
            quat = quaternion_enu_flu_from_euler_ned_frd(rpy)
    imu = ImuSeries(
        t_s=t,
        accel_m_s2=_frd_to_flu(acc) * G0_M_S2,
        gyro_rad_s=_frd_to_flu(gyr),
        mag_t=None if mag is None else _frd_to_flu(mag[keep]) * GAUSS_T,
        quaternion=quat,
        frame_id="foot_imu",
    )
    stem = p.name[: -len(".csv.gz")] if p.name.endswith(".csv.gz") else p.stem
    meta: dict[str, object] = {
        "counts": counts,
        "longest_step_s": longest,
        "rate_hz": imu.rate_hz,
        "device_frame": "FRD",
    }
    meta.update(read_footprints(p.with_name(stem + ".mat")))
    return ImuLog(imu=imu, source=str(p), format="sensorconnect", meta=meta)
