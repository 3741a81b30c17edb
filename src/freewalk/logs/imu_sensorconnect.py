"""LORD MicroStrain SensorConnect CSV (3DM-GX3/GX5) -> ImuLog in FLU and SI units.

One reader serves both kinds of export SensorConnect writes.  Columns carry a
device prefix (``inertial-6253.76535:scaledAccelX``):

* **scaled** channels: ``Time`` (s), ``scaledAccelX/Y/Z`` (g, sensor FRD: about
  -1 g on z when level and still), ``scaledGyroX/Y/Z`` (rad/s, FRD),
  ``scaledMagX/Y/Z`` (gauss, FRD, optional) and the device's own ``roll``,
  ``pitch``, ``yaw`` (rad, FRD in NED, optional);
* **estimation-filter** channels (a newer device setup, ~250 Hz):
  ``estCompensatedAccelX/Y/Z`` (m/s^2, FRD, the same sign as the scaled channel:
  about -9.8 on z at rest), ``estAngularRateX/Y/Z`` (rad/s, FRD),
  ``estRoll/estPitch/estYaw`` (rad, optional), each followed by a ``:valid`` flag
  column.  A sample whose accelerometer or gyro flag is 0 is dropped and counted
  (``counts['invalid_samples']``); an orientation with any invalid flag is not
  used (``counts['invalid_orientation']``) rather than half-filled.

Converted at the edge (docs/conventions.md): body vectors
FRD -> FLU are (x, -y, -z); g -> m/s^2 x 9.80665; gauss -> tesla x 1e-4; the
device's orientation becomes q_enu_flu = q_P q_ned_frd q_D, where q_P (180 deg
about (1, 1, 0)/sqrt 2) maps NED to ENU and q_D (180 deg about x) FLU to FRD.

Ground truth: a ``.mat`` file beside the CSV (same stem) with ``GCP_meters``
(K x 2 footprint positions, m) at ``GCP_stride_numbers`` goes into
``meta['footprints_m']`` / ``meta['footprint_strides']``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from freewalk.core.messages import ImuSeries
from freewalk.errors import FormatError
from freewalk.geometry.quaternion import q_from_euler, q_mul
from freewalk.logs.imu_csv import (
    Table,
    check_rate,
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


AXES = ("X", "Y", "Z")


@dataclass(frozen=True)
class Channels:
    """The column names of one kind of SensorConnect export and its accelerometer unit."""

    kind: str
    accel: tuple[str, ...]
    gyro: tuple[str, ...]
    mag: tuple[str, ...]
    rpy: tuple[str, ...]
    accel_to_m_s2: float


SCALED = Channels(
    "scaled",
    tuple(f"scaledAccel{a}" for a in AXES),
    tuple(f"scaledGyro{a}" for a in AXES),
    tuple(f"scaledMag{a}" for a in AXES),
    ("roll", "pitch", "yaw"),
    G0_M_S2,
)
ESTIMATED = Channels(
    "estimated",
    tuple(f"estCompensatedAccel{a}" for a in AXES),
    tuple(f"estAngularRate{a}" for a in AXES),
    (),
    ("estRoll", "estPitch", "estYaw"),
    1.0,
)


def _strip(name: str) -> str:
    """Drop the device prefix: 'inertial-6253.76535:scaledAccelX' -> 'scaledAccelX'.

    A flag column keeps its suffix: '...:estAngularRateX:valid' -> 'estAngularRateX:valid'.
    """
    parts = name.strip().split(":")
    if len(parts) >= 2 and parts[-1] == "valid":
        return f"{parts[-2].strip()}:valid"
    return parts[-1].strip()


def channels_of(names: list[str]) -> Channels | None:
    """Which export a (stripped) header is: scaled, estimation-filter, or neither."""
    for ch in (SCALED, ESTIMATED):
        if "Time" in names and ch.accel[0] in names and ch.gyro[0] in names:
            return ch
    return None


def sniff(head_text: str) -> bool:
    """A SensorConnect CSV: Time plus (prefixed) scaled or estimation-filter IMU columns."""
    first = head_text.splitlines()[0] if head_text else ""
    return channels_of([_strip(c) for c in first.split(",")]) is not None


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


def _valid(table: Table, names: tuple[str, ...]) -> np.ndarray:
    """Rows whose ``:valid`` flags (where the export has them) are all 1."""
    ok = np.ones(table.data.shape[0], dtype=bool)
    for n in names:
        if f"{n}:valid" in table.header:
            ok &= table.column(f"{n}:valid") == 1.0
    return ok


def read_sensorconnect(path: str | Path, topic: str | None = None) -> ImuLog:
    """Read a SensorConnect CSV (.csv or .csv.gz); ``topic`` is ignored (one device)."""
    p = Path(path)
    table = read_table(p)
    table.header = [_strip(h) for h in table.header]
    ch = channels_of(table.header) or SCALED  # neither: the missing-column error names SCALED's
    require_columns(table.header, ["Time", *ch.accel, *ch.gyro], p)
    has_mag = bool(ch.mag) and all(c in table.header for c in ch.mag)
    has_rpy = all(c in table.header for c in ch.rpy)
    # the device's own flags: a sample with an invalid accel or gyro is dropped and counted
    valid = _valid(table, ch.accel + ch.gyro)
    t = table.column("Time")
    acc = np.column_stack([table.column(c) for c in ch.accel])  # file units until cleaned
    gyr = np.column_stack([table.column(c) for c in ch.gyro])
    mag = np.column_stack([table.column(c) for c in ch.mag]) if has_mag else None
    vals = np.hstack([acc, gyr] + ([mag] if mag is not None else []))
    vals[~valid] = np.nan  # dropped with the NaN rows, but counted apart
    keep, counts, longest = checked_timeline(table, t, vals, p)
    counts["invalid_samples"] = int((~valid).sum())
    counts["nan_rows"] -= counts["invalid_samples"]
    check_rate(t[keep], table.lines[keep], p)
    t, acc, gyr = t[keep], acc[keep] * ch.accel_to_m_s2, gyr[keep]
    counts.update(
        saturated_accel=count_saturated(acc, ACCEL_RANGE_G * G0_M_S2),
        saturated_gyro=count_saturated(gyr, GYRO_RANGE_RAD_S),
    )
    quat = None
    if has_rpy:
        rpy = np.column_stack([table.column(c) for c in ch.rpy])[keep]
        rpy_ok = _valid(table, ch.rpy)[keep]
        counts["invalid_orientation"] = int((~rpy_ok).sum())
        if np.all(np.isfinite(rpy)) and np.all(rpy_ok):
            quat = quaternion_enu_flu_from_euler_ned_frd(rpy)
    imu = ImuSeries(
        t_s=t,
        accel_m_s2=_frd_to_flu(acc),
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
        "channels": ch.kind,
    }
    meta.update(read_footprints(p.with_name(stem + ".mat")))
    return ImuLog(imu=imu, source=str(p), format="sensorconnect", meta=meta)
