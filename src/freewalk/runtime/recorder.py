"""The session recording: a ROS 2 bag (MCAP) written as the session runs.

Layout (REP 103/105 frames; ``freewalk.logs.rosbag.BagWriter`` flushes it at
least every second, so it stays readable up to the last flush if the process is
killed):

==========================  ==============================  ===============================
topic                       type                            content
==========================  ==============================  ===============================
/scan                       sensor_msgs/LaserScan           every scan, frame ``laser``
/imu/foot, /imu/foot/mag    sensor_msgs/Imu, MagneticField  every foot sample, ``foot_imu``
/imu/head, /imu/head/mag    sensor_msgs/Imu, MagneticField  every head sample, ``head_imu``
/tf                         tf2_msgs/TFMessage              every ``tf_every`` frames:
                                                            virtual_world -> map,
                                                            map -> base_link (estimate),
                                                            virtual_world -> base_link_virtual,
                                                            map -> base_link_truth (sim only)
/freewalk/session           std_msgs/String (JSON)          the run's settings, once
/freewalk/virtual_pose      std_msgs/String (JSON)          VirtualPose (pose.py schema),
                                                            every ``tf_every`` frames
==========================  ==============================  ===============================

Only the sensor topics are inputs of a replay; the rest is for evo, Foxglove and
rviz (e.g. ``evo_traj bag2 session /tf:map.base_link``) and for the viewer.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from freewalk.runtime.pose import VirtualPose
from freewalk.runtime.session import SensorEvent
from freewalk.sensors.messages import ImuSample, LaserScan

FloatArray = NDArray[np.float64]
TOPICS = {"laser": "/scan", "foot": "/imu/foot", "head": "/imu/head"}
STREAM_OF_TOPIC = {v: k for k, v in TOPICS.items()}
SESSION_TOPIC = "/freewalk/session"
POSE_TOPIC = "/freewalk/virtual_pose"


def _tf(x: float, y: float, yaw: float, z: float = 0.0) -> list[float]:
    """[x, y, z, qw, qx, qy, qz] of a planar pose."""
    return [x, y, z, math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]


class BagRecorder:
    """A session sink writing the sensor events and the poses to a ROS 2 bag folder."""

    def __init__(self, path: str | Path, meta: dict[str, Any], tf_every: int = 3,
                 truth: Callable[[], FloatArray | None] | None = None) -> None:
        from freewalk.logs.rosbag import BagWriter

        self.path = Path(path)
        self.writer = BagWriter(self.path, flush_interval_s=1.0)
        self.tf_every = max(1, tf_every)
        self.truth = truth
        self.writer.write_json(SESSION_TOPIC, 0.0, meta)

    def on_events(self, events: Sequence[SensorEvent]) -> None:
        w = self.writer
        for stream, msg in events:
            topic = TOPICS.get(stream)
            if topic is None:
                continue
            if isinstance(msg, LaserScan):
                w.write_scan(topic, msg, frame_id=msg.frame_id)
            elif isinstance(msg, ImuSample):
                w.write_imu(topic, msg)

    def on_frame(self, pose: VirtualPose) -> None:
        if pose.frame % self.tf_every:
            return
        w, t = self.writer, pose.t_s
        vm = pose.T_virtual_world_map
        w.write_tf(t, "virtual_world", "map", _tf(*(float(v) for v in vm)))
        if pose.T_map_base is not None:
            w.write_tf(t, "map", "base_link", _tf(*(float(v) for v in pose.T_map_base)))
        p = pose.position_m
        w.write_tf(t, "virtual_world", "base_link_virtual",
                   _tf(float(p[0]), float(p[1]), pose.yaw_rad))
        truth = self.truth() if self.truth is not None else None
        if truth is not None:
            w.write_tf(t, "map", "base_link_truth", _tf(*(float(v) for v in truth)))
        w.write_json(POSE_TOPIC, t, pose.to_dict())

    def close(self) -> None:
        self.writer.close()
