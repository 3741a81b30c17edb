"""The dissertation's potential field-based redirected-walking mechanism (Ch. VI-B.3 to VI-B.5).

A relative controller: it needs only the laser scan (laser frame = body frame, FLU).

1. Target direction: the sum of the range vectors (eq. 6.2), ``F = sum_i r_i u_i``,
   which points toward open space (Fig. 67-69).  A beam with no return counts as
   the maximum range (Fig. 67 caption); too-close returns count as the minimum
   range; NaN beams are dropped.  ``theta = atan2(F_y, F_x)`` (eq. 6.3), the
   angle from the heading to the target (+ = left in FLU; the dissertation's
   NED/FRD angles are clockwise-positive, and every rule below is odd in theta,
   so the mirror maps it onto itself).
2. The two overrides of Fig. 72:
   - front (latched): if the range straight ahead < 10.0 m and |theta| < 5 deg, the target
     becomes the opposite of the heading, signed by theta: the coefficient is
     +-1, and this holds until the front range exceeds 10.0 m again;
   - near: if the smallest range < 4.0 m, the target is directly opposite that
     range vector.  (Which override wins when both hold is not stated; we follow
     the text's order, near first, so a close side wall is never turned into;
     ``front_first`` flips it -- the front latch still updates either way.  When
     the nearest return is within 5 deg of straight ahead, "opposite" is +-180 deg and
     its sign would flip with noise; we keep the last steering direction -- our choice.)
3. Rate: the largest of the 1.0 deg/s baseline, 13.0 x |v| (eq. 6.4, deg/s per
   m/s) and 0.2 x |omega| (eq. 6.5), times the coefficient sin(theta / 2), with no
   clamp (the dissertation omits it, Ch. VI-B.4).  The gains come from the limits
   preset, so ``imperceptible`` runs the same logic at 7.64 deg/m with caps.

Bad scans are defined behaviour: all beams without a return (open space) or all
invalid (a failed sensor) give the baseline rate only, in the last steering
direction, and ``Steering.fault`` says which.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.redirect.base import Observation, Steering, UserMotion
from freewalk.redirect.limits import Limits
from freewalk.redirect.resets import Resetter


@dataclass(frozen=True)
class PotentialFieldConfig:
    """Fig. 72 thresholds (Ch. VI-B.5)."""

    near_range_m: float = 4.0
    front_range_m: float = 10.0
    front_angle_deg: float = 5.0
    front_halfwidth_deg: float = 0.5  # beams counted as "the front step" (0 deg +- this)
    ambiguous_deg: float = 5.0  # near override: nearest return within this of straight ahead
    front_first: bool = False  # which override wins when both hold (text order: near first)


class PotentialFieldController:
    """Steer toward the sum of the range vectors with coefficient sin(theta / 2)."""

    name = "potential-field"
    needs_scan = True
    needs_pose = False

    def __init__(
        self,
        limits: Limits,
        config: PotentialFieldConfig | None = None,
        resetter: Resetter | None = None,
    ) -> None:
        self.limits = limits
        self.config = config or PotentialFieldConfig()
        self.resetter = resetter or Resetter()
        self._trig: tuple[tuple[float, float, int], np.ndarray, np.ndarray, np.ndarray] | None
        self._trig = None
        self.reset_state()

    def reset_state(self) -> None:
        self._front_sign = 0.0  # latched front override (+1 / -1), 0 when off
        self._last_sign = 1.0

    def _beams(self, scan: LaserScan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """cos, sin of each beam angle and the front-beam mask, cached per scan layout."""
        key = (scan.angle_min_rad, scan.angle_increment_rad, scan.n_beams)
        if self._trig is None or self._trig[0] != key:
            a = scan.angle_min_rad + scan.angle_increment_rad * np.arange(scan.n_beams)
            half = max(
                math.radians(self.config.front_halfwidth_deg), 0.5 * abs(scan.angle_increment_rad)
            )
            self._trig = (key, np.cos(a), np.sin(a), np.abs(a) <= half + 1e-12)
        return self._trig[1], self._trig[2], self._trig[3]

    def _baseline_only(self, fault: str) -> Steering:
        rate = self._last_sign * self.limits.baseline_rad_s
        return Steering(rate, gains={"baseline": self.limits.baseline_rad_s}, fault=fault)

    def step(self, motion: UserMotion, obs: Observation) -> Steering:
        scan = obs.scan
        if scan is None:
            return self._baseline_only("no-scan")
        r = scan.ranges_m
        valid = ~np.isnan(r)
        # Failed sensor (all NaN) or open space (no return at all): baseline only.
        if not np.any(valid):
            return self._baseline_only("scan-invalid")
        if not np.any(valid & np.isfinite(r)):
            return self._baseline_only("scan-no-returns")
        # Reset when a return ahead is within the buffer.
        reset = self.resetter.check_scan(scan)
        if reset is not None:
            return Steering(0.0, reset=reset)
        # No return = max range (Fig. 67), too close = min range, NaN dropped.
        rr = np.where(r == np.inf, scan.range_max_m, r)
        rr = np.where(rr == -np.inf, scan.range_min_m, rr)
        rr = np.where(valid, rr, 0.0)
        cos_a, sin_a, front_mask = self._beams(scan)
        # Target = sum of the range vectors (eq. 6.2); its angle (eq. 6.3).
        fx, fy = float(rr @ cos_a), float(rr @ sin_a)
        theta0 = math.atan2(fy, fx)
        theta = self._override(theta0, rr, valid, front_mask, cos_a, sin_a)
        # Direction coefficient sin(theta / 2) (Fig. 70).
        coeff = math.sin(0.5 * theta)
        lim = self.limits
        base = lim.baseline_rad_s
        walk = lim.walking_rate_rad_s(motion.linear_speed_m_s)  # (eq. 6.4)
        turn = lim.turning_rate_rad_s(motion.angular_speed_rad_s, coeff)  # (eq. 6.5)
        rate = max(base, walk, turn) * coeff
        if coeff != 0.0:
            self._last_sign = 1.0 if coeff > 0 else -1.0
        return Steering(
            rate, gains={"baseline": base, "walking": walk, "turning": turn}, target_rad=theta
        )

    def _override(
        self,
        theta0: float,
        rr: np.ndarray,
        valid: np.ndarray,
        front_mask: np.ndarray,
        cos_a: np.ndarray,
        sin_a: np.ndarray,
    ) -> float:
        """The target angle after the two conditions of Fig. 72 (near first, then front)."""
        cfg = self.config
        fm = front_mask & valid
        front = float(rr[fm].min()) if np.any(fm) else math.inf
        # Front condition: latch +-1 until the front range is open again.
        if front >= cfg.front_range_m:
            self._front_sign = 0.0
        elif self._front_sign == 0.0 and abs(theta0) < math.radians(cfg.front_angle_deg):
            self._front_sign = 1.0 if theta0 >= 0.0 else -1.0
        front_theta = self._front_sign * math.pi if self._front_sign != 0.0 else None
        if cfg.front_first and front_theta is not None:
            return front_theta
        # Near condition: away from the nearest range vector.
        near = np.where(valid, rr, np.inf)
        i = int(np.argmin(near))
        if near[i] < cfg.near_range_m:
            theta = math.atan2(-sin_a[i], -cos_a[i])
            # Nearest return (almost) straight ahead: "opposite" is ambiguous; keep turning
            # the way we were (our choice, the same spirit as the front latch).
            if abs(theta) > math.pi - math.radians(cfg.ambiguous_deg):
                theta = self._last_sign * math.pi
            return theta
        return theta0 if front_theta is None else front_theta
