"""x-io CSV (NGIMU / x-IMU3 exports, as in xioTechnologies/Gait-Tracking) -> ImuLog (FLU, SI).

Columns: ``Time (s)``, ``Gyroscope X/Y/Z (deg/s)``, ``Accelerometer X/Y/Z (g)``,
and optionally ``Magnetometer X/Y/Z (uT)`` (ignored when absent).  The sensor
frame is right-handed with z up: a level, still sensor reads about +1 g on z,
which is already the specific force in our convention (no sign change on z).

The body axes were determined from the recording itself (``short_walk.csv``):
the swing's rotation is about sensor y (RMS 155 deg/s against 49 and 60 on x and
z), so y is the lateral axis and x the fore-aft one; dead reckoning the walk with
x forward puts every stride along +x of the foot's heading at that time, not
along -x, so the sensor axes are x forward, y left, z up: already FLU (checked
by ``tests/logs/test_imu_readers.py``).  Conversion: deg/s -> rad/s,
g -> m/s^2 x 9.80665, uT -> T x 1e-6.

Repeated timestamps (the Gait-Tracking file has 205 rows repeated verbatim) are
dropped and counted in ``meta['counts']``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freewalk.core.messages import ImuSeries
from freewalk.logs.imu_csv import (
    check_rate,
    checked_timeline,
    count_saturated,
    read_table,
    require_columns,
)
from freewalk.logs.sources import ImuLog

G0_M_S2 = 9.80665
ACCEL_RANGE_G = 16.0  # NGIMU datasheet: +-16 g
GYRO_RANGE_DEG_S = 2000.0  # NGIMU datasheet: +-2000 deg/s
GYRO = [f"Gyroscope {a} (deg/s)" for a in "XYZ"]
ACCEL = [f"Accelerometer {a} (g)" for a in "XYZ"]
MAG = [f"Magnetometer {a} (uT)" for a in "XYZ"]


def sniff(head_text: str) -> bool:
    """An x-io CSV: the first header cell is 'Time (s)' and gyro/accel columns follow."""
    first = head_text.splitlines()[0] if head_text else ""
    names = [c.strip() for c in first.split(",")]
    return bool(names) and names[0] == "Time (s)" and GYRO[0] in names and ACCEL[0] in names


def read_xio(path: str | Path, topic: str | None = None) -> ImuLog:
    """Read an x-io CSV (.csv or .csv.gz); ``topic`` is ignored (one device)."""
    p = Path(path)
    table = read_table(p)
    require_columns(table.header, ["Time (s)", *GYRO, *ACCEL], p)
    t = table.column("Time (s)")
    gyr = np.column_stack([table.column(c) for c in GYRO])
    acc = np.column_stack([table.column(c) for c in ACCEL])
    has_mag = all(c in table.header for c in MAG)
    mag = np.column_stack([table.column(c) for c in MAG]) if has_mag else None
    keep, counts, longest = checked_timeline(table, t, np.hstack([gyr, acc]), p)
    check_rate(t[keep], table.lines[keep], p)
    t, gyr, acc = t[keep], gyr[keep], acc[keep]
    counts.update(
        saturated_accel=count_saturated(acc, ACCEL_RANGE_G),
        saturated_gyro=count_saturated(gyr, GYRO_RANGE_DEG_S),
    )
    mag_t = None
    if mag is not None and np.all(np.isfinite(mag[keep])):
        mag_t = mag[keep] * 1e-6
    imu = ImuSeries(
        t_s=t,
        accel_m_s2=acc * G0_M_S2,
        gyro_rad_s=np.radians(gyr),
        mag_t=mag_t,
        frame_id="foot_imu",
    )
    meta: dict[str, object] = {
        "counts": counts,
        "longest_step_s": longest,
        "rate_hz": imu.rate_hz,
        "device_frame": "FLU",
    }
    return ImuLog(imu=imu, source=str(p), format="xio", meta=meta)
