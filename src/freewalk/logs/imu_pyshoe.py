"""PyShoe Vicon-room walks (MATLAB .mat, one walk per file) -> ImuLog (FLU, SI) with mocap truth.

The files (Wagstaff, Peretroukhin, Kelly, PyShoe; re-annotated by
mtahakoroglu/gait-driven-inertial-navigation-dataset) hold, read with
``scipy.io.loadmat``:

* ``imu`` (N x 6): accelerometer x, y, z (m/s^2, about -9.8 on z when level and
  still) and gyroscope x, y, z (rad/s) of a VectorNav VN-100 on the shoe, 200 Hz;
* ``ts`` (1 x N, s);
* ``gt`` (N x 3, m): the motion-capture position of the foot at every sample;
* the dataset authors' figures: ``best_detector``, ``best_error`` (m) and
  ``trial_error`` (one per detector: shoe, ared, amvd, mbgtd, vicon), each at the
  threshold chosen per walk on that walk (an in-sample optimum).

Axes.  As stored, the IMU axes and the motion-capture frame differ in
handedness (data README).  Reading the accelerometer as (x, y, -z) and the gyro
as (-x, -y, z) -- the stored frame mirrored in z, under which the specific force
(a polar vector) flips z and the angular rate (an axial vector) flips the other
two -- gives a right-handed, z-up sensor frame whose dead-reckoned path matches
the motion capture with a proper rotation; the plain reading gives its mirror
image (checked in ``tests/logs/test_imu_pyshoe.py``).  Forward is sensor +x.

The truth goes into ``meta['truth_positions_m']`` (K x 3, one row per kept
sample), aligned with the samples the reader keeps: a sample with a non-finite
IMU value or time, or a repeated / backward time, is dropped with its truth row
and counted; a non-finite truth row is kept as NaN and counted
(``counts['truth_nan_rows']``), and evaluation skips it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freewalk.core.messages import ImuSeries
from freewalk.errors import FormatError
from freewalk.logs.imu_csv import (
    MAX_DROPPED_SHARE,
    check_rate,
    clean_timeline,
    count_gaps,
    count_saturated,
)
from freewalk.logs.sources import ImuLog

MAT_MAGIC = "MATLAB 5.0 MAT-file"
ACCEL_RANGE_M_S2 = 16 * 9.80665  # VN-100 datasheet: +-16 g
GYRO_RANGE_RAD_S = float(np.radians(2000.0))  # VN-100 datasheet: +-2000 deg/s
AUTHOR_DETECTORS = ("shoe", "ared", "amvd", "mbgtd", "vicon")
ACC_SIGN = np.array([1.0, 1.0, -1.0])
GYR_SIGN = np.array([-1.0, -1.0, 1.0])


def sniff(head_text: str) -> bool:
    """A MATLAB v5 file (the PyShoe walks are; the reader checks the variables)."""
    return head_text.startswith(MAT_MAGIC)


def _load(p: Path) -> dict[str, np.ndarray]:
    import scipy.io

    try:
        m = scipy.io.loadmat(p)
    except (ValueError, OSError, NotImplementedError, TypeError, IndexError, KeyError) as exc:
        raise FormatError(f"cannot read the MAT-file ({exc})", path=p) from exc
    missing = [k for k in ("imu", "ts", "gt") if k not in m]
    if missing:
        raise FormatError(
            f"not a PyShoe walk: no {', '.join(missing)} variable(s) in the MAT-file", path=p
        )
    return m


def _authors(m: dict[str, np.ndarray]) -> dict[str, object]:
    """The dataset authors' own per-walk figures (absent keys are left out)."""
    out: dict[str, object] = {}
    try:
        if "best_error" in m:
            out["authors_best_error_m"] = float(np.asarray(m["best_error"], dtype=float).ravel()[0])
        if "best_detector" in m:
            out["authors_best_detector"] = str(np.asarray(m["best_detector"]).ravel()[0]).strip()
        if "trial_error" in m:
            te = np.asarray(m["trial_error"], dtype=float).ravel()
            out["authors_trial_error_m"] = dict(zip(AUTHOR_DETECTORS, te.tolist(), strict=False))
    except (ValueError, TypeError, IndexError):
        return {}
    return out


def read_pyshoe(path: str | Path, topic: str | None = None) -> ImuLog:
    """Read one PyShoe Vicon walk; ``topic`` is ignored (one device)."""
    p = Path(path)
    m = _load(p)
    try:
        raw = np.asarray(m["imu"], dtype=float)
        t = np.asarray(m["ts"], dtype=float).ravel()
        gt = np.asarray(m["gt"], dtype=float)
    except (ValueError, TypeError) as exc:
        raise FormatError(f"non-numeric imu / ts / gt ({exc})", path=p) from exc
    n = t.shape[0]
    if raw.ndim != 2 or raw.shape != (n, 6):
        raise FormatError(f"imu is {raw.shape}, expected ({n}, 6) to match ts", path=p)
    if gt.ndim != 2 or gt.shape != (n, 3):
        raise FormatError(f"gt is {gt.shape}, expected ({n}, 3) to match ts", path=p)
    if n < 2:
        raise FormatError(f"only {n} samples", path=p)
    keep, counts = clean_timeline(t, raw)
    dropped = int((~keep).sum())
    if dropped > MAX_DROPPED_SHARE * n:
        raise FormatError(
            f"{dropped} of {n} samples are NaN or have repeated or backward times "
            f"(first at sample {int(np.flatnonzero(~keep)[0])})",
            path=p,
        )
    if int(keep.sum()) < 2:
        raise FormatError(f"{int(keep.sum())} usable IMU sample(s): at least 2 are needed", path=p)
    check_rate(t[keep], None, p)
    t, raw, gt = t[keep], raw[keep], gt[keep]
    gaps, longest = count_gaps(t)
    acc = raw[:, :3] * ACC_SIGN
    gyr = raw[:, 3:] * GYR_SIGN
    counts.update(
        gaps=gaps,
        truth_nan_rows=int((~np.all(np.isfinite(gt), axis=1)).sum()),
        saturated_accel=count_saturated(acc, ACCEL_RANGE_M_S2),
        saturated_gyro=count_saturated(gyr, GYRO_RANGE_RAD_S),
    )
    imu = ImuSeries(t_s=t, accel_m_s2=acc, gyro_rad_s=gyr, frame_id="foot_imu")
    meta: dict[str, object] = {
        "counts": counts,
        "longest_step_s": longest,
        "rate_hz": imu.rate_hz,
        "device_frame": "PyShoe stored (z mirrored)",
        "truth_positions_m": gt,
        "truth_frame": "vicon",
        **_authors(m),
    }
    return ImuLog(imu=imu, source=str(p), format="pyshoe", meta=meta)
