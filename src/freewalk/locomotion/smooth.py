"""Continuous walking from one instrumented foot: each stride spread over the gait cycle.

The literal mechanism of Ch. V moves the virtual body only while the instrumented foot
swings (about 40 % of the gait cycle, at 2.5 x the walking speed) and holds it still for
the rest.  A person's body moves all the time.  This module turns the foot's footprints
into a continuous body track (our extension; ``mode="chv"`` keeps the literal one).

Model.  A foot lands where the body will be at the middle of the next stance (the foot
is placed under the hip; the simulator's gait follows the same rule).  So each footprint
is an anchor ``(t_mid, p)``: at ``t_mid = t_heel_strike + stance / 2`` the body is at the
footprint ``p``.  Between anchors the body moves at the stride's velocity: the last
swing's move over the gait cycle ``v = (p_k - p_toe_off) / T`` (T the last cycle; for a
first step from standing, the swing's duration over the swing fraction), turned with
the heading since the anchor:

    p_pred(t) = p_k + R(h(t) - h_k) v (t - t_mid - lag)

with ``lag`` a stated delay that trades latency for overshoot when the person stops.  The
extrapolation is bounded: until the next toe-off it goes at most ``stop_lead`` of a
stride past the footprint (a person who stops stands over their feet), and never more
than one gait cycle past the anchor, so the body stops within one stride.  A new
footprint that disagrees with the prediction does not make the body jump: the
difference goes into an offset that decays with ``blend_s``, at most ``catch_up`` (0.4) x
the walking speed (so the body never steps back, nor rushes ahead).

Latency: ``lag`` (0.1 s by default) plus the blend of prediction errors (``blend_s``).
Until a stride's velocity is known (standing, a first step) the track moves by the
foot's increments times the swing fraction (the foot's mean speed over a gait cycle),
and the rest is blended in once the footprint is down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from freewalk.errors import ConfigError

MODES = ("stride", "chv")


@dataclass(frozen=True)
class SmoothConfig:
    """mode: "stride" (continuous, the default) or "chv" (the literal Ch. V foot-driven
    body); lag_s: the stated delay of the prediction; blend_s: the time constant that
    absorbs prediction errors, at most ``catch_up`` x the walking speed (so the virtual
    speed stays within 1 + catch_up of the stride's); stop_lead: how far past the last
    footprint (in strides) the body may go before the next toe-off; cycle bounds: gait
    cycles outside them are not walking (a start, a stop, a shuffle); default_cycle_s:
    before one is measured; turn_with_heading: turn the stride's velocity with the heading
    since the footprint (a walking curve) or keep its direction."""

    mode: str = "stride"
    lag_s: float = 0.1
    blend_s: float = 0.3
    stop_lead: float = 0.25
    min_cycle_s: float = 0.5
    max_cycle_s: float = 2.5
    default_cycle_s: float = 1.1
    default_stance_fraction: float = 0.6
    catch_up: float = 0.4
    turn_with_heading: bool = True

    def validated(self) -> SmoothConfig:
        if self.mode not in MODES:
            raise ConfigError(
                f"locomotion smoothing mode must be one of {MODES}, got {self.mode!r}"
            )
        if not (self.blend_s > 0 and self.lag_s >= 0 and self.stop_lead >= 0):
            raise ConfigError("smoothing needs blend_s > 0, lag_s >= 0 and stop_lead >= 0")
        return self


class StrideSmoother:
    """One continuous track from footprints; ``update`` at every display frame."""

    def __init__(self, config: SmoothConfig | None = None) -> None:
        self.config = (config or SmoothConfig()).validated()
        self._anchor: tuple[float, float] | None = None  # footprint (x, y)
        self._t_mid = 0.0
        self._h_anchor = 0.0
        self._v = (0.0, 0.0)
        self._cycle = self.config.default_cycle_s
        self._stance = self.config.default_stance_fraction * self.config.default_cycle_s
        self._t_strike = -math.inf
        self._t_toe_off = -math.inf
        self._toe_off_xy: tuple[float, float] | None = None
        self._swing_since_anchor = False
        self._off = (0.0, 0.0)
        self._out: tuple[float, float] | None = None
        self._foot_prev: tuple[float, float] | None = None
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
        if self._toe_off_xy is not None and 0.1 <= swing_s <= cfg.max_cycle_s:
            x0, y0 = self._toe_off_xy
            self._v = ((xy[0] - x0) / cycle, (xy[1] - y0) / cycle)
        else:
            self._v = (0.0, 0.0)  # no swing seen: nothing to predict from
        self._anchor = xy
        self._t_mid = t_s + 0.5 * self._stance
        self._h_anchor = heading_rad
        self._swing_since_anchor = False
        if self._out is not None:
            # keep the output continuous: the change of prediction goes into the offset
            new = self._predicted(t_s, heading_rad)
            self._off = (self._out[0] - new[0], self._out[1] - new[1])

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

    def _predicted(self, t_s: float, heading_rad: float | None = None) -> tuple[float, float]:
        assert self._anchor is not None
        cfg = self.config
        dt = t_s - self._t_mid - cfg.lag_s
        speed = math.hypot(*self._v)
        if self._swing_since_anchor:
            cap = self._cycle  # walking on: up to one cycle past the footprint
        else:
            cap = cfg.stop_lead * self._cycle  # may be stopping: stay near the footprint
        dt = min(dt, cap)
        if speed == 0.0:
            return self._anchor
        c, s = 1.0, 0.0
        if heading_rad is not None and self.config.turn_with_heading:
            dh = heading_rad - self._h_anchor
            c, s = math.cos(dh), math.sin(dh)
        vx, vy = c * self._v[0] - s * self._v[1], s * self._v[0] + c * self._v[1]
        return (self._anchor[0] + vx * dt, self._anchor[1] + vy * dt)

    def update(
        self, t_s: float, foot_xy: tuple[float, float], heading_rad: float
    ) -> tuple[float, float]:
        """The body's position at frame time t_s (foot_xy: the literal mechanism's)."""
        if self.config.mode == "chv":
            return foot_xy
        dt = 0.0 if math.isnan(self._t) else max(0.0, t_s - self._t)
        self._t = t_s
        if self._anchor is None or self._v == (0.0, 0.0):
            # Standing or the first stride: follow the foot (nothing to predict from yet),
            # blending out any offset left.
            # the body moves at the foot's swing speed times the swing fraction (its mean
            # over the gait cycle); the rest is blended in once the footprint is down
            if self._out is None or self._foot_prev is None:
                self._out = foot_xy
            else:
                k = 1.0 - self._stance / self._cycle
                self._out = (
                    self._out[0] + k * (foot_xy[0] - self._foot_prev[0]),
                    self._out[1] + k * (foot_xy[1] - self._foot_prev[1]),
                )
            self._foot_prev = foot_xy
            self._off = (0.0, 0.0)
            return self._out
        self._foot_prev = foot_xy
        pred = self._predicted(t_s, heading_rad)
        # decay the offset, but never faster than the body walks (no stepping back)
        ox, oy = self._off
        n = math.hypot(ox, oy)
        if n > 0.0 and dt > 0.0:
            k = 1.0 - math.exp(-dt / self.config.blend_s)
            step = min(k * n, self.config.catch_up * max(math.hypot(*self._v), 0.2) * dt)
            f = (n - step) / n
            self._off = (ox * f, oy * f)
        self._out = (pred[0] + self._off[0], pred[1] + self._off[1])
        return self._out
