"""VirtualPose: what the integrated session emits at every display frame.

Frames (docs/conventions.md, REP 103/105): the virtual world ``virtual_world`` is ENU-like
(z up, yaw counter-clockwise seen from above), the body ``base_link`` is FLU.  The
redirection controller owns ``T_virtual_world_map``: the planar pose of the room
(``map``) in the virtual world.  At the start of a session it is the identity, so
the real and the virtual path start at the same point (as in the dissertation's
Figures 73-78); every injected rotation turns it about the user, so its angle is
the total injected rotation (plus the initial heading offset, zero by default).

The JSON form (``schema`` = ``freewalk.virtual_pose/1``), one object per frame::

    {"schema": "freewalk.virtual_pose/1",
     "frame": 1234,                      # display frame index, from 0
     "t_s": 20.566667,                   # source clock, s
     "frame_id": "virtual_world", "child_frame_id": "base_link",
     "position_m": [x, y, z],            # virtual body (feet, z = 0) in virtual_world
     "yaw_rad": 0.52,                    # virtual body heading, CCW from +x
     "head_quaternion_wxyz": [w, x, y, z],  # head orientation in virtual_world
     "eye_height_m": 1.7,                # camera = position + [0, 0, eye_height]
     "injected_yaw_rate_rad_s": 0.017,   # >0: the world turns CCW about the user
     "injected_yaw_total_rad": 1.9,
     "reset": {"active": false, "kind": "", "count": 0, "remaining_rad": 0.0},
     "T_virtual_world_map": [x, y, theta],
     "T_map_base": [x, y, theta] | null,  # the system's estimate of the real pose
     "in_stance": true, "walking_enabled": true, "steering_ok": true}
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.errors import FormatError

SCHEMA = "freewalk.virtual_pose/1"


@dataclass(frozen=True)
class ResetState:
    """A reset in progress: the user turns in place while the world turns with them.

    kind is the reset strategy's name ('' when none is active); remaining_rad is the
    real turn still asked of the user (signed: >0 counter-clockwise); count is the
    number of resets started so far in the session.
    """

    active: bool = False
    kind: str = ""
    count: int = 0
    remaining_rad: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "active": self.active,
            "kind": self.kind,
            "count": self.count,
            "remaining_rad": self.remaining_rad,
        }


@dataclass(frozen=True, eq=False)
class VirtualPose:
    """The state of the virtual body and head at one display frame (see module docstring)."""

    t_s: float
    frame: int
    position_m: FloatArray  # (3,) virtual body in virtual_world
    yaw_rad: float
    head_q: FloatArray  # (4,) [w, x, y, z], head in virtual_world
    injected_yaw_rate_rad_s: float
    injected_yaw_total_rad: float
    reset: ResetState
    T_virtual_world_map: FloatArray  # (3,) [x, y, theta]
    T_map_base: FloatArray | None = None  # (3,) the estimated real pose
    in_stance: bool = True
    walking_enabled: bool = True  # False while the foot IMU is missing
    steering_ok: bool = True  # False while the laser is missing (baseline only)
    eye_height_m: float = 1.7
    extras: dict[str, float] = field(default_factory=dict)

    @property
    def T_virtual_world_base(self) -> FloatArray:
        """The virtual body's planar pose [x, y, yaw] in virtual_world."""
        return np.array([self.position_m[0], self.position_m[1], self.yaw_rad])

    def to_dict(self) -> dict[str, Any]:
        """The documented JSON object (module docstring)."""
        return {
            "schema": SCHEMA,
            "frame": self.frame,
            "t_s": self.t_s,
            "frame_id": "virtual_world",
            "child_frame_id": "base_link",
            "position_m": [float(v) for v in self.position_m],
            "yaw_rad": self.yaw_rad,
            "head_quaternion_wxyz": [float(v) for v in self.head_q],
            "eye_height_m": self.eye_height_m,
            "injected_yaw_rate_rad_s": self.injected_yaw_rate_rad_s,
            "injected_yaw_total_rad": self.injected_yaw_total_rad,
            "reset": self.reset.to_dict(),
            "T_virtual_world_map": [float(v) for v in self.T_virtual_world_map],
            "T_map_base": None if self.T_map_base is None else [float(v) for v in self.T_map_base],
            "in_stance": self.in_stance,
            "walking_enabled": self.walking_enabled,
            "steering_ok": self.steering_ok,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"), allow_nan=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, VirtualPose):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]


def _floats(obj: dict[str, Any], key: str, n: int, source: str) -> FloatArray:
    value = obj.get(key)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise FormatError(f"'{key}' is not a list of numbers", path=source) from exc
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise FormatError(f"'{key}' must be {n} finite numbers, got {value!r}", path=source)
    return arr


def pose_from_dict(obj: Any, source: str = "<pose>") -> VirtualPose:
    """Parse the JSON object of :meth:`VirtualPose.to_dict`; FormatError names what is wrong."""
    if not isinstance(obj, dict) or obj.get("schema") != SCHEMA:
        raise FormatError(f"not a {SCHEMA} object", path=source)
    try:
        reset_obj = obj["reset"]
        reset = ResetState(
            active=bool(reset_obj["active"]),
            kind=str(reset_obj["kind"]),
            count=int(reset_obj["count"]),
            remaining_rad=float(reset_obj["remaining_rad"]),
        )
        t_map_base = obj.get("T_map_base")
        pose = VirtualPose(
            t_s=float(obj["t_s"]),
            frame=int(obj["frame"]),
            position_m=_floats(obj, "position_m", 3, source),
            yaw_rad=float(obj["yaw_rad"]),
            head_q=_floats(obj, "head_quaternion_wxyz", 4, source),
            injected_yaw_rate_rad_s=float(obj["injected_yaw_rate_rad_s"]),
            injected_yaw_total_rad=float(obj["injected_yaw_total_rad"]),
            reset=reset,
            T_virtual_world_map=_floats(obj, "T_virtual_world_map", 3, source),
            T_map_base=None if t_map_base is None else _floats(obj, "T_map_base", 3, source),
            in_stance=bool(obj["in_stance"]),
            walking_enabled=bool(obj["walking_enabled"]),
            steering_ok=bool(obj["steering_ok"]),
            eye_height_m=float(obj["eye_height_m"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise FormatError(
            f"pose object is missing or has a bad field ({exc})", path=source
        ) from exc
    if not math.isfinite(pose.t_s) or not math.isfinite(pose.yaw_rad):
        raise FormatError("t_s and yaw_rad must be finite", path=source)
    return pose


def pose_from_json(text: str, source: str = "<pose>") -> VirtualPose:
    """Parse one pose JSON text."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(f"not valid JSON ({exc.msg})", path=source, line=exc.lineno) from exc
    return pose_from_dict(obj, source)
