"""Small builders shared by the runtime tests."""

from __future__ import annotations

import numpy as np

from freewalk.core.pose import ResetState, VirtualPose
from freewalk.geometry.quaternion import q_from_euler


def make_pose(frame: int = 0, yaw_rad: float = 0.3) -> VirtualPose:
    """A pose with every field set to something recognisable."""
    return VirtualPose(
        t_s=frame / 60.0,
        frame=frame,
        position_m=np.array([1.0 + frame, 2.0, 0.0]),
        yaw_rad=yaw_rad,
        head_q=q_from_euler(0.05, -0.1, yaw_rad + 0.2),
        injected_yaw_rate_rad_s=0.01,
        injected_yaw_total_rad=0.5,
        reset=ResetState(active=False, kind="", count=2, remaining_rad=0.0),
        T_virtual_world_map=np.array([0.5, -0.25, 0.5]),
        T_map_base=np.array([3.0, 4.0, -0.2]),
    )
