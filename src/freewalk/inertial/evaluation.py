"""Position error of a dead-reckoned foot track against continuous ground truth (motion capture).

The IMU cannot know the room's frame, so the track is first aligned as the
PyShoe authors align theirs (``ins_tools/util.py`` ``align_plots``), which keeps
our figures comparable with the ``best_error`` stored in their files:

1. both tracks start at the origin (subtract the first sample of each);
2. one rotation about z maps the estimate's horizontal position at the first
   sample where it is ``align_dist_m`` (0.8 m) from the start onto the truth's
   position at the same sample (the initial heading).

Then, sample by sample, e_k = p_k - g_k (horizontal).  ``armse_2d_m`` is their
figure, mean_k sqrt((e_x^2 + e_y^2) / 2) (``compute_error(..., '2d')``: the RMS
over the two axes); ``mean_error_m`` is the plain mean horizontal distance
|e_k| (sqrt 2 larger).  Samples with a NaN truth are skipped.  Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np

from freewalk.core.types import FloatArray

ALIGN_DIST_M = 0.8  # PyShoe align_plots(dist=0.8)


def align_start_heading(
    est_m: FloatArray, truth_m: FloatArray, align_dist_m: float = ALIGN_DIST_M
) -> tuple[FloatArray, FloatArray, float]:
    """Both tracks from the origin, the estimate rotated about z onto the truth's initial heading.

    Returns (aligned estimate (N, 3), truth from the origin (N, 3), rotation rad).  A walk
    that never gets ``align_dist_m`` from its start is left unrotated (angle 0).
    """
    est = np.asarray(est_m, dtype=float) - est_m[0]
    ok = np.all(np.isfinite(truth_m), axis=1)
    first = int(np.argmax(ok))
    ref = np.asarray(truth_m, dtype=float) - truth_m[first]
    est = est - est[first]
    d = np.linalg.norm(est[:, :2], axis=1)
    far = np.flatnonzero((d >= align_dist_m) & ok)
    angle = 0.0
    if far.size:
        k = int(far[0])
        a, b = est[k, :2], ref[k, :2]
        angle = math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1])
    c, s = math.cos(angle), math.sin(angle)
    out = est.copy()
    out[:, 0] = c * est[:, 0] - s * est[:, 1]
    out[:, 1] = s * est[:, 0] + c * est[:, 1]
    return out, ref, angle


def truth_error(
    positions_m: FloatArray, truth_m: FloatArray, align_dist_m: float = ALIGN_DIST_M
) -> dict[str, float]:
    """The horizontal position error of a track (N, 3) against the truth (N, 3), after alignment."""
    est, ref, angle = align_start_heading(positions_m, truth_m, align_dist_m)
    ok = np.all(np.isfinite(ref), axis=1) & np.all(np.isfinite(est), axis=1)
    e = est[ok, :2] - ref[ok, :2]
    dist = np.linalg.norm(e, axis=1)
    path = float(np.sum(np.linalg.norm(np.diff(ref[ok, :2], axis=0), axis=1)))
    mean = float(dist.mean()) if dist.size else math.nan
    return {
        "armse_2d_m": float(np.mean(np.sqrt(np.mean(e * e, axis=1)))) if dist.size else math.nan,
        "mean_error_m": mean,
        "rmse_m": float(np.sqrt(np.mean(dist * dist))) if dist.size else math.nan,
        "max_error_m": float(dist.max()) if dist.size else math.nan,
        "end_error_m": float(dist[-1]) if dist.size else math.nan,
        "path_length_truth_m": path,
        "mean_error_pct": 100.0 * mean / path if path > 0 else math.nan,
        "alignment_deg": math.degrees(angle),
        "samples_compared": int(ok.sum()),
    }
