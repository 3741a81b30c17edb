"""Trajectory error metrics against ground truth, for planar poses [x, y, theta].

- ATE: absolute trajectory error, the RMSE of the position differences after the
  estimate is aligned to the reference by the best rigid SE(2) motion (no scale):
  Horn's / Umeyama's closed form on the positions (``horn_align``).
- Relative error (Kuemmerle et al., Auton. Robots 27(4), 2009): for pose pairs (i, j)
  the error of the estimated relative motion against the true one,
  e_ij = (T*_i^-1 T*_j)^-1 (T_i^-1 T_j); its translation norm and |rotation|.  Pairs
  are consecutive poses ("per step", i.e. per keyframe) or distance windows: j is the
  first pose at least ``delta_m`` further along the reference path ("per metre").
- End-point error: the estimate is anchored at the first reference pose (both start
  together, as a real-time run does) and the distance of the last positions is taken.

Pure numpy; trajectories are (N, 3) arrays that correspond index by index.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from freewalk.core.types import FloatArray
from freewalk.geometry.angles import wrap_angle
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_inverse, se2_relative
from freewalk.mapping.horn import horn_align


@dataclass(frozen=True)
class ErrorStats:
    """Summary statistics of a set of non-negative errors."""

    mean: float
    rmse: float
    median: float
    p95: float
    p99: float
    max: float
    n: int

    @staticmethod
    def of(values: ArrayLike) -> ErrorStats:
        v = np.asarray(values, dtype=float).reshape(-1)
        if len(v) == 0:
            nan = float("nan")
            return ErrorStats(nan, nan, nan, nan, nan, nan, 0)
        return ErrorStats(
            mean=float(v.mean()),
            rmse=float(np.sqrt(np.mean(v**2))),
            median=float(np.median(v)),
            p95=float(np.percentile(v, 95)),
            p99=float(np.percentile(v, 99)),
            max=float(v.max()),
            n=len(v),
        )

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


def _poses(a: ArrayLike) -> FloatArray:
    p = np.asarray(a, dtype=float).reshape(-1, 3)
    return p


def _check(est: FloatArray, ref: FloatArray) -> None:
    if est.shape != ref.shape:
        raise ValueError(f"estimate {est.shape} and reference {ref.shape} do not correspond")


def align_se2(est_poses: ArrayLike, ref_poses: ArrayLike) -> FloatArray:
    """T_ref_est, the rigid motion that best maps the estimated positions onto the reference."""
    est, ref = _poses(est_poses), _poses(ref_poses)
    _check(est, ref)
    if len(est) < 2:
        return se2_relative(est[0], ref[0]) if len(est) else np.zeros(3)
    return horn_align(est[:, :2], ref[:, :2])


def apply_alignment(T_ref_est: ArrayLike, est_poses: ArrayLike) -> FloatArray:
    """The estimated poses expressed in the reference frame."""
    return np.asarray(
        se2_compose(np.asarray(T_ref_est, dtype=float)[None, :], _poses(est_poses)), dtype=float
    )


def ate(est_poses: ArrayLike, ref_poses: ArrayLike) -> ErrorStats:
    """Position errors after SE(2) alignment (the ATE RMSE is ``.rmse``)."""
    est, ref = _poses(est_poses), _poses(ref_poses)
    aligned = se2_apply(align_se2(est, ref), est[:, :2])
    return ErrorStats.of(np.linalg.norm(aligned - ref[:, :2], axis=1))


def relative_errors(
    est_poses: ArrayLike, ref_poses: ArrayLike, pairs: NDArray[np.intp]
) -> tuple[FloatArray, FloatArray]:
    """Translation (m) and rotation (rad) errors of the relative motions of pose pairs (i, j)."""
    est, ref = _poses(est_poses), _poses(ref_poses)
    _check(est, ref)
    if len(pairs) == 0:
        return np.zeros(0), np.zeros(0)
    i, j = pairs[:, 0], pairs[:, 1]
    d_est = se2_relative(est[i], est[j])
    d_ref = se2_relative(ref[i], ref[j])
    e = se2_compose(se2_inverse(d_ref), d_est)
    return np.linalg.norm(e[:, :2], axis=1), np.abs(wrap_angle(e[:, 2]))


def step_pairs(n: int, step: int = 1) -> NDArray[np.intp]:
    """Consecutive pose pairs (i, i + step)."""
    i = np.arange(0, max(n - step, 0))
    return np.column_stack([i, i + step]).astype(np.intp)


def distance_pairs(ref_poses: ArrayLike, delta_m: float = 1.0) -> NDArray[np.intp]:
    """Pairs (i, j) with j the first pose >= delta_m further along the reference path."""
    ref = _poses(ref_poses)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref[:, :2], axis=0), axis=1))])
    j = np.searchsorted(s, s + delta_m, side="left")
    ok = j < len(ref)
    return np.column_stack([np.flatnonzero(ok), j[ok]]).astype(np.intp)


def end_point_error(est_poses: ArrayLike, ref_poses: ArrayLike) -> float:
    """Distance of the last positions with the estimate anchored at the first true pose."""
    est, ref = _poses(est_poses), _poses(ref_poses)
    _check(est, ref)
    T_ref_est = se2_compose(ref[0], se2_inverse(est[0]))
    end = se2_compose(T_ref_est, est[-1])
    return float(np.linalg.norm(end[:2] - ref[-1, :2]))


@dataclass(frozen=True)
class TrajectoryErrors:
    """Every error of one estimate against its reference."""

    ate_m: ErrorStats
    rel_step_m: ErrorStats
    rel_step_rad: ErrorStats
    rel_metre_m: ErrorStats
    rel_metre_rad: ErrorStats
    end_point_m: float
    path_length_m: float

    def as_dict(self) -> dict[str, object]:
        return {
            "ate_m": self.ate_m.as_dict(),
            "rel_step_m": self.rel_step_m.as_dict(),
            "rel_step_deg": {
                k: float(np.rad2deg(v)) if k != "n" else v
                for k, v in self.rel_step_rad.as_dict().items()
            },
            "rel_metre_m": self.rel_metre_m.as_dict(),
            "rel_metre_deg": {
                k: float(np.rad2deg(v)) if k != "n" else v
                for k, v in self.rel_metre_rad.as_dict().items()
            },
            "end_point_m": self.end_point_m,
            "path_length_m": self.path_length_m,
        }


def evaluate(est_poses: ArrayLike, ref_poses: ArrayLike, delta_m: float = 1.0) -> TrajectoryErrors:
    """ATE, relative errors per step and per ``delta_m`` metres, and the end-point error."""
    est, ref = _poses(est_poses), _poses(ref_poses)
    _check(est, ref)
    st, sr = relative_errors(est, ref, step_pairs(len(ref)))
    mt, mr = relative_errors(est, ref, distance_pairs(ref, delta_m))
    length = float(np.sum(np.linalg.norm(np.diff(ref[:, :2], axis=0), axis=1)))
    return TrajectoryErrors(
        ate_m=ate(est, ref),
        rel_step_m=ErrorStats.of(st),
        rel_step_rad=ErrorStats.of(sr),
        rel_metre_m=ErrorStats.of(mt),
        rel_metre_rad=ErrorStats.of(mr),
        end_point_m=end_point_error(est, ref),
        path_length_m=length,
    )
