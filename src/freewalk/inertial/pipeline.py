"""The foot pipeline of Fig. 19: stance detection -> complementary filter -> ZUPT strapdown.

``track_foot(imu, config)`` runs the three stages on an ImuSeries and returns the
stance flags, the orientation and the dead-reckoned track.  The evaluation
helpers compare a track with ground truth: footprints measured at known stride
numbers (``footprint_error``) or a walk that ends where it started
(``loop_closure_error``).  Pure: numpy only.

Detector choices (``FootTrackConfig.detector``):

* ``"adaptive"`` (default): the SHOE statistic under a threshold that follows the
  gait (``adaptive.py``), then the second and third passes below;
* ``"zupt"``: eq. 5.2's |omega_xy| < 1.0 rad/s plus a 40 ms minimum
  stance and the accelerometer gate | |a| - g | <= 2 m/s^2 (``ZUPT_GAIT``); chosen on
  the real GX5 walks, where the bare rule fires mid-swing (see gait.py).  A second
  pass then recovers short stances the gate refused (fast walking: impacts keep
  | |a| - g | high): a bare-rule quiet spell of >= ``recover_min_s`` that lies where the
  first pass's ZUPT speed is below ``recover_max_speed_m_s`` (mid-swing lulls move at
  several m/s) becomes a stance too.  A third pass splits swings longer than
  ``split_swing_s`` (running: impacts of 11 g, stances of 40-100 ms, several strides
  merged): inside such a swing the bare-rule quiet spell (>= ``split_min_s``, not within
  ``split_edge_s`` of its ends) with the lowest ZUPT speed becomes a stance when that
  speed is below ``split_speed_ratio`` x the swing's median speed; repeated until no
  swing changes.  A fourth pass merges a short swing (< ``merge_swing_s``) that moves
  the foot less than ``merge_move_m`` into the stance around it (a rock of the planted
  foot, not a stride).  All these values were chosen on the shared recordings themselves
  (there is no held-out set): treat them as tuned;
* ``"gait"``: the dissertation's rule as configured in ``gait`` (what locomotion uses);
* ``"shoe"``: the SHOE GLRT detector (Skog 2010).

Estimator choices (``FootTrackConfig.estimator``): ``"strapdown"`` (default: the
complementary filter, then ZUPT strapdown with per-swing de-drift, ``strapdown.py``)
or ``"eskf"`` (the OpenShoe/PyShoe error-state Kalman filter, ``eskf.py``, which
estimates its own attitude).  The defaults are the pair with the best
out-of-sample score over all shared real walks in ``benchmarks/inertial.py``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from freewalk.core.messages import ImuSeries
from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.inertial.adaptive import AdaptiveConfig, detect_adaptive
from freewalk.inertial.complementary import ComplementaryConfig, complementary_batch
from freewalk.inertial.eskf import EskfConfig, eskf_navigate
from freewalk.inertial.gait import GaitConfig, detect_stance, stance_intervals
from freewalk.inertial.shoe import ShoeConfig, detect_zero_velocity
from freewalk.inertial.strapdown import ZuptConfig, ZuptResult, zupt_navigate

DETECTORS = ("zupt", "gait", "shoe", "adaptive")
ESTIMATORS = ("strapdown", "eskf")
# detectors followed by the speed-based second and third passes (recover, split)
SPEED_PASSES = ("zupt", "adaptive")
ZUPT_GAIT = GaitConfig(threshold_rad_s=1.0, min_stance_s=0.04, accel_tol_m_s2=2.0)
# the second pass's speed limit per detector when FootTrackConfig leaves it None
RECOVER_MAX_SPEED_M_S = {"zupt": 0.3, "adaptive": 0.0}
# Indoors the magnetometer made the footprint error worse on every GX5 walk (2.7-5.3%
# against 0.4-1.9% with gyro-only yaw, benchmarks/inertial.py), so the foot track
# does not use it by default; the filter's own default (the dissertation's FQA) does.
FOOT_FILTER = ComplementaryConfig(use_mag=False)


@dataclass(frozen=True)
class FootTrackConfig:
    """One config for the whole foot pipeline (each part's defaults are documented there)."""

    # the default pair is the best out-of-sample (leave-one-out) in benchmarks/inertial.py
    detector: str = "adaptive"
    estimator: str = "strapdown"
    zupt_gait: GaitConfig = ZUPT_GAIT
    adaptive: AdaptiveConfig = field(default_factory=AdaptiveConfig)
    eskf: EskfConfig = field(default_factory=EskfConfig)
    gait: GaitConfig = field(default_factory=GaitConfig)
    shoe: ShoeConfig = field(default_factory=ShoeConfig)
    filter: ComplementaryConfig = FOOT_FILTER
    zupt: ZuptConfig = field(default_factory=ZuptConfig)
    recover_min_s: float = 0.02
    # 0 turns the second pass off; None: the detector's own (RECOVER_MAX_SPEED_M_S):
    # ``zupt`` was tuned with the pass on, and for ``adaptive`` the leave-one-out of
    # benchmarks/inertial.py picks it off (on the PyShoe walks it turned slow foot motion
    # into stances)
    recover_max_speed_m_s: float | None = None
    split_swing_s: float = 0.8  # 0 turns the third pass off
    split_speed_ratio: float = 0.5
    split_min_s: float = 0.01
    split_edge_s: float = 0.15
    split_max_rounds: int = 20
    # a swing shorter than merge_swing_s moving the foot less than merge_move_m is merged;
    # the benchmark's leave-one-out picks 10 s (any fidget of the planted foot, which on
    # the PyShoe walks lasts up to 3.4 s) against the hand-set 0.3 s
    merge_swing_s: float = 10.0
    merge_move_m: float = 0.1  # 0 turns the fourth pass off


@dataclass(frozen=True, eq=False)
class FootTrack:
    """The pipeline's output: stance flags, orientation (N, 4), ZUPT track."""

    stance: NDArray[np.bool_]
    q: FloatArray
    zupt: ZuptResult
    heading_offset_rad: float
    meta: dict[str, object] = field(default_factory=dict)

    def footprint_poses(self) -> FloatArray:
        """(K, 3) [x, y, heading] per stance; heading = foot yaw + the mounting offset."""
        z = self.zupt
        yaw = np.angle(np.exp(1j * (z.stride_yaw_rad + self.heading_offset_rad)))
        return np.column_stack([z.stride_positions_m[:, :2], yaw])


def detect(imu: ImuSeries, config: FootTrackConfig) -> NDArray[np.bool_]:
    """Stance flags with the configured detector."""
    if config.detector == "zupt":
        return detect_stance(imu, config.zupt_gait)
    if config.detector == "gait":
        return detect_stance(imu, config.gait)
    if config.detector == "shoe":
        return detect_zero_velocity(imu, config.shoe)
    if config.detector == "adaptive":
        return detect_adaptive(imu, config.adaptive)
    raise ConfigError(
        f"unknown stance detector {config.detector!r}; choose one of {', '.join(DETECTORS)}"
    )


def heading_offset(z: ZuptResult, min_stride_m: float = 0.3) -> float:
    """The circular median angle from the foot's x axis to its direction of travel.

    A sensor strapped on backwards (the GX5 walks) gives about pi; 0 when unknown.
    """
    d = np.diff(z.stride_positions_m[:, :2], axis=0)
    ok = np.linalg.norm(d, axis=1) >= min_stride_m
    if not np.any(ok):
        return 0.0
    rel = np.arctan2(d[ok, 1], d[ok, 0]) - z.stride_yaw_rad[:-1][ok]
    c = np.exp(1j * rel)
    return float(np.angle(np.median(c.real) + 1j * np.median(c.imag)))


def _orient_and_navigate(
    imu: ImuSeries, stance: NDArray[np.bool_], config: FootTrackConfig
) -> tuple[FloatArray, ZuptResult]:
    if config.estimator == "eskf":  # the filter estimates its own attitude
        z = eskf_navigate(imu, stance, None, config.eskf)
        return np.asarray(z.meta["q"], dtype=float), z
    if config.estimator != "strapdown":
        raise ConfigError(
            f"unknown estimator {config.estimator!r}; choose one of {', '.join(ESTIMATORS)}"
        )
    q = complementary_batch(imu, stance, config.filter)
    ok = np.all(np.isfinite(q), axis=1)
    if not np.any(ok):
        raise ConfigError("no usable accelerometer sample to initialise the orientation")
    q[~ok] = q[int(np.argmax(ok))]  # rows before the first fix hold the first orientation
    return q, zupt_navigate(imu, stance, q, config.zupt)


def recover_stances(
    imu: ImuSeries, stance: NDArray[np.bool_], speed_m_s: FloatArray, config: FootTrackConfig
) -> tuple[NDArray[np.bool_], int]:
    """Second pass: bare-rule quiet spells where the first-pass foot speed is low."""
    out = stance.copy()
    added = 0
    for a, b in _quiet_spells(imu, config):
        if stance[a:b].any() or imu.t_s[b - 1] - imu.t_s[a] < config.recover_min_s:
            continue
        if float(speed_m_s[a:b].mean()) < (config.recover_max_speed_m_s or 0.0):
            out[a:b] = True
            added += 1
    return out, added


def _quiet_spells(imu: ImuSeries, config: FootTrackConfig) -> NDArray[np.int64]:
    """Bare-rule (eq. 5.2, no guards) quiet spells as [first, last + 1) pairs."""
    bare = replace(config.gait, min_stance_s=0.0, accel_tol_m_s2=None)
    return stance_intervals(detect_stance(imu, bare))


def split_long_swings(
    imu: ImuSeries, stance: NDArray[np.bool_], speed_m_s: FloatArray, config: FootTrackConfig
) -> tuple[NDArray[np.bool_], int]:
    """Third pass, one round: one new stance in each swing longer than split_swing_s."""
    t = imu.t_s
    iv = stance_intervals(stance)
    if len(iv) < 2:
        return stance, 0
    sw0, sw1 = iv[:-1, 1], iv[1:, 0]  # swings between consecutive stances
    long_sw = np.flatnonzero(t[sw1] - t[sw0] > config.split_swing_s)
    if not len(long_sw):
        return stance, 0
    cand = _quiet_spells(imu, config)
    ok = t[cand[:, 1] - 1] - t[cand[:, 0]] >= config.split_min_s
    cand = cand[ok]
    csum = np.r_[0.0, np.cumsum(speed_m_s)]
    mean_speed = (csum[cand[:, 1]] - csum[cand[:, 0]]) / np.maximum(cand[:, 1] - cand[:, 0], 1)
    out = stance.copy()
    added = 0
    for j in long_sw:
        a, b = int(sw0[j]), int(sw1[j])
        inside = (
            (cand[:, 0] >= a)
            & (cand[:, 1] <= b)
            & (t[cand[:, 0]] - t[a] >= config.split_edge_s)
            & (t[b] - t[cand[:, 1] - 1] >= config.split_edge_s)
        )
        if not inside.any():
            continue
        k = np.flatnonzero(inside)[int(np.argmin(mean_speed[inside]))]
        if mean_speed[k] < config.split_speed_ratio * float(np.median(speed_m_s[a:b])):
            out[cand[k, 0] : cand[k, 1]] = True
            added += 1
    return out, added


def track_foot(imu: ImuSeries, config: FootTrackConfig = FootTrackConfig()) -> FootTrack:
    """Detect stance, estimate orientation, dead-reckon (Fig. 19)."""
    if len(imu) < 2:
        raise ConfigError(f"need at least 2 IMU samples, got {len(imu)}")
    stance = detect(imu, config)
    q, z = _orient_and_navigate(imu, stance, config)
    added = 0
    recover = config.recover_max_speed_m_s
    if recover is None:
        recover = RECOVER_MAX_SPEED_M_S.get(config.detector, 0.0)
    if config.detector in SPEED_PASSES and recover > 0:
        speed = np.linalg.norm(z.velocities_m_s, axis=1)
        rc = replace(config, recover_max_speed_m_s=recover)
        stance, added = recover_stances(imu, stance, speed, rc)
        if added:
            q, z = _orient_and_navigate(imu, stance, config)
    split = 0
    if config.detector in SPEED_PASSES and config.split_swing_s > 0:
        for _ in range(config.split_max_rounds):
            speed = np.linalg.norm(z.velocities_m_s, axis=1)
            stance, n_new = split_long_swings(imu, stance, speed, config)
            if not n_new:
                break
            split += n_new
            q, z = _orient_and_navigate(imu, stance, config)
    merged = 0
    if config.detector in SPEED_PASSES and config.merge_move_m > 0:
        stance, merged = merge_still_swings(imu.t_s, stance, z.positions_m, config)
        if merged:
            q, z = _orient_and_navigate(imu, stance, config)
    return FootTrack(
        stance,
        q,
        z,
        heading_offset(z),
        meta={
            **z.meta,
            "recovered_stances": added,
            "split_swings": split,
            "merged_swings": merged,
        },
    )


def merge_still_swings(
    t_s: FloatArray, stance: NDArray[np.bool_], positions_m: FloatArray, config: FootTrackConfig
) -> tuple[NDArray[np.bool_], int]:
    """Fourth pass: a swing shorter than merge_swing_s that moves the foot less than
    merge_move_m (horizontally, stance to stance) is part of the stance around it.

    On the SensorConnect walks every added stride was such a swing: 90-190 ms long,
    0.00 m moved, a rock of the planted foot that the statistic sees as motion.  The
    shortest true stride there is 0.63 m.
    """
    iv = stance_intervals(stance)
    if len(iv) < 2:
        return stance, 0
    out = stance.copy()
    merged = 0
    for (_, b), (a2, _) in itertools.pairwise(iv):
        if t_s[a2] - t_s[b - 1] >= config.merge_swing_s:
            continue
        if (
            float(np.linalg.norm(positions_m[a2, :2] - positions_m[b - 1, :2]))
            < config.merge_move_m
        ):
            out[b:a2] = True
            merged += 1
    return out, merged


def _align_rotation(est: FloatArray, ref: FloatArray) -> float:
    """The rotation angle about the origin that best maps est onto ref (least squares)."""
    h = est.T @ ref
    return math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])


def footprint_error(
    track: FootTrack, footprints_m: FloatArray, stride_numbers: NDArray[np.int64]
) -> dict[str, float | int]:
    """Footprint error: our k-th stance vs the footprint measured at stride k.

    Both tracks start at the origin (stride 0); ours is rotated about the origin
    onto the truth (least squares, the level frame's heading is arbitrary).
    Stride k is our k-th detected stance, so a missed or extra stance shifts
    every later footprint: the stride counts are reported beside the error.
    """
    fp = track.zupt.stride_positions_m[:, :2] - track.zupt.stride_positions_m[:1, :2]
    gt = np.asarray(footprints_m, dtype=float)
    k = np.asarray(stride_numbers, dtype=np.int64)
    use = k < fp.shape[0]
    est, ref = fp[k[use]], gt[use]
    a = _align_rotation(est, ref)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    err = np.linalg.norm(est @ rot.T - ref, axis=1)
    dist = float(np.sum(np.linalg.norm(np.diff(gt, axis=0), axis=1)))
    return {
        "strides_truth": int(k.max()),
        "strides_detected": track.zupt.n_strides,
        "footprints_compared": int(use.sum()),
        "distance_truth_m": dist,
        "distance_est_m": track.zupt.distance_m,
        "mean_error_m": float(err.mean()),
        "max_error_m": float(err.max()),
        "end_error_m": float(err[-1]),
        "mean_error_pct": 100.0 * float(err.mean()) / dist,
        "alignment_deg": math.degrees(a),
    }


def loop_closure_error(track: FootTrack) -> dict[str, float]:
    """A walk that ends at its start: the horizontal start-to-end distance vs the path length."""
    p = track.zupt.positions_m
    end = float(np.linalg.norm(p[-1, :2] - p[0, :2]))
    dist = track.zupt.distance_m
    return {
        "end_to_start_m": end,
        "path_length_m": dist,
        "error_pct": 100.0 * end / dist if dist > 0 else float("nan"),
        "vertical_end_m": float(p[-1, 2] - p[0, 2]),
    }
