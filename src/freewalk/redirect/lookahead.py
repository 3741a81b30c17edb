"""``lookahead``: freewalk's own controller -- model-predictive steering on the room's map.

What it uses that the toolkit controllers do not: the whole map of the room (from
the laser's mapping and localisation; here the RoomBoundary) turned once into a
table of how far the user can still walk from any pose, under every steering the
limits allow, before a reset.  Each frame it predicts the next metres of walking
under a few candidate injections and picks the one with the least expected reset
cost.

Tables (built once per room and limits, cached):

- ``D(x, y)``: distance to the boundary on a fine grid (negative outside);
- ``L_k(x, y, h)``: the arc length walked from (x, y) with heading h under the
  constant curvature ``k_j`` in {-1, -1/2, 0, 1/2, 1} x 1/R (R = the limits
  preset's curvature radius) before D drops below the reset buffer plus a margin,
  capped at the horizon H;
- ``V(x, y, h) = max_j L_j``: the free walk from a pose under the best steering;
- ``P(x, y) = mean_h V``: the free walk from a place for a heading drawn at random
  (a virtual path turns at random at its next waypoint).

Per frame (the objective: fewer resets, i.e. longer predicted free walks):

1. walking (v >= 0.1 m/s): for each candidate curvature ``k_j`` the predicted
   path is the arc of length s ahead; its cost is
   ``J_j = -min(L_j, H) - w_p P(arc end)``: the reset is as far away as possible
   now, and the user ends where a new random course has the most room.  The
   injection is ``k_j* |v|`` (curvature x speed: within the walking term);
2. turning in place (``turn_policy``): the walker model's turn is U(-180, 180) deg and
   the controller does not know where it ends; injecting with the turn stretches the
   real turn by w / (w - r_with), against it by w / (w + r_against) (1.5 and 0.83 at
   90 deg/s, imperceptible limits).  ``build_turn_policy`` finds by dynamic programming
   over the turn's progress (10-degree steps, the hazard of ending 1 / steps left) the
   sign that maximises the expected ``Q`` of the heading the turn ends at, for every
   cell, heading and progress; per frame it is one table read.  (Without it: the
   injection moves the heading ``h + omega tau`` toward the higher ``Q``.);
3. reset (the user within the buffer, heading into a wall): turn to the heading
   of largest ``Q`` among those facing away from the wall (reset cost in the
   objective: the next reset as far away as possible), ``Q`` scored at the exact
   position (``reset_exact``: the free walks marched from it, ``free_walks_from``,
   not the cell's table);
4. translation: while walking, the preset's largest translation gain (1.26:
   each real metre is 1.26 virtual metres, Steinicke et al. 2010's upper
   threshold; ARC and SRL use the same range) -- the benchmark also shows the
   controller without it (``translation_gain=False``);
5. other walkers (multi-user rooms, sim/multi.py): their constant-velocity predictions
   are obstacles (``others_as_walls``): a candidate arc's free walk ends where it comes
   within ``person_clearance_m`` of one, and it costs ``w_u`` per 0.5 m of overlap; the
   reset scores each heading's straight walk after the turn (at 90 deg/s) the same way
   (it ends at the first predicted meeting, ``reset_weight_user`` per 0.5 m of overlap);
   a walker within the trigger ahead triggers a reset turning away from them.

Optional (measured, not chosen): the "approach" end rule in the tables
(``free_walk_rule``) and in the reset's march (``reset_rule``); ``R``, the room to walk
from the next reset (``weight_next``, ``reset_weight_next``); ``E`` (``build_expected``),
the expected free walk under the walker model's segments and turns by dynamic
programming, as a term of the walking cost (``weight_expected``) or of ``Q``
(``reset_weight_expected``).

Every output is cut to the frame's allowance (``Limits.clamp_rate``).  The
parameters (LookaheadConfig) were chosen on training rooms and paths only
(benchmarks/tune_lookahead.py: square-7, rect-15x9, hive, l-shaped-furnished and, for
the reset pass, square-6, seeds 100-105; several walkers: 4 in square-9 and in
square-11, trials 100-102); the benchmark reports on other rooms and seeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.redirect.apf_bachmann import person_ahead
from freewalk.redirect.base import (
    Observation,
    ResetRequest,
    RoomBoundary,
    Steering,
    UserMotion,
)
from freewalk.redirect.common import PoseController, outside_room, pose_room
from freewalk.redirect.limits import Limits
from freewalk.world.raycast import point_segment_distances

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class LookaheadConfig:
    """Parameters (chosen on the training rooms; benchmarks/redirection.py --tune)."""

    horizon_m: float = 12.0  # H: free walk counted up to this
    look_m: float = 1.0  # s: predicted arc whose end P is read at
    weight_place: float = 0.5  # w_p
    margin_m: float = 0.1  # added to the reset buffer when building L
    weight_value: float = 0.0  # w_q: Q at the arc's end
    turn_uses_value: bool = True  # turning compares Q (else V)
    turn_predict_s: float = 0.5  # tau
    turn_probe_deg: float = 10.0  # V compared at the predicted heading +- this
    translation_gain: bool = True  # walk at the preset's largest translation gain
    n_headings: int = 36
    curvature_steps: tuple[float, ...] = (-1.0, -0.5, 0.0, 0.5, 1.0)
    reset_look_m: float = 3.0  # the reset reads P this far along each candidate heading
    reset_weight_straight: float = 1.0
    reset_weight_curved: float = 0.0
    reset_weight_place: float = 1.0
    person_clearance_m: float = 1.2
    weight_user: float = 4.0
    predict_others_s: float = 3.0
    walking_threshold_m_s: float = 0.1
    # The expected free walk E (walker model; build_expected): its weights, the model.
    weight_expected: float = 0.0  # w_e: E at the walking arc's end
    reset_weight_expected: float = 0.0  # E in Q (resets and turns)
    model_segments: int = 3  # segments of the walker model looked ahead
    model_segment_m: tuple[float, float] = (2.0, 8.0)  # virtual segment lengths U(a, b) m
    model_turn_rate_deg_s: float = 90.0  # the walker's turn in place
    model_turn_samples: int = 24
    model_length_samples: int = 8
    # Turning by the walker model (build_turn_policy), else the prediction h + omega tau.
    turn_policy: bool = True  # chosen on the training rooms (second pass)
    turn_policy_steps: int = 18  # virtual steps of 10 deg
    turn_model_table: str = "value"  # the value of the turn's end: "value" (Q) or "start" (S)
    # Where a walk ends in L_k: "threshold" (the first point within buffer + margin: a pose
    # that starts there has L = 0) or "approach" (within buffer + margin while coming
    # closer, the reset trigger's rule: a pose near a wall facing away can still walk).
    free_walk_rule: str = "threshold"
    # The reset's heading scored at the exact position (free walks marched from it, not
    # the cell's table) and, with other walkers, the straight walk after the reset
    # against their constant-velocity prediction: reset_weight_user per 0.5 m of overlap.
    reset_exact: bool = True  # chosen on the training rooms (third pass)
    reset_rule: str = "table"  # the exact march's end rule: the tables' or "approach"
    reset_weight_user: float = 4.0  # chosen on multi-walker training trials
    # Other walkers' predicted positions as obstacles: a free walk (walking cost, reset
    # heading) ends where it comes within person_clearance_m of another walker's
    # constant-velocity prediction (over predict_others_s).
    others_as_walls: bool = True  # chosen on multi-walker training trials
    # The next reset in the objective: R(x, y) = the longest straight walk from a reset at
    # (x, y) (the user inside the buffer walking away: the approach rule); a walk that ends
    # where R is large lets the reset after it face a long free walk.  weight_next: R at
    # the end of each candidate curvature's free walk in the walking cost; reset_weight_next:
    # R at the end of the straight walk in Q (resets and turns).
    weight_next: float = 0.0
    reset_weight_next: float = 0.0


@dataclass(frozen=True, eq=False)
class LookaheadTables:
    """The precomputed map tables (module docstring)."""

    x0: float
    y0: float
    cell_m: float
    nx: int
    ny: int
    dist: np.ndarray  # (nx, ny) on the fine grid (cell_m / fine)
    fine: int
    free: np.ndarray  # (K, nx, ny, n_headings) L_k, float32
    best: np.ndarray  # (nx, ny, n_headings) V
    place: np.ndarray  # (nx, ny) P
    value: np.ndarray  # (nx, ny, n_headings) Q: the value of facing h (turns, resets)
    curvatures: np.ndarray  # (K,) 1/m
    expected: np.ndarray  # (nx, ny, n_headings) E: expected free walk mid-segment (m)
    start: np.ndarray  # (nx, ny, n_headings) S: expected free walk from a segment's start (m)
    turn_policy: np.ndarray  # (2, steps, nx, ny, n_headings) int8: +1 inject with the turn
    thresh_m: float = 0.6  # a walk ends within this of a wall (buffer + margin)
    approach: bool = False  # ... only while coming closer (free_walk_rule "approach")
    reset_room: np.ndarray | None = None  # (nx, ny) R: the longest walk from a reset here
    next_room: np.ndarray | None = None  # (K, nx, ny, n_headings) R where walk k ends

    def index(self, x: float, y: float) -> tuple[int, int]:
        i = int((x - self.x0) / self.cell_m)
        j = int((y - self.y0) / self.cell_m)
        return min(max(i, 0), self.nx - 1), min(max(j, 0), self.ny - 1)

    def heading_index(self, h: float) -> int:
        n = self.best.shape[2]
        return round((h % _TWO_PI) / _TWO_PI * n) % n


_CACHE: dict[tuple[object, ...], LookaheadTables] = {}


def build_tables(
    room: RoomBoundary, limits: Limits, buffer_m: float, cfg: LookaheadConfig
) -> LookaheadTables:
    """The tables for a room (cached on the room's segments, the limits and the config)."""
    table_fields = (
        cfg.horizon_m,
        cfg.margin_m,
        cfg.n_headings,
        cfg.curvature_steps,
        cfg.reset_look_m,
        cfg.reset_weight_straight,
        cfg.reset_weight_curved,
        cfg.reset_weight_place,
        cfg.reset_weight_expected,
        cfg.translation_gain,
        cfg.model_segments,
        cfg.model_segment_m,
        cfg.model_turn_rate_deg_s,
        cfg.model_turn_samples,
        cfg.model_length_samples,
        cfg.turn_policy,
        cfg.turn_policy_steps,
        cfg.turn_model_table,
        cfg.free_walk_rule,
        cfg.weight_next,
        cfg.reset_weight_next,
    )
    key = (room.segments.tobytes(), limits, buffer_m, table_fields)
    if key in _CACHE:
        return _CACHE[key]
    lo, hi = room.polygon.min(axis=0), room.polygon.max(axis=0)
    side = float(max(hi - lo))
    cell = 0.25 if side <= 12.0 else 0.5
    fine = 2
    nx = math.ceil((hi[0] - lo[0]) / cell)
    ny = math.ceil((hi[1] - lo[1]) / cell)
    # D on the fine grid (cell centres), negative outside the walkable area.
    fc = cell / fine
    gx = lo[0] + fc * (np.arange(nx * fine) + 0.5)
    gy = lo[1] + fc * (np.arange(ny * fine) + 0.5)
    pts = np.column_stack([np.repeat(gx, len(gy)), np.tile(gy, len(gx))])
    d = np.concatenate(
        [
            point_segment_distances(pts[k : k + 20000], room.segments)
            for k in range(0, len(pts), 20000)
        ]
    )
    inside = np.array([room.contains(p) for p in pts])
    dist = np.where(inside, d, -d).reshape(nx * fine, ny * fine)
    # L_k by marching arcs from every cell centre and heading.
    cx = lo[0] + cell * (np.arange(nx) + 0.5)
    cy = lo[1] + cell * (np.arange(ny) + 0.5)
    hs = _TWO_PI * np.arange(cfg.n_headings) / cfg.n_headings
    X, Y, Hh = np.meshgrid(cx, cy, hs, indexing="ij")
    X, Y, Hh = X.ravel(), Y.ravel(), Hh.ravel()
    ds = fc
    n_steps = math.ceil(cfg.horizon_m / ds)
    thresh = buffer_m + cfg.margin_m
    curv = np.array(cfg.curvature_steps) / limits.curvature_radius_m
    free = np.empty((len(curv), nx, ny, cfg.n_headings), dtype=np.float32)
    i0 = np.clip(((X - lo[0]) / fc).astype(int), 0, nx * fine - 1)
    j0 = np.clip(((Y - lo[1]) / fc).astype(int), 0, ny * fine - 1)
    approach = cfg.free_walk_rule == "approach"
    start_ok = dist[i0, j0] >= (0.0 if approach else thresh)
    for kk, k in enumerate(curv):
        length = np.where(start_ok, cfg.horizon_m, 0.0)
        alive = start_ok.copy()
        prev = dist[i0, j0].astype(float)
        for n in range(1, n_steps + 1):
            s = n * ds
            if abs(k) < 1e-9:
                px, py = X + s * np.cos(Hh), Y + s * np.sin(Hh)
            else:
                px = X + (np.sin(Hh + k * s) - np.sin(Hh)) / k
                py = Y - (np.cos(Hh + k * s) - np.cos(Hh)) / k
            ii = ((px - lo[0]) / fc).astype(int)
            jj = ((py - lo[1]) / fc).astype(int)
            ok = (ii >= 0) & (ii < nx * fine) & (jj >= 0) & (jj < ny * fine)
            dd = np.full(len(px), -1.0)
            dd[ok] = dist[ii[ok], jj[ok]]
            hit = alive & (dd < thresh)
            if approach:  # only while coming closer (the reset trigger), or outside
                hit &= (dd < prev) | (dd < 0.0)
                prev = dd
            length[hit] = s - ds
            alive &= ~hit
            if not alive.any():
                break
        free[kk] = length.reshape(nx, ny, cfg.n_headings)
    best = free.max(axis=0)
    place = best.mean(axis=2)
    # R(x, y) and R at the end of each L_k walk (the next reset's room to walk).
    reset_room = np.zeros((nx, ny))
    next_room = np.zeros_like(free)
    if cfg.weight_next or cfg.reset_weight_next:
        straight = np.where(dist[i0, j0] >= 0.0, cfg.horizon_m, 0.0)
        alive = dist[i0, j0] >= 0.0
        prev = dist[i0, j0].astype(float)
        for n in range(1, n_steps + 1):
            s = n * ds
            ii = ((X + s * np.cos(Hh) - lo[0]) / fc).astype(int)
            jj = ((Y + s * np.sin(Hh) - lo[1]) / fc).astype(int)
            ok = (ii >= 0) & (ii < nx * fine) & (jj >= 0) & (jj < ny * fine)
            dd = np.full(len(ii), -1.0)
            dd[ok] = dist[ii[ok], jj[ok]]
            hit = alive & (dd < thresh) & ((dd < prev) | (dd < 0.0))
            prev = dd
            straight[hit] = s - ds
            alive &= ~hit
            if not alive.any():
                break
        reset_room = straight.reshape(nx, ny, cfg.n_headings).max(axis=2)
        for kk, k in enumerate(curv):
            ex, ey, _ = _arc_arrays(X, Y, Hh, float(k), free[kk].ravel().astype(float))
            ei = np.clip(((ex - lo[0]) / cell).astype(int), 0, nx - 1)
            ej = np.clip(((ey - lo[1]) / cell).astype(int), 0, ny - 1)
            next_room[kk] = reset_room[ei, ej].reshape(nx, ny, cfg.n_headings)
    # Q(x, y, h) = w_s L_0 + w_c V + w_p P(the point reset_look_m along h).
    ax = X + cfg.reset_look_m * np.cos(Hh)
    ay = Y + cfg.reset_look_m * np.sin(Hh)
    ai = np.clip(((ax - lo[0]) / cell).astype(int), 0, nx - 1)
    aj = np.clip(((ay - lo[1]) / cell).astype(int), 0, ny - 1)
    ahead = place[ai, aj].reshape(nx, ny, cfg.n_headings)
    gain_t = (
        limits.clamp_translation_gain(limits.translation_gain_max) if cfg.translation_gain else 1.0
    )
    if cfg.weight_expected or cfg.reset_weight_expected or cfg.turn_model_table == "start":
        expected, start = build_expected(
            free, curv, X, Y, Hh, lo, cell, nx, ny, limits, gain_t, cfg
        )
    else:  # not read: skip the build
        expected = start = np.zeros_like(best)
    value = (
        cfg.reset_weight_straight * free[len(curv) // 2]
        + cfg.reset_weight_curved * best
        + cfg.reset_weight_place * ahead
        + cfg.reset_weight_expected * expected
        + cfg.reset_weight_next * next_room[len(curv) // 2]
    )
    end_table = start if cfg.turn_model_table == "start" else value
    policy = (
        build_turn_policy(
            end_table, turn_stretch(limits, cfg.model_turn_rate_deg_s), cfg.turn_policy_steps
        )[0]
        if cfg.turn_policy
        else np.zeros((2, 1, 1, 1, 1), dtype=np.int8)
    )
    tables = LookaheadTables(
        x0=float(lo[0]),
        y0=float(lo[1]),
        cell_m=cell,
        nx=nx,
        ny=ny,
        dist=dist,
        fine=fine,
        free=free,
        best=best,
        place=place,
        value=value.astype(np.float32),
        curvatures=curv,
        expected=expected.astype(np.float32),
        start=start.astype(np.float32),
        turn_policy=policy,
        thresh_m=thresh,
        approach=approach,
        reset_room=reset_room,
        next_room=next_room.astype(np.float32),
    )
    if len(_CACHE) > 16:
        _CACHE.clear()
    _CACHE[key] = tables
    return tables


def turn_stretch(limits: Limits, turn_rate_deg_s: float) -> tuple[float, float]:
    """(a, b): a virtual turn of theta in place ends as a real turn in [a theta, b theta].

    The walker turns its real heading at w until the virtual heading has turned theta;
    an injection r against the turn makes the virtual heading turn at w + r, one with
    it at w - r, so the real turn is theta w / (w + r_against) ... theta w / (w - r_with).
    """
    w = math.radians(turn_rate_deg_s)
    r_with = min(limits.allowed_rate_rad_s(0.0, w, 1.0), 0.95 * w)
    r_against = limits.allowed_rate_rad_s(0.0, w, -1.0)
    return w / (w + r_against), w / (w - r_with)


def build_expected(
    free: np.ndarray,
    curv: np.ndarray,
    X: np.ndarray,
    Y: np.ndarray,
    Hh: np.ndarray,
    lo: np.ndarray,
    cell: float,
    nx: int,
    ny: int,
    limits: Limits,
    gain_t: float,
    cfg: LookaheadConfig,
) -> tuple[np.ndarray, np.ndarray]:
    """(E, S): the expected real metres walked before the next reset, mid-segment and from
    a segment's start.

    The walker model of the field's paths: straight virtual segments of U(a, b) m
    (real length / the translation gain), then a turn in place U(-180, 180) deg whose
    real end the controller moves within ``turn_stretch``; on each segment the
    controller holds the best of the curvatures k_j.  Dynamic programming over
    ``model_segments`` segments on the tables' grid:

    - S(p) = max_j E_l[ L_j(p) if L_j(p) < l else l + T(arc_j(p, l)) ], l ~ U(a, b)/g;
    - T(p) = E_theta max_{r in [a' theta, b' theta]} S(x, y, h + r);
    - E(p) as S with l the remaining length of a segment entered at random
      (density proportional to P(length > l)).
    """
    n_h = free.shape[3]
    n_states = nx * ny * n_h
    a_m, b_m = cfg.model_segment_m
    nq = cfg.model_length_samples
    q = (np.arange(nq) + 0.5) / nq
    fresh_l = (a_m + (b_m - a_m) * q) / gain_t
    fresh_w = np.full(nq, 1.0 / nq)
    resid_l = b_m * q / gain_t  # remaining length: density prop. to the survival function
    surv = np.clip((b_m - b_m * q) / (b_m - a_m), 0.0, 1.0)
    resid_w = surv / surv.sum()
    free_flat = free.reshape(len(curv), n_states).astype(float)

    def ends(lengths: np.ndarray) -> np.ndarray:
        """(K, nq, S) flat state index of the arc's end (clipped to the grid)."""
        out = np.empty((len(curv), len(lengths), n_states), dtype=np.int64)
        for kk, k in enumerate(curv):
            for li, length in enumerate(lengths):
                ex, ey, eh = _arc_arrays(X, Y, Hh, float(k), float(length))
                i = np.clip(((ex - lo[0]) / cell).astype(int), 0, nx - 1)
                j = np.clip(((ey - lo[1]) / cell).astype(int), 0, ny - 1)
                hh = np.round((eh % _TWO_PI) / _TWO_PI * n_h).astype(int) % n_h
                out[kk, li] = (i * ny + j) * n_h + hh
        return out

    fresh_end, resid_end = ends(fresh_l), ends(resid_l)

    def segment(
        t_val: np.ndarray, lengths: np.ndarray, weights: np.ndarray, end: np.ndarray
    ) -> np.ndarray:
        best = np.zeros(n_states)
        for kk in range(len(curv)):
            fk = free_flat[kk]
            acc = np.zeros(n_states)
            for li, (length, wt) in enumerate(zip(lengths, weights, strict=True)):
                acc += wt * np.where(fk < length, fk, length + t_val[end[kk, li]])
            best = np.maximum(best, acc)
        return best

    sa, sb = turn_stretch(limits, cfg.model_turn_rate_deg_s)
    thetas = -math.pi + _TWO_PI * (np.arange(cfg.model_turn_samples) + 0.5) / cfg.model_turn_samples
    step = _TWO_PI / n_h
    windows = []
    for th in thetas:
        lo_b, hi_b = sorted((sa * th / step, sb * th / step))
        windows.append(range(math.ceil(lo_b - 0.5), math.floor(hi_b + 0.5) + 1))
    t_val = np.zeros(n_states)
    s_val = np.zeros((nx, ny, n_h))
    for _ in range(cfg.model_segments):
        s_val = segment(t_val, fresh_l, fresh_w, fresh_end).reshape(nx, ny, n_h)
        if cfg.turn_policy:  # the controller does not know the turn: the closed-loop value
            t_val = build_turn_policy(s_val, (sa, sb), cfg.turn_policy_steps)[1].ravel()
            continue
        acc = np.zeros((nx, ny, n_h))
        for win in windows:
            acc += np.max([np.roll(s_val, -o, axis=2) for o in win], axis=0)
        t_val = (acc / len(windows)).ravel()
    return segment(t_val, resid_l, resid_w, resid_end).reshape(nx, ny, n_h), s_val


def build_turn_policy(
    end_value: np.ndarray, stretch: tuple[float, float], steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """The closed-loop injection during a turn in place, by dynamic programming on the turn.

    The walker model's turn is U(0, 180) deg (virtual) in either direction d; in
    ``turn_policy_steps`` steps of dphi, the turn ends in step m with hazard
    1 / (steps - m).  Each step the controller injects with the turn (the real heading
    advances d b dphi) or against it (d a dphi), (a, b) = ``turn_stretch``.  With
    ``end_value`` (nx, ny, n_h) the value of the heading the turn ends at:

    - G_m(h) = max_s [ z_m V(h_s) + (1 - z_m) G_{m+1}(h_s) ],  h_s = h + d stretch_s dphi;

    returns argmax_s as (2 [d = +1, -1], steps, nx, ny, n_h) int8, +1 = with the turn, and
    the expected end value of a turn starting at h, (G_0(d = +1) + G_0(d = -1)) / 2.
    """
    n_h = end_value.shape[2]
    dphi = math.pi / steps
    bins = dphi / (_TWO_PI / n_h)
    sa, sb = stretch
    out = np.empty((2, steps, *end_value.shape), dtype=np.int8)
    v = end_value.astype(float)
    g0 = np.zeros_like(v)
    for di, d in enumerate((1.0, -1.0)):
        g_next = v
        for m in reversed(range(steps)):
            z = 1.0 / (steps - m)
            w_next = z * v + (1.0 - z) * g_next
            with_turn = _shift_headings(w_next, d * sb * bins)
            against = _shift_headings(w_next, d * sa * bins)
            out[di, m] = np.where(with_turn >= against, 1, -1)
            g_next = np.maximum(with_turn, against)
        g0 += 0.5 * g_next
    return out, g0


def _shift_headings(a: np.ndarray, bins: float) -> np.ndarray:
    """out[..., h] = a at heading index h + bins (fractional: linear, circular)."""
    f = math.floor(bins)
    t = bins - f
    return (1.0 - t) * np.roll(a, -f, axis=-1) + t * np.roll(a, -(f + 1), axis=-1)


def _arc_arrays(
    x: np.ndarray, y: np.ndarray, h: np.ndarray, k: float, s: float | np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """arc_point for arrays of poses."""
    if abs(k) < 1e-9:
        return x + s * np.cos(h), y + s * np.sin(h), h
    return (
        x + (np.sin(h + k * s) - np.sin(h)) / k,
        y - (np.cos(h + k * s) - np.cos(h)) / k,
        h + k * s,
    )


def free_walks_from(
    tb: LookaheadTables,
    x: float,
    y: float,
    hs: np.ndarray,
    horizon_m: float,
    approach: bool | None = None,
) -> np.ndarray:
    """(K, len(hs)): L_k marched from the exact pose (x, y, hs) on the fine distance grid,
    by the tables' rule (threshold, or approach: only while coming closer) unless
    ``approach`` says which."""
    fc = tb.cell_m / tb.fine
    s = fc * np.arange(1, math.ceil(horizon_m / fc) + 1)  # (S,)
    k = tb.curvatures[:, None, None]  # (K, 1, 1)
    h = hs[None, :, None]
    ks = np.where(np.abs(k) < 1e-9, 1.0, k)
    px = np.where(np.abs(k) < 1e-9, x + s * np.cos(h), x + (np.sin(h + ks * s) - np.sin(h)) / ks)
    py = np.where(np.abs(k) < 1e-9, y + s * np.sin(h), y - (np.cos(h + ks * s) - np.cos(h)) / ks)
    ii = np.floor((px - tb.x0) / fc).astype(int)
    jj = np.floor((py - tb.y0) / fc).astype(int)
    nxf, nyf = tb.dist.shape
    ok = (ii >= 0) & (ii < nxf) & (jj >= 0) & (jj < nyf)
    dd = np.where(ok, tb.dist[np.clip(ii, 0, nxf - 1), np.clip(jj, 0, nyf - 1)], -1.0)
    hit = dd < tb.thresh_m
    if tb.approach if approach is None else approach:
        i0 = min(max(int((x - tb.x0) / fc), 0), nxf - 1)
        j0 = min(max(int((y - tb.y0) / fc), 0), nyf - 1)
        prev = np.concatenate(
            [np.broadcast_to(tb.dist[i0, j0], (*dd.shape[:2], 1)), dd[..., :-1]], axis=2
        )
        hit &= (dd < prev) | (dd < 0.0)
    # The table's rule: the walk ends one step before the first hit (none: the horizon).
    return np.where(hit.any(axis=2), fc * hit.argmax(axis=2), horizon_m)


def arc_point(x: float, y: float, h: float, k: float, s: float) -> tuple[float, float, float]:
    """The pose after walking s metres from (x, y, h) at curvature k."""
    if abs(k) < 1e-9:
        return x + s * math.cos(h), y + s * math.sin(h), h
    return (
        x + (math.sin(h + k * s) - math.sin(h)) / k,
        y - (math.cos(h + k * s) - math.cos(h)) / k,
        h + k * s,
    )


class LookaheadController(PoseController[LookaheadConfig]):
    """Pick the steering whose predicted walk puts the next reset furthest away."""

    name = "lookahead"
    _tables: LookaheadTables | None = None
    _room_id = -1

    def default_config(self) -> LookaheadConfig:
        return LookaheadConfig()

    _turned_v = 0.0  # virtual yaw turned so far in the current turn in place (rad)
    _people_grid: tuple[np.ndarray, ...] | None = None

    def reset_state(self) -> None:
        """Between runs (the tables are kept)."""
        self._turned_v = 0.0

    def prepare(self) -> None:
        """Build the room's tables now (a second or so), not in the first frame that needs
        them (a session calls this before its loop starts)."""
        if self.room is not None:
            self.tables(self.room)

    def tables(self, room: RoomBoundary) -> LookaheadTables:
        if self._tables is None or self._room_id != id(room):
            self._tables = build_tables(
                room, self.limits, self.resetter.config.buffer_m, self.config
            )
            self._room_id = id(room)
        return self._tables

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        xy, heading, room = pose_room(self.name, self.room, obs, motion)
        if not room.contains(xy):
            return outside_room(xy, heading, room, self.limits, motion)
        tb = self.tables(room)
        x, y = float(xy[0]), float(xy[1])
        others = self._others(obs)
        # 3. Reset: the wall (or another walker) ahead within the buffer.
        nearest = room.nearest(xy)
        wall = self.resetter.check_pose(xy, heading, room, nearest=nearest)
        person = self._person_ahead(x, y, heading, others)
        if wall is not None or person is not None:
            self._turned_v = 0.0
            return Steering(0.0, reset=self._reset(tb, x, y, heading, nearest[1], person, others))
        v, w = motion.linear_speed_m_s, motion.angular_speed_rad_s
        lim = self.limits
        if abs(v) >= self.config.walking_threshold_m_s:
            self._turned_v = 0.0
            k = self._walking(tb, x, y, heading, others)
            gt = lim.translation_gain_max if self.config.translation_gain else 1.0
            return Steering(
                lim.clamp_rate(k * abs(v), v, w),
                gains={"curvature": k},
                translation_gain=lim.clamp_translation_gain(gt),
            )
        if abs(w) > 1e-6:
            if self.config.turn_policy:
                m = min(
                    int(abs(self._turned_v) / (math.pi / self.config.turn_policy_steps)),
                    self.config.turn_policy_steps - 1,
                )
                i, j = tb.index(x, y)
                d = 1.0 if w > 0.0 else -1.0
                s = d * float(tb.turn_policy[0 if d > 0 else 1, m, i, j, tb.heading_index(heading)])
            else:
                s = self._turning(tb, x, y, heading, w)
            rate = s * lim.allowed_rate_rad_s(v, w, s) if s != 0.0 else 0.0
            self._turned_v += (w - rate) * motion.dt_s
            return Steering(rate, gains={"turn_sign": s})
        self._turned_v = 0.0
        return Steering(0.0)

    def _walking(
        self,
        tb: LookaheadTables,
        x: float,
        y: float,
        h: float,
        others: list[tuple[np.ndarray, np.ndarray]],
    ) -> float:
        """1. The curvature of least cost J_j."""
        cfg = self.config
        i, j = tb.index(x, y)
        hi = tb.heading_index(h)
        best_k, best_cost = 0.0, math.inf
        meet, overlap = self._people(tb, x, y, h, others) if others else (None, None)
        for kk, k in enumerate(tb.curvatures):
            free = min(float(tb.free[kk, i, j, hi]), cfg.horizon_m)
            if meet is not None and cfg.others_as_walls:
                free = min(free, float(meet[kk]))
            ex, ey, _ = arc_point(x, y, h, float(k), cfg.look_m)
            ei, ej = tb.index(ex, ey)
            eh = tb.heading_index(h + float(k) * cfg.look_m)
            cost = -free - cfg.weight_place * float(tb.place[ei, ej])
            if cfg.weight_next and tb.next_room is not None:
                cost -= cfg.weight_next * float(tb.next_room[kk, i, j, hi])
            cost -= cfg.weight_value * float(tb.value[ei, ej, eh])
            if cfg.weight_expected:
                ahead = free if free < cfg.look_m else cfg.look_m + float(tb.expected[ei, ej, eh])
                cost -= cfg.weight_expected * ahead
            if overlap is not None:
                cost += cfg.weight_user * float(overlap[kk])
            if cost < best_cost - 1e-9:
                best_k, best_cost = float(k), cost
        return best_k

    def _turning(self, tb: LookaheadTables, x: float, y: float, h: float, w: float) -> float:
        """2. The injection sign that moves the predicted end of the turn to a higher V."""
        cfg = self.config
        i, j = tb.index(x, y)
        hp = h + w * cfg.turn_predict_s
        d = math.radians(cfg.turn_probe_deg)
        table = tb.value if cfg.turn_uses_value else tb.best
        left = float(table[i, j, tb.heading_index(hp + d)])
        right = float(table[i, j, tb.heading_index(hp - d)])
        if abs(left - right) < 1e-6:
            return 0.0
        return 1.0 if left > right else -1.0

    def _reset(
        self,
        tb: LookaheadTables,
        x: float,
        y: float,
        h: float,
        q: np.ndarray,
        person: np.ndarray | None,
        others: list[tuple[np.ndarray, np.ndarray]],
    ) -> ResetRequest:
        """3. Turn to the away-facing heading of largest V."""
        i, j = tb.index(x, y)
        n = tb.best.shape[2]
        hs = _TWO_PI * np.arange(n) / n
        away = np.array([x - float(q[0]), y - float(q[1])])
        if person is not None:
            away = np.array([x - float(person[0]), y - float(person[1])])
        norm = math.hypot(float(away[0]), float(away[1]))
        facing = (
            (np.cos(hs) * away[0] + np.sin(hs) * away[1]) > 0.0 if norm > 1e-9 else np.ones(n, bool)
        )
        value = self._reset_value(tb, x, y, h, hs, others) if self.config.reset_exact else None
        if value is None:
            value = tb.value[i, j].astype(float)
        score = np.where(facing, value, -np.inf)
        if not np.any(np.isfinite(score)):
            score = value
        target = float(hs[int(np.argmax(score))])
        turn = math.atan2(math.sin(target - h), math.cos(target - h))
        floor = math.radians(self.resetter.config.min_turn_deg)
        if abs(turn) < floor:
            turn = floor if turn >= 0.0 else -floor
        return ResetRequest(
            kind="lookahead",
            turn_rad=turn,
            reason="person ahead" if person is not None else "wall ahead",
        )

    def _reset_value(
        self,
        tb: LookaheadTables,
        x: float,
        y: float,
        h: float,
        hs: np.ndarray,
        others: list[tuple[np.ndarray, np.ndarray]],
    ) -> np.ndarray:
        """Q of each heading at the exact pose (``reset_exact``), minus the overlap of the
        straight walk after the reset with the other walkers' predictions."""
        cfg = self.config
        rule = True if cfg.reset_rule == "approach" else None
        free = free_walks_from(tb, x, y, hs, cfg.horizon_m, approach=rule)
        ax = x + cfg.reset_look_m * np.cos(hs)
        ay = y + cfg.reset_look_m * np.sin(hs)
        ai = np.clip(((ax - tb.x0) / tb.cell_m).astype(int), 0, tb.nx - 1)
        aj = np.clip(((ay - tb.y0) / tb.cell_m).astype(int), 0, tb.ny - 1)
        value = (
            cfg.reset_weight_straight * free[len(tb.curvatures) // 2]
            + cfg.reset_weight_curved * free.max(axis=0)
            + cfg.reset_weight_place * tb.place[ai, aj]
        )
        if cfg.reset_weight_next and tb.reset_room is not None:
            run = free[len(tb.curvatures) // 2]
            ni = np.clip(((x + run * np.cos(hs) - tb.x0) / tb.cell_m).astype(int), 0, tb.nx - 1)
            nj = np.clip(((y + run * np.sin(hs) - tb.y0) / tb.cell_m).astype(int), 0, tb.ny - 1)
            value = value + cfg.reset_weight_next * tb.reset_room[ni, nj]
        if cfg.reset_weight_expected:
            i, j = tb.index(x, y)
            value = value + cfg.reset_weight_expected * tb.expected[i, j]
        if others and (cfg.reset_weight_user or cfg.others_as_walls):
            turn = np.abs(np.arctan2(np.sin(hs - h), np.cos(hs - h)))
            t_turn = turn / math.radians(90.0)  # the reset's turn at 90 deg/s, standing
            ts = np.arange(0.5, cfg.predict_others_s + 1e-9, 0.5)
            px = x + ts[None, :] * np.cos(hs)[:, None]  # (n_h, T), 1 m/s after the turn
            py = y + ts[None, :] * np.sin(hs)[:, None]
            tt = t_turn[:, None] + ts[None, :]
            near = np.zeros((len(hs), len(ts)), dtype=bool)
            overlap = np.zeros(len(hs))
            for p, u in others:
                ox, oy = p[0] + u[0] * tt, p[1] + u[1] * tt
                close = np.hypot(px - ox, py - oy) < cfg.person_clearance_m
                overlap += 0.5 * close.sum(axis=1)
                near |= close
            value = value - cfg.reset_weight_user * overlap
            if cfg.others_as_walls:  # the straight walk ends at the first predicted meeting
                straight = free[len(tb.curvatures) // 2]
                meet = np.where(near.any(axis=1), ts[near.argmax(axis=1)] - 0.5, np.inf)
                value = value - cfg.reset_weight_straight * (straight - np.minimum(straight, meet))
        return np.asarray(value, dtype=float)

    # Multi-user terms (4.).
    @staticmethod
    def _others(obs: Observation) -> list[tuple[np.ndarray, np.ndarray]]:
        if obs.others_xy is None or len(obs.others_xy) == 0:
            return []
        vel = (
            obs.others_velocity_xy
            if obs.others_velocity_xy is not None
            else np.zeros_like(obs.others_xy)
        )
        return [
            (np.asarray(p, float), np.asarray(u, float))
            for p, u in zip(obs.others_xy, vel, strict=True)
        ]

    def _person_ahead(
        self, x: float, y: float, h: float, others: list[tuple[np.ndarray, np.ndarray]]
    ) -> np.ndarray | None:
        # The field's trigger (OpenRDW): the buffer plus two bodies of 0.25 m, < 89 deg.
        trigger = self.resetter.config.buffer_m + 0.5
        if not others:
            return None
        return person_ahead(np.array([x, y]), h, np.array([p for p, _ in others]), trigger)

    def _people(
        self,
        tb: LookaheadTables,
        x: float,
        y: float,
        h: float,
        others: list[tuple[np.ndarray, np.ndarray]],
    ) -> tuple[np.ndarray, np.ndarray]:
        """For each candidate curvature, along its predicted arc (1 m/s) against the other
        walkers' constant-velocity predictions (every 0.25 s up to predict_others_s):

        - meet: metres walked before the arc comes within ``person_clearance_m`` of one
          (inf: never);
        - overlap: metres of the arc within it, sampled every 0.5 s.
        """
        cfg = self.config
        if self._people_grid is None:  # the time samples and curvatures (fixed per config)
            ts = 0.25 * np.arange(1, math.floor(cfg.predict_others_s / 0.25 + 1e-9) + 1)
            k = tb.curvatures[:, None]
            self._people_grid = (
                ts,
                np.where(np.abs(k) < 1e-9, 1.0, k) * ts,  # k s
                np.where(np.abs(k) < 1e-9, 1.0, k),
                np.abs(k) < 1e-9,
                np.isclose(ts % 0.5, 0.0),  # the samples at 0.5 s, 1.0 s, ...
            )
        ts, kts, ks, straight, half = self._people_grid
        px = np.where(straight, x + ts * math.cos(h), x + (np.sin(h + kts) - math.sin(h)) / ks)
        py = np.where(straight, y + ts * math.sin(h), y - (np.cos(h + kts) - math.cos(h)) / ks)
        pos = np.array([p for p, _ in others], dtype=float)  # (N, 2)
        vel = np.array([u for _, u in others], dtype=float)
        ox = pos[:, 0, None] + vel[:, 0, None] * ts  # (N, T)
        oy = pos[:, 1, None] + vel[:, 1, None] * ts
        d = np.hypot(px[:, None, :] - ox[None], py[:, None, :] - oy[None])  # (K, N, T)
        close = d < cfg.person_clearance_m
        any_t = close.any(axis=1)  # (K, T)
        meet = np.where(any_t.any(axis=1), ts[any_t.argmax(axis=1)] - 0.25, np.inf)
        overlap = 0.5 * close[:, :, half].sum(axis=(1, 2))
        return meet, overlap.astype(float)
