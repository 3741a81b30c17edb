"""Timestamped trajectories: planar poses [x, y, theta] over time."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from freewalk.core.types import FloatArray


@dataclass(frozen=True, eq=False)
class Trajectory2D:
    """Poses T_frame_child (N, 3) at times t_s (N,); ``frame`` names the parent frame."""

    t_s: FloatArray
    poses: FloatArray
    frame: str = "map"
    child_frame: str = "base_link"
    meta: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.t_s.ndim != 1 or self.poses.shape != (self.t_s.shape[0], 3):
            raise ValueError(f"t_s {self.t_s.shape} and poses {self.poses.shape} do not match")

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def positions_xy(self) -> FloatArray:
        return self.poses[:, :2]

    def path_length_m(self) -> float:
        """The summed distance between consecutive positions."""
        if len(self) < 2:
            return 0.0
        return float(np.sum(np.linalg.norm(np.diff(self.positions_xy, axis=0), axis=1)))
