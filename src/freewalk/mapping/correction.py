"""The line-feature transformation correction (dissertation Ch. III-G.2, eq. 3.16-3.17, Fig. 39-40).

After ICP has nearly aligned the old line scan X with the new line scan Y (both in
the new scanner's frame), corresponding segments are found and X is moved so
that the line through a segment A of X coincides with the line through its
partner B in Y:

    rotate A about the origin by (theta_B - theta_A)                    (eq. 3.17)
    translate A by (x_d, y_d) = ((r_B - r_A) cos theta_B, (r_B - r_A) sin theta_B)  (eq. 3.16)

One pair fixes the rotation and the offset across the line; "for a better
alignment the same process needs to be completed two or more times using
different corresponding pairs that are not in parallel".  Here all verified pairs
are used at once: the rotation is their length-weighted mean bearing difference,
and the translation t solves n_B . t = r_B - r_A' (eq. 3.16 for each pair, r_A'
after the rotation) in least squares, so non-parallel pairs fix both directions
and parallel pairs fix only their normal (exactly eq. 3.16 for a single pair).
Choice: r_B - r_A' is measured at the segments' mid-points (n_B . (m_B - m_A'))
rather than at the foot of the perpendicular from the origin, which for a wall 20 m
away turns a 1 mrad bearing error of the fit into 2 cm of r; and directions the
pairs span only weakly (nearly parallel pairs, singular values below 0.3 of the
largest) are left uncorrected.

Pairs (the dissertation's rule): the 10 longest segments of X; for each, the
segment of Y with the smallest length difference; verified when both are longer
than 2 m, their lengths differ by less than 1 m, their ranges by less than 1 m,
their bearings by less than 0.4 rad and their mid-points are closer than 0.5 m.
Choice: with ``pairing="gated"`` (the default) the smallest length difference is
taken among the segments of Y that pass the range, bearing and mid-point checks;
``pairing="length"`` is the literal rule (nearest length over all of Y, then the
checks), which in a rectangular room often picks the opposite wall and then
rejects the pair.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.geometry.angles import wrap_angle
from freewalk.mapping.lines import line_params

PARALLEL_RCOND = 0.3  # pairs closer to parallel than this fix only their common normal


@dataclass(frozen=True)
class CorrectionConfig:
    """The correction's thresholds (Ch. III-G.2, the values of the dissertation)."""

    n_longest: int = 10  # "extract the 10 longest line segments from scan X"
    min_length_m: float = 2.0  # both segments longer than 2 m
    max_length_diff_m: float = 1.0  # lengths differ by less than 1 m
    max_range_diff_m: float = 1.0  # ranges r differ by less than 1 m
    max_bearing_diff_rad: float = 0.4  # bearings theta differ by less than 0.4 rad
    max_midpoint_distance_m: float = 0.5  # mid-points closer than 0.5 m
    pairing: str = "gated"  # "gated" (default, see module doc) or "length" (literal)

    def __post_init__(self) -> None:
        if self.pairing not in ("gated", "length"):
            raise ConfigError(
                f"CorrectionConfig.pairing must be 'gated' or 'length', not {self.pairing!r}"
            )
        if self.n_longest < 1:
            raise ConfigError("CorrectionConfig.n_longest must be >= 1")


def _features(seg: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Length, range r, bearing theta and mid-point of every segment."""
    d = seg[:, 2:] - seg[:, :2]
    r, th = line_params(seg)
    return np.hypot(d[:, 0], d[:, 1]), r, th, 0.5 * (seg[:, :2] + seg[:, 2:])


def find_pairs(
    X: ArrayLike, Y: ArrayLike, config: CorrectionConfig | None = None
) -> list[tuple[int, int]]:
    """Verified corresponding pairs (index in X, index in Y)."""
    cfg = config or CorrectionConfig()
    xs = np.asarray(X, dtype=float).reshape(-1, 4)
    ys = np.asarray(Y, dtype=float).reshape(-1, 4)
    if len(xs) == 0 or len(ys) == 0:
        return []
    lx, rx, tx, mx = _features(xs)
    ly, ry, ty, my = _features(ys)
    pairs: list[tuple[int, int]] = []
    for i in np.argsort(-lx)[: cfg.n_longest]:
        # Checks of every candidate in Y against segment i of X.
        dlen = np.abs(ly - lx[i])
        geo = (
            (np.abs(ry - rx[i]) < cfg.max_range_diff_m)
            & (np.abs(wrap_angle(ty - tx[i])) < cfg.max_bearing_diff_rad)
            & (np.hypot(*(my - mx[i]).T) < cfg.max_midpoint_distance_m)
        )
        cand = np.flatnonzero(geo) if cfg.pairing == "gated" else np.arange(len(ys))
        if cand.size == 0:
            continue
        j = int(cand[np.argmin(dlen[cand])])  # the smallest length difference
        if (
            lx[i] > cfg.min_length_m
            and ly[j] > cfg.min_length_m
            and dlen[j] < cfg.max_length_diff_m
            and geo[j]
        ):
            pairs.append((int(i), j))
    return pairs


def correction_transform(X: ArrayLike, Y: ArrayLike, pairs: list[tuple[int, int]]) -> FloatArray:
    """The pose T_Y_X [x, y, theta] that moves X's paired lines onto Y's (eq. 3.16-3.17)."""
    if not pairs:
        return np.zeros(3)
    xs = np.asarray(X, dtype=float).reshape(-1, 4)[[i for i, _ in pairs]]
    ys = np.asarray(Y, dtype=float).reshape(-1, 4)[[j for _, j in pairs]]
    lx, _, tx, _ = _features(xs)
    ly, _, ty, _ = _features(ys)
    w = np.minimum(lx, ly)
    # Rotation about the origin by theta_B - theta_A (eq. 3.17), weighted over the pairs.
    dth = wrap_angle(ty - tx)
    rot = float(np.arctan2(np.sum(w * np.sin(dth)), np.sum(w * np.cos(dth))))
    c, s = np.cos(rot), np.sin(rot)
    rotated = np.column_stack(
        [
            c * xs[:, 0] - s * xs[:, 1],
            s * xs[:, 0] + c * xs[:, 1],
            c * xs[:, 2] - s * xs[:, 3],
            s * xs[:, 2] + c * xs[:, 3],
        ]
    )
    # Translation along each B's normal by r_B - r_A' (eq. 3.16), in least squares.
    n = np.column_stack([np.cos(ty), np.sin(ty)])
    ra = 0.5 * ((rotated[:, :2] + rotated[:, 2:]) * n).sum(axis=1)  # signed, along n_B
    rb = 0.5 * ((ys[:, :2] + ys[:, 2:]) * n).sum(axis=1)
    sw = np.sqrt(w)
    t, *_ = np.linalg.lstsq(n * sw[:, None], (rb - ra) * sw, rcond=PARALLEL_RCOND)
    return np.array([t[0], t[1], rot])


def correct(
    X: ArrayLike, Y: ArrayLike, config: CorrectionConfig | None = None
) -> tuple[FloatArray, list[tuple[int, int]]]:
    """Find the pairs and the correcting pose T_Y_X (identity when no pair is found)."""
    pairs = find_pairs(X, Y, config)
    return correction_transform(X, Y, pairs), pairs
