"""Continuous walking from one instrumented foot: each stride spread over the gait cycle.

The literal mechanism of Ch. V moves the virtual body only while the instrumented foot
swings (about 40 % of the gait cycle, at 2.5 x the walking speed) and holds it still for
the rest.  A person's body moves all the time.  This module turns the foot's footprints
into a continuous body track (our extension; ``mode="chv"`` keeps the literal one).

Model.  A foot lands where the body will be at the middle of the next stance (the foot
is placed under the hip; the simulator's gait follows the same rule).  So each footprint
is an anchor known *ahead* of its time: at heel strike t_k the footprint p_k says the
body will be at p_k at ``t_mid = t_k + stance / 2``.  The track

* from a heel strike to its anchor: runs in a straight line from where it is to p_k,
  arriving at t_mid (later when that would be faster than ``max_speed_ratio`` x the
  stride's speed, e.g. after a start from standing; never backwards: a footprint behind
  the track holds it where it is) -- no delay at all in steady walking;
* after the anchor: goes on at the stride's velocity ``v = (p_k - p_toe_off) / T`` (the
  last swing's move over the gait cycle T), turned with the heading since the strike,
  as far as the gait allows: ``stop_lead`` of a stride until the next toe-off (a person
  who stops stands over their feet), then ``swing_gain`` per metre the swinging foot has
  moved (a step on the spot, a turn in place, carries the body nowhere), at most one
  cycle past the anchor.

So the track stops within a fraction of a stride when the person stops, and its delay is
the stride's: a change of speed shows at the next footprint.  Until a stride's velocity
is known (standing, a first step) the track moves by the foot's increments times the
swing fraction (the foot's mean speed over a gait cycle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from freewalk.errors import ConfigError

MODES = ("stride", "chv")


@dataclass(frozen=True)
class SmoothConfig:
    """mode: "stride" (continuous, the default) or "chv" (the literal Ch. V foot-driven
    body); stop_lead: how far past the last footprint (in strides) the body may go before
    the next toe-off; swing_gain: how far it may go further per metre the swinging foot
    has moved (the steady gait needs about 0.4, the body's share of a stride in a swing),
    plus ``swing_lead`` of a stride (a foot that starts its swing slowly); soft_s: the
    track eases off this long before such a bound (at the stride's speed) rather than
    stopping dead;
    max_speed_ratio: the fastest the track may run to the next footprint, in strides'
    speeds; cycle bounds: gait cycles outside them are not walking (a start, a stop, a
    shuffle); default_cycle_s: before one is measured; turn_with_heading: turn the
    stride's velocity with the heading since the footprint (a walking curve) or keep its
    direction; start_speed_m_s / head_velocity_leak_s: while the foot cannot tell (standing,
    before the first stride), the body starts to move with the head's velocity (its
    horizontal acceleration, leakily integrated over head_velocity_leak_s) once that
    exceeds start_speed_m_s: a person starting to walk moves before the instrumented foot
    leaves the ground (a head without accelerometer gives none); past a footprint, the
    head's velocity change since it (a stop, a start) scales the stride's speed; use_head:
    off = the foot alone."""

    mode: str = "stride"
    stop_lead: float = 0.2
    swing_gain: float = 0.4
    swing_lead: float = 0.1
    soft_s: float = 0.2
    max_speed_ratio: float = 1.3
    min_catch_up_m_s: float = 0.8
    min_stride_m: float = 0.15
    min_cycle_s: float = 0.5
    max_cycle_s: float = 2.5
    default_cycle_s: float = 1.1
    default_stance_fraction: float = 0.6
    turn_with_heading: bool = True
    start_speed_m_s: float = 0.25
    head_velocity_leak_s: float = 1.0
    use_head: bool = True

    def validated(self) -> SmoothConfig:
        if self.mode not in MODES:
            raise ConfigError(
                f"locomotion smoothing mode must be one of {MODES}, got {self.mode!r}"
            )
        if not (self.stop_lead >= 0 and self.swing_gain >= 0 and self.max_speed_ratio > 0):
            raise ConfigError(
                "smoothing needs stop_lead >= 0, swing_gain >= 0 and max_speed_ratio > 0"
            )
        return self


class StrideSmoother:
    """One continuous track from footprints; ``update`` at every display frame."""

    def __init__(self, config: SmoothConfig | None = None) -> None:
        self.config = (config or SmoothConfig()).validated()
        self._anchor: tuple[float, float] | None = None  # the last footprint's target
        self._from = (0.0, 0.0)  # where the track was at the last heel strike
        self._t_from = 0.0
        self._t_anchor = 0.0  # when the track reaches the anchor
        self._h_anchor = 0.0
        self._v = (0.0, 0.0)
        self._cycle = self.config.default_cycle_s
        self._stance = self.config.default_stance_fraction * self.config.default_cycle_s
        self._t_strike = -math.inf
        self._t_toe_off = -math.inf
        self._toe_off_xy: tuple[float, float] | None = None
        self._swing_since_anchor = False
        self._ext: tuple[float, float] | None = None  # the track past the anchor
        self._ext_d = 0.0  # how far past it
        self._hv = (0.0, 0.0)  # the head's velocity estimate (m/s), last frame
        self._hv_anchor = (0.0, 0.0)  # ... at the last footprint
        self._foot_xy = (0.0, 0.0)
        self._out: tuple[float, float] | None = None
        self._foot_prev: tuple[float, float] | None = None
        self._follow = (0.0, 0.0)  # standing / first stride: where the foot carries the body
        self._t = math.nan

    # ---- gait events (from the foot samples) ---------------------------------------------

    def heel_strike(self, t_s: float, xy: tuple[float, float], heading_rad: float) -> None:
        """The instrumented foot has landed at xy (a new footprint)."""
        cfg = self.config
        cycle = t_s - self._t_strike
        walking = cfg.min_cycle_s <= cycle <= cfg.max_cycle_s
        if walking:
            self._cycle = cycle
        self._t_strike = t_s
        # the stride: this swing's move over the gait cycle (the last one measured, or the
        # swing's duration over the swing fraction for a first step from standing)
        swing_s = t_s - self._t_toe_off
        if not walking and 0.1 <= swing_s <= cfg.max_cycle_s:
            cycle = swing_s / (1.0 - self._stance / self._cycle)
        else:
            cycle = self._cycle
        self._v = (0.0, 0.0)  # no swing seen, or a step on the spot: nothing to predict from
        if self._toe_off_xy is not None and 0.1 <= swing_s <= cfg.max_cycle_s:
            x0, y0 = self._toe_off_xy
            if math.hypot(xy[0] - x0, xy[1] - y0) >= cfg.min_stride_m:
                self._v = ((xy[0] - x0) / cycle, (xy[1] - y0) / cycle)
        out = xy if self._out is None else self._out
        dx, dy = xy[0] - out[0], xy[1] - out[1]
        # the segment starts where the track was shown last (at that frame's time)
        t_from = t_s if math.isnan(self._t) else min(t_s, self._t)
        self._from, self._t_from, self._h_anchor = out, t_from, heading_rad
        self._swing_since_anchor = False
        self._ext = None
        self._hv_anchor = self._hv
        if self._v == (0.0, 0.0) or dx * self._v[0] + dy * self._v[1] <= 0.0:
            # the footprint is not ahead of the track: hold (never step back)
            self._anchor, self._t_anchor = out, t_s
            return
        speed = cfg.max_speed_ratio * max(math.hypot(*self._v), cfg.min_catch_up_m_s)
        self._anchor = xy
        self._t_anchor = t_s + max(0.5 * self._stance, math.hypot(dx, dy) / speed)

    def toe_off(self, t_s: float, xy: tuple[float, float]) -> None:
        """The instrumented foot has left the ground at xy (a swing starts)."""
        self._t_toe_off = t_s
        self._toe_off_xy = xy
        if self._t_strike > -math.inf:
            stance = t_s - self._t_strike
            if 0.2 * self._cycle <= stance <= 0.9 * self._cycle:
                self._stance = stance
        self._swing_since_anchor = True

    # ---- the track -----------------------------------------------------------------------

    def _track(self, t_s: float, heading_rad: float) -> tuple[float, float]:
        assert self._anchor is not None
        cfg = self.config
        if t_s < self._t_anchor:
            k = (t_s - self._t_from) / (self._t_anchor - self._t_from)
            k = min(1.0, max(0.0, k))
            (x0, y0), (x1, y1) = self._from, self._anchor
            return (x0 + k * (x1 - x0), y0 + k * (y1 - y0))
        speed = math.hypot(*self._v)
        if speed == 0.0:
            return self._anchor
        # after the footprint: on at the stride's speed, as far as the gait allows --
        # stop_lead of a stride until the next toe-off (a person who stops stands over
        # their feet), then swing_lead more and swing_gain per metre the swinging foot has
        # moved (a step on the spot carries nothing); the speed eases off over soft_s
        # before a bound rather than stopping dead at it
        if self._ext is None:
            self._ext, self._ext_d = self._anchor, 0.0
        n = 0.0
        bound = cfg.stop_lead * speed * self._cycle
        if self._swing_since_anchor and self._toe_off_xy is not None:
            (fx, fy), (x0, y0) = self._foot_xy, self._toe_off_xy
            n = math.hypot(fx - x0, fy - y0)
            bound += cfg.swing_lead * speed * self._cycle + cfg.swing_gain * n
            bound = min(bound, speed * self._cycle)
        dt = max(0.0, t_s - self._t) if not math.isnan(self._t) else 0.0
        ease = min(1.0, max(0.0, (bound - self._ext_d) / (speed * cfg.soft_s)))
        # the speed changes the head has felt since the footprint (a stop, a start, a slow
        # turn) before the next footprint can tell
        ux0, uy0 = self._heading_v(heading_rad)
        dvx, dvy = self._hv[0] - self._hv_anchor[0], self._hv[1] - self._hv_anchor[1]
        along = (dvx * ux0 + dvy * uy0) / speed
        v_now = min(max(0.0, speed + along), cfg.max_speed_ratio * speed)
        step = v_now * ease * dt
        if step <= 0.0:
            return self._ext
        if n >= 0.05:  # the way the foot swings (a turn, a step back, a step aside)
            ux, uy = (fx - x0) / n, (fy - y0) / n
        else:  # until it shows: the stride's way, turned with the heading
            vx, vy = self._heading_v(heading_rad)
            ux, uy = vx / speed, vy / speed
        self._ext_d += step
        self._ext = (self._ext[0] + step * ux, self._ext[1] + step * uy)
        return self._ext

    def _heading_v(self, heading_rad: float) -> tuple[float, float]:
        """The stride's velocity, turned with the heading since its footprint."""
        if not self.config.turn_with_heading:
            return self._v
        dh = heading_rad - self._h_anchor
        c, s = math.cos(dh), math.sin(dh)
        return (c * self._v[0] - s * self._v[1], s * self._v[0] + c * self._v[1])

    def update(
        self,
        t_s: float,
        foot_xy: tuple[float, float],
        heading_rad: float,
        head_velocity: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[float, float]:
        """The body's position at frame time t_s (foot_xy: the literal mechanism's;
        head_velocity: the head's horizontal velocity estimate in the same frame)."""
        if self.config.mode == "chv":
            return foot_xy
        self._foot_xy = foot_xy
        self._hv = head_velocity if self.config.use_head else (0.0, 0.0)
        if self._anchor is None or (self._v == (0.0, 0.0) and t_s >= self._t_anchor):
            # Standing or the first stride: follow the foot (nothing to predict from yet)
            # at the foot's swing speed times the swing fraction (its mean over the gait
            # cycle); the rest comes with the footprint
            if self._out is None or self._foot_prev is None:
                self._out = self._follow = foot_xy
            else:
                k = 1.0 - self._stance / self._cycle
                fx, fy = self._follow
                dx, dy = foot_xy[0] - self._foot_prev[0], foot_xy[1] - self._foot_prev[1]
                if dx == 0.0 and dy == 0.0 and not math.isnan(self._t):
                    # the foot stands: a start shows first in the head's velocity
                    hv = self._hv
                    if math.hypot(*hv) >= self.config.start_speed_m_s:
                        dt = max(0.0, t_s - self._t)
                        dx, dy, k = hv[0] * dt, hv[1] * dt, 1.0
                self._follow = (fx + k * dx, fy + k * dy)
                self._out = self._towards(self._follow, t_s)
        else:
            self._out = self._track(t_s, heading_rad)
            self._follow = self._out
        self._foot_prev = foot_xy
        self._t = t_s
        return self._out

    def _towards(self, target: tuple[float, float], t_s: float) -> tuple[float, float]:
        """The track moved toward target at no more than the catch-up speed (the foot's
        swing is uneven: the body's is not)."""
        assert self._out is not None
        cfg = self.config
        dt = 0.0 if math.isnan(self._t) else max(0.0, t_s - self._t)
        dx, dy = target[0] - self._out[0], target[1] - self._out[1]
        n = math.hypot(dx, dy)
        step = cfg.max_speed_ratio * cfg.min_catch_up_m_s * dt
        if n <= step:
            return target
        return (self._out[0] + dx * step / n, self._out[1] + dy * step / n)
