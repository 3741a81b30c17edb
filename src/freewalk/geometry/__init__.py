"""Pure geometry: quaternions (scalar first, Hamilton), SE(2) poses, angles, frames."""

from freewalk.geometry.angles import angle_diff, wrap_angle
from freewalk.geometry.se2 import (
    se2_apply,
    se2_compose,
    se2_from_matrix,
    se2_inverse,
    se2_matrix,
    se2_relative,
)

__all__ = [
    "angle_diff",
    "se2_apply",
    "se2_compose",
    "se2_from_matrix",
    "se2_inverse",
    "se2_matrix",
    "se2_relative",
    "wrap_angle",
]
