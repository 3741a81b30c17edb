"""A coarse search for ICP's initial guess: correlative matching on likelihood grids.

ICP converges only from a guess inside its basin.  When consecutive scans are up to
1 m and 35 degrees apart and no motion prior is trusted (the issue's real-log
keyframes), the guess is found by brute force first (Olson, "Real-time correlative
scan matching", ICRA 2009; not in the dissertation, which the issue allows):

    rasterise the target scan twice (coarse and fine cells); a cell's likelihood is
        exp(-d^2 / (2 sigma^2)), d its distance to the nearest target point
        (Euclidean distance transform); cells the target saw as free space score
        -free_penalty (ours, see ``quality.FreeSpace``)
    coarse level: for every yaw over +-yaw_window and every translation over the
        x/y windows (whole coarse cells), sum the likelihoods of the thinned source
    keep the best distinct poses; fine level: search a small window around each
    return the best few poses, by fine score

Translations are whole cells, so one yaw costs one gather of (translations x points).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.ndimage import distance_transform_edt

from freewalk.core.types import FloatArray, IntArray
from freewalk.geometry.se2 import se2_apply, se2_compose, se2_inverse
from freewalk.mapping.downsample import downsample_every
from freewalk.mapping.outliers import in_viewing_range
from freewalk.mapping.quality import FreeSpace


@dataclass(frozen=True)
class CoarseSearchConfig:
    """Search windows and resolutions (ours).

    The windows cover the issue's +-1 m / +-35 deg and the real logs' keyframe steps
    (99 % of them within 1.3 m and 45 deg; T_target_source's x is minus the forward
    motion).  Coarse level: ``coarse_cell_m`` cells, ``coarse_yaw_step_rad``; fine
    level: ``cell_m`` cells over +-``fine_window_m`` and +-``fine_yaw_window_rad``.
    """

    x_window_m: float = 1.5
    y_window_m: float = 1.0
    yaw_window_rad: float = np.deg2rad(45.0)
    coarse_cell_m: float = 0.15
    coarse_sigma_m: float = 0.2
    coarse_yaw_step_rad: float = np.deg2rad(2.0)
    cell_m: float = 0.05
    sigma_m: float = 0.1
    fine_window_m: float = 0.2
    fine_yaw_window_rad: float = np.deg2rad(3.0)
    fine_yaw_step_rad: float = np.deg2rad(1.0)
    max_points: int = 180
    max_range_m: float = 20.0
    n_coarse: int = 10
    n_best: int = 6
    nms_m: float = 0.25
    nms_rad: float = np.deg2rad(5.0)
    free_penalty: float = 1.0
    min_fraction: float = 0.4
    fine_level: bool = True


def likelihood_grid(
    target_xy: ArrayLike,
    cell_m: float,
    sigma_m: float,
    margin_m: float,
    free_space: FreeSpace | None = None,
    free_penalty: float = 1.0,
    view_rad: tuple[float, float] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """(grid of likelihoods, its lower-left corner) over the target points' bounds.

    With ``free_space`` the cells the target scan saw as free score ``-free_penalty``;
    with ``view_rad`` the cells outside the target's viewing range are nan (no evidence:
    they count neither for nor against a pose, as in the III.C outlier rejection).
    """
    t = np.asarray(target_xy, dtype=float).reshape(-1, 2)
    lo = t.min(axis=0) - margin_m
    shape = np.ceil((t.max(axis=0) + margin_m - lo) / cell_m).astype(int) + 1
    occupied = np.ones(tuple(shape), dtype=bool)
    idx = np.floor((t - lo) / cell_m).astype(int)
    occupied[idx[:, 0], idx[:, 1]] = False
    d_m = distance_transform_edt(occupied) * cell_m
    grid = np.exp(-0.5 * (d_m / sigma_m) ** 2)
    if free_space is not None:
        gx, gy = np.meshgrid(
            lo[0] + cell_m * (np.arange(shape[0]) + 0.5),
            lo[1] + cell_m * (np.arange(shape[1]) + 0.5),
            indexing="ij",
        )
        free = free_space.contains(np.column_stack([gx.reshape(-1), gy.reshape(-1)]))
        grid[free.reshape(grid.shape)] = -free_penalty
    if view_rad is not None:
        gx, gy = np.meshgrid(
            lo[0] + cell_m * (np.arange(shape[0]) + 0.5),
            lo[1] + cell_m * (np.arange(shape[1]) + 0.5),
            indexing="ij",
        )
        cells = np.column_stack([gx.reshape(-1), gy.reshape(-1)])
        grid[~in_viewing_range(cells, view_rad).reshape(grid.shape)] = np.nan
    return grid, lo


def _scores(
    src: FloatArray,
    grid: FloatArray,
    lo: FloatArray,
    cell_m: float,
    T0: FloatArray,
    yaws: FloatArray,
    dx: IntArray,
    dy: IntArray,
    min_fraction: float,
) -> FloatArray:
    """Mean likelihood of the source for every (yaw, whole-cell shift) around T0.

    Points on nan cells (outside the target's view) or off the grid are left out; the
    mean is over at least ``min_fraction`` of the most points any pose puts in view, so
    a pose cannot score by moving most points out of view.
    """
    # pad the grid by the largest shift so that every shifted index is inside it
    pad = int(max(np.abs(dx).max(), np.abs(dy).max())) + 1
    seen_grid = np.pad(~np.isnan(grid), pad).astype(np.float32)
    value_grid = np.pad(np.nan_to_num(grid, nan=0.0), pad).astype(np.float32)
    hx, hy = grid.shape
    H = hy + 2 * pad
    shift_flat = (dx * H + dy)[:, None]
    sums = np.empty((len(yaws), len(dx)))
    counts = np.empty((len(yaws), len(dx)))
    values = value_grid.reshape(-1)
    seen = seen_grid.reshape(-1)
    for k, yaw in enumerate(yaws):
        # rotate the source about the target origin, after T0; drop points off the grid
        pts = se2_apply(se2_compose(np.array([0.0, 0.0, yaw]), T0), src)
        ix = np.floor((pts[:, 0] - lo[0]) / cell_m).astype(np.int64)
        iy = np.floor((pts[:, 1] - lo[1]) / cell_m).astype(np.int64)
        on = (ix >= 0) & (ix < hx) & (iy >= 0) & (iy < hy)
        flat = ((ix[on] + pad) * H + iy[on] + pad)[None, :] + shift_flat
        counts[k] = seen[flat].sum(axis=1)
        sums[k] = values[flat].sum(axis=1)
    floor = max(1.0, min_fraction * float(counts.max()))
    return np.asarray(sums / np.maximum(counts, floor), dtype=float)


def _shifts(nx: int, ny: int) -> tuple[IntArray, IntArray]:
    gx, gy = np.meshgrid(np.arange(-nx, nx + 1), np.arange(-ny, ny + 1), indexing="ij")
    return gx.reshape(-1).astype(np.int64), gy.reshape(-1).astype(np.int64)


def _best_distinct(
    scores: FloatArray,
    T0: FloatArray,
    yaws: FloatArray,
    dx: IntArray,
    dy: IntArray,
    cell_m: float,
    n: int,
    config: CoarseSearchConfig,
) -> list[tuple[FloatArray, float]]:
    """The n best poses, skipping any within nms_m and nms_rad of a better one."""
    out: list[tuple[FloatArray, float]] = []
    for flat in np.argsort(-scores, axis=None)[: 60 * n]:
        k, j = divmod(int(flat), len(dx))
        shift = np.array([dx[j] * cell_m, dy[j] * cell_m, 0.0])
        T = se2_compose(shift, se2_compose(np.array([0.0, 0.0, yaws[k]]), T0))
        if any(
            np.linalg.norm(T[:2] - U[:2]) < config.nms_m
            and abs(np.angle(np.exp(1j * (T[2] - U[2])))) < config.nms_rad
            for U, _ in out
        ):
            continue
        out.append((T, float(scores[k, j])))
        if len(out) == n:
            break
    return out


def coarse_search(
    source_xy: ArrayLike,
    target_xy: ArrayLike,
    T_center: ArrayLike,
    config: CoarseSearchConfig = CoarseSearchConfig(),
    free_space: FreeSpace | None = None,
    view_rad: tuple[float, float] | None = None,
) -> list[tuple[FloatArray, float]]:
    """The best poses T_target_source near T_center, with their scores (<= 1), best first.

    ``free_space`` (the target scan's, see ``quality.FreeSpace``) penalises poses that
    put source points where the target saw through; ``view_rad`` (the target's viewing
    range) leaves out the source points outside it, as the ICP does.
    """
    src = np.asarray(source_xy, dtype=float).reshape(-1, 2)
    tgt = np.asarray(target_xy, dtype=float).reshape(-1, 2)
    tgt = tgt[np.linalg.norm(tgt, axis=1) <= config.max_range_m]
    T0 = np.asarray(T_center, dtype=float)
    if len(src) == 0 or len(tgt) == 0:
        return [(T0.copy(), 0.0)]
    # only source points that can land near the target, thinned
    reach = config.max_range_m + max(config.x_window_m, config.y_window_m)
    src = src[np.linalg.norm(se2_apply(T0, src), axis=1) <= reach]
    src = downsample_every(src, max(1, int(np.ceil(len(src) / config.max_points))))
    if len(src) == 0:
        return [(T0.copy(), 0.0)]
    margin = max(config.x_window_m, config.y_window_m) + 3 * config.coarse_sigma_m
    # coarse level over the whole window
    grid, lo = likelihood_grid(
        tgt,
        config.coarse_cell_m,
        config.coarse_sigma_m,
        margin,
        free_space,
        config.free_penalty,
        view_rad,
    )
    dx, dy = _shifts(
        round(config.x_window_m / config.coarse_cell_m),
        round(config.y_window_m / config.coarse_cell_m),
    )
    yaws = np.arange(
        -config.yaw_window_rad, config.yaw_window_rad + 1e-12, config.coarse_yaw_step_rad
    )
    coarse = _best_distinct(
        _scores(src, grid, lo, config.coarse_cell_m, T0, yaws, dx, dy, config.min_fraction),
        T0,
        yaws,
        dx,
        dy,
        config.coarse_cell_m,
        config.n_coarse,
        config,
    )
    if not config.fine_level:
        return coarse[: config.n_best]
    # fine level around each coarse candidate
    grid, lo = likelihood_grid(
        tgt, config.cell_m, config.sigma_m, margin + 0.5, free_space, config.free_penalty, view_rad
    )
    n_f = round(config.fine_window_m / config.cell_m)
    fdx, fdy = _shifts(n_f, n_f)
    fyaws = np.arange(
        -config.fine_yaw_window_rad, config.fine_yaw_window_rad + 1e-12, config.fine_yaw_step_rad
    )
    fine: list[tuple[FloatArray, float]] = []
    for Tc, _ in coarse:
        s = _scores(src, grid, lo, config.cell_m, Tc, fyaws, fdx, fdy, config.min_fraction)
        fine.extend(_best_distinct(s, Tc, fyaws, fdx, fdy, config.cell_m, 1, config))
    fine.sort(key=lambda c: -c[1])
    out: list[tuple[FloatArray, float]] = []
    for T, sc in fine:
        if any(
            np.linalg.norm(T[:2] - U[:2]) < config.nms_m
            and abs(np.angle(np.exp(1j * (T[2] - U[2])))) < config.nms_rad
            for U, _ in out
        ):
            continue
        out.append((T, sc))
    return out[: config.n_best]


def coarse_search_about_sensor(
    source_xy: ArrayLike,
    target_xy: ArrayLike,
    T_center: ArrayLike,
    config: CoarseSearchConfig = CoarseSearchConfig(),
) -> list[tuple[FloatArray, float]]:
    """``coarse_search`` for a target in any frame, the yaw turning about the source's origin.

    ``coarse_search`` turns the source about the target's origin, right when the target
    is the new scan (the point SLAM); against a map whose origin is far away (a scan
    T_map_laser 30 m from the map's origin) a 20 deg turn about it would move the sensor
    10 m, out of the window.  Here the target is moved into T_center's frame first, so
    the windows are about the sensor's predicted pose.
    """
    T0 = np.asarray(T_center, dtype=float).reshape(3)
    local = se2_apply(se2_inverse(T0), target_xy)
    found = coarse_search(source_xy, local, np.zeros(3), config)
    return [(se2_compose(T0, T), score) for T, score in found]
