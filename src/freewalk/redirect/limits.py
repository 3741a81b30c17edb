"""Perceptual limits: the gains and caps every controller draws its rates from.

Two presets are applied to every controller alike, so that the benchmark compares
steering logic at equal gains:

``dissertation`` -- the dissertation's own constants (Ch. VI-B.4, eq. 6.4-6.5):
a walking term of 13.0 deg/s per m/s (13 deg/m, a curvature radius of 4.41 m),
a turning term of 0.2 x |omega| (a rotation gain of x1.2 / x0.8), a baseline of
1.0 deg/s (Razzaque's standing detection threshold, the dissertation's [44]),
and no cap (the potential-field mechanism omits the clamp; Ch. VI-B.4).

``imperceptible`` -- the field's detection thresholds as the toolkits use them
(Steinicke et al. 2010; RDWT/OpenRDW constants): curvature radius >= 7.5 m
(7.64 deg/m), rotation gain +49 % when steering with the user's own turn and
20 % against it, walking-induced rate capped at 15 deg/s and turning-induced
rate at 30 deg/s, baseline 1.0 deg/s (the same standing threshold; toolkit
controllers that have no baseline term ignore it).

Both presets allow translation gains of 0.86-1.26 (Steinicke et al. 2010; the
dissertation uses none, so this bound only matters to the controllers that do).
A frame's allowance is ``allowed_rate_rad_s``: the largest of the three terms
for that frame's motion; every controller clamps its output to it
(``clamp_rate``) and the simulation counts any frame above it (``violation``).

The rotation gain is applied to the measured real yaw rate (the dissertation's
eq. 6.5 form); the toolkits apply it to the head's frame-to-frame rotation,
which is the same at a frame's scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from freewalk.errors import ConfigError

DEG = math.pi / 180.0


@dataclass(frozen=True)
class Limits:
    """Gains (deg-based, as published) and caps for redirection rates."""

    name: str
    curvature_deg_per_m: float  # walking term: deg/s per m/s (eq. 6.4: 13.0)
    rotation_gain_with: float  # turning term when steering with the user's turn (eq. 6.5: 0.2)
    rotation_gain_against: float  # turning term when steering against it (eq. 6.5: 0.2)
    baseline_deg_s: float  # standing rate (1.0 deg/s, Razzaque via [44])
    walk_cap_deg_s: float = math.inf  # cap on the walking-induced rate
    turn_cap_deg_s: float = math.inf  # cap on the turning-induced rate
    translation_gain_min: float = 0.86  # virtual / real distance (Steinicke et al. 2010)
    translation_gain_max: float = 1.26

    @property
    def curvature_radius_m(self) -> float:
        return 180.0 / math.pi / self.curvature_deg_per_m

    def walking_rate_rad_s(self, speed_m_s: float) -> float:
        """|rate| from walking: curvature x speed, capped (eq. 6.4)."""
        return min(self.curvature_deg_per_m * abs(speed_m_s), self.walk_cap_deg_s) * DEG

    def turning_rate_rad_s(self, yaw_rate_rad_s: float, steer_sign: float) -> float:
        """|rate| from turning: gain x |omega|, capped (eq. 6.5).

        ``steer_sign`` is the sign of the injection the controller wants; when it
        equals the sign of the user's own turn the "with" gain applies.
        """
        with_turn = steer_sign * yaw_rate_rad_s > 0.0
        g = self.rotation_gain_with if with_turn else self.rotation_gain_against
        return min(g * abs(yaw_rate_rad_s) / DEG, self.turn_cap_deg_s) * DEG

    def allowed_rate_rad_s(
        self, speed_m_s: float, yaw_rate_rad_s: float, steer_sign: float
    ) -> float:
        """The largest |injection| these limits allow this frame for a rate of sign steer_sign.

        The largest of the three terms (baseline, walking, turning), each with its cap:
        the rule every controller is held to by the per-frame check (sim/rdw.py).
        """
        return max(
            self.baseline_rad_s,
            self.walking_rate_rad_s(speed_m_s),
            self.turning_rate_rad_s(yaw_rate_rad_s, steer_sign),
        )

    def clamp_rate(self, rate_rad_s: float, speed_m_s: float, yaw_rate_rad_s: float) -> float:
        """The rate cut to what the limits allow for this motion (sign kept)."""
        if rate_rad_s == 0.0:
            return 0.0
        s = 1.0 if rate_rad_s > 0.0 else -1.0
        return s * min(abs(rate_rad_s), self.allowed_rate_rad_s(speed_m_s, yaw_rate_rad_s, s))

    def clamp_translation_gain(self, gain: float) -> float:
        return min(self.translation_gain_max, max(self.translation_gain_min, gain))

    def violation(
        self, rate_rad_s: float, translation_gain: float, speed_m_s: float, yaw_rate_rad_s: float
    ) -> bool:
        """True when a frame's injection or translation gain exceeds the limits (1e-9 slack)."""
        s = 1.0 if rate_rad_s >= 0.0 else -1.0
        allowed = self.allowed_rate_rad_s(speed_m_s, yaw_rate_rad_s, s)
        tg_ok = (
            self.translation_gain_min - 1e-9
            <= translation_gain
            <= (self.translation_gain_max + 1e-9)
        )
        return abs(rate_rad_s) > allowed * (1.0 + 1e-9) + 1e-12 or not tg_ok

    @property
    def baseline_rad_s(self) -> float:
        return self.baseline_deg_s * DEG

    @property
    def max_rate_rad_s(self) -> float:
        """The largest rate these limits allow (inf when uncapped)."""
        return max(self.walk_cap_deg_s, self.turn_cap_deg_s, self.baseline_deg_s) * DEG


DISSERTATION = Limits(
    "dissertation",
    curvature_deg_per_m=13.0,
    rotation_gain_with=0.2,
    rotation_gain_against=0.2,
    baseline_deg_s=1.0,
)
IMPERCEPTIBLE = Limits(
    "imperceptible",
    curvature_deg_per_m=180.0 / math.pi / 7.5,
    rotation_gain_with=0.49,
    rotation_gain_against=0.2,
    baseline_deg_s=1.0,
    walk_cap_deg_s=15.0,
    turn_cap_deg_s=30.0,
)
PRESETS: dict[str, Limits] = {"dissertation": DISSERTATION, "imperceptible": IMPERCEPTIBLE}


def get_limits(limits: str | Limits) -> Limits:
    """A preset by name, or the Limits given."""
    if isinstance(limits, Limits):
        return limits
    try:
        return PRESETS[limits]
    except KeyError:
        raise ConfigError(
            f"unknown limits preset '{limits}'; choose one of {', '.join(PRESETS)}"
        ) from None
