"""Conversions between freewalk's messages and ROS messages (rosbags' typestore classes).

The bag side is ROS: sensor_msgs/LaserScan, sensor_msgs/Imu (+ sensor_msgs/MagneticField on
``<imu topic>/mag``), tf2_msgs/TFMessage, geometry_msgs/PoseStamped and std_msgs/String (JSON).
Both sides are already REP 103 (FLU bodies, ENU worlds), so nothing is rotated here: only
units of time (float seconds <-> sec + nanosec), quaternion order (w,x,y,z <-> x,y,z,w) and
"unknown orientation" (quaternion None <-> orientation_covariance[0] = -1, as sensor_msgs/Imu
documents) change.  Laser ranges are float32 in ROS: a round trip keeps them to float32.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from freewalk.core.messages import FloatArray, ImuSample, LaserScan

SCAN_TYPE = "sensor_msgs/msg/LaserScan"
IMU_TYPE = "sensor_msgs/msg/Imu"
MAG_TYPE = "sensor_msgs/msg/MagneticField"
TF_TYPE = "tf2_msgs/msg/TFMessage"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
STRING_TYPE = "std_msgs/msg/String"
ODOM_TYPE = "nav_msgs/msg/Odometry"


@dataclass(frozen=True, eq=False)
class TfSample:
    """One transform T_parent_child at t_s: translation (m) and quaternion [w, x, y, z]."""

    t_s: float
    parent: str
    child: str
    translation_m: FloatArray
    quaternion: FloatArray


@dataclass(frozen=True, eq=False)
class PoseSample:
    """A geometry_msgs/PoseStamped: position (m) and orientation [w, x, y, z] in frame_id."""

    t_s: float
    frame_id: str
    position_m: FloatArray
    quaternion: FloatArray


@dataclass(frozen=True, eq=False)
class OdomSample:
    """A nav_msgs/Odometry pose: T_frame_child, position (m) and orientation [w, x, y, z]."""

    t_s: float
    frame_id: str
    child_frame_id: str
    position_m: FloatArray
    quaternion: FloatArray


def stamp_ns(t_s: float) -> int:
    """Float seconds -> integer nanoseconds (rounded)."""
    return round(t_s * 1e9)


def to_time(ts: Any, t_s: float) -> Any:
    """A builtin_interfaces/Time for t_s (sec may be negative for negative times)."""
    sec, nsec = divmod(stamp_ns(t_s), 1_000_000_000)
    return ts.types["builtin_interfaces/msg/Time"](sec=int(sec), nanosec=int(nsec))


def from_time(stamp: Any) -> float:
    """A builtin_interfaces/Time -> float seconds (exact for times given to the nanosecond)."""
    return (int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)) / 1e9


def header(ts: Any, t_s: float, frame_id: str) -> Any:
    """A std_msgs/Header (with seq=0 when the typestore is ROS 1's)."""
    cls = ts.types["std_msgs/msg/Header"]
    if "seq" in cls.__dataclass_fields__:
        return cls(seq=0, stamp=to_time(ts, t_s), frame_id=frame_id)
    return cls(stamp=to_time(ts, t_s), frame_id=frame_id)


def _vec3(ts: Any, v: FloatArray) -> Any:
    return ts.types["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _quat(ts: Any, q_wxyz: FloatArray) -> Any:
    return ts.types["geometry_msgs/msg/Quaternion"](
        x=float(q_wxyz[1]), y=float(q_wxyz[2]), z=float(q_wxyz[3]), w=float(q_wxyz[0])
    )


def _arr3(v: Any) -> FloatArray:
    return np.array([v.x, v.y, v.z], dtype=float)


def _q_wxyz(q: Any) -> FloatArray:
    return np.array([q.w, q.x, q.y, q.z], dtype=float)


def scan_to_msg(ts: Any, scan: LaserScan, frame_id: str | None = None) -> Any:
    """LaserScan -> sensor_msgs/LaserScan."""
    return ts.types[SCAN_TYPE](
        header=header(ts, scan.t_s, frame_id or scan.frame_id),
        angle_min=scan.angle_min_rad,
        angle_max=scan.angle_max_rad,
        angle_increment=scan.angle_increment_rad,
        time_increment=scan.time_increment_s,
        scan_time=scan.scan_time_s,
        range_min=scan.range_min_m,
        range_max=scan.range_max_m,
        ranges=np.asarray(scan.ranges_m, dtype=np.float32),
        intensities=np.zeros(0, dtype=np.float32),
    )


def msg_to_scan(msg: Any) -> LaserScan:
    """sensor_msgs/LaserScan -> LaserScan (float32 fields widened to float64)."""
    return LaserScan(
        t_s=from_time(msg.header.stamp),
        angle_min_rad=float(msg.angle_min),
        angle_increment_rad=float(msg.angle_increment),
        ranges_m=np.asarray(msg.ranges, dtype=np.float64),
        range_min_m=float(msg.range_min),
        range_max_m=float(msg.range_max),
        time_increment_s=float(msg.time_increment),
        scan_time_s=float(msg.scan_time),
        frame_id=str(msg.header.frame_id),
    )


def imu_to_msgs(ts: Any, s: ImuSample, frame_id: str | None = None) -> tuple[Any, Any | None]:
    """ImuSample -> (sensor_msgs/Imu, sensor_msgs/MagneticField or None)."""
    h = header(ts, s.t_s, frame_id or s.frame_id)
    q_cov = np.zeros(9)
    if s.quaternion is None:
        q_cov[0] = -1.0  # sensor_msgs/Imu: "orientation not known"
    q = np.array([1.0, 0.0, 0.0, 0.0]) if s.quaternion is None else s.quaternion
    imu = ts.types[IMU_TYPE](
        header=h,
        orientation=_quat(ts, q),
        orientation_covariance=q_cov,
        angular_velocity=_vec3(ts, s.gyro_rad_s),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=_vec3(ts, s.accel_m_s2),
        linear_acceleration_covariance=np.zeros(9),
    )
    if s.mag_t is None:
        return imu, None
    mag = ts.types[MAG_TYPE](
        header=h, magnetic_field=_vec3(ts, s.mag_t), magnetic_field_covariance=np.zeros(9)
    )
    return imu, mag


def msg_to_imu(msg: Any, mag: Any | None = None) -> ImuSample:
    """sensor_msgs/Imu (+ MagneticField) -> ImuSample."""
    known = float(msg.orientation_covariance[0]) != -1.0
    return ImuSample(
        t_s=from_time(msg.header.stamp),
        accel_m_s2=_arr3(msg.linear_acceleration),
        gyro_rad_s=_arr3(msg.angular_velocity),
        mag_t=None if mag is None else _arr3(mag.magnetic_field),
        quaternion=_q_wxyz(msg.orientation) if known else None,
        frame_id=str(msg.header.frame_id),
    )


def tf_to_msg(ts: Any, tf: TfSample) -> Any:
    """TfSample -> tf2_msgs/TFMessage with one geometry_msgs/TransformStamped."""
    transform = ts.types["geometry_msgs/msg/Transform"](
        translation=_vec3(ts, tf.translation_m), rotation=_quat(ts, tf.quaternion)
    )
    stamped = ts.types["geometry_msgs/msg/TransformStamped"](
        header=header(ts, tf.t_s, tf.parent), child_frame_id=tf.child, transform=transform
    )
    return ts.types[TF_TYPE](transforms=[stamped])


def msg_to_tfs(msg: Any) -> list[TfSample]:
    """tf2_msgs/TFMessage -> its transforms."""
    return [
        TfSample(
            t_s=from_time(t.header.stamp),
            parent=str(t.header.frame_id),
            child=str(t.child_frame_id),
            translation_m=_arr3(t.transform.translation),
            quaternion=_q_wxyz(t.transform.rotation),
        )
        for t in msg.transforms
    ]


def pose_to_msg(ts: Any, p: PoseSample) -> Any:
    """PoseSample -> geometry_msgs/PoseStamped."""
    pos = ts.types["geometry_msgs/msg/Point"](
        x=float(p.position_m[0]), y=float(p.position_m[1]), z=float(p.position_m[2])
    )
    pose = ts.types["geometry_msgs/msg/Pose"](position=pos, orientation=_quat(ts, p.quaternion))
    return ts.types[POSE_TYPE](header=header(ts, p.t_s, p.frame_id), pose=pose)


def msg_to_pose(msg: Any) -> PoseSample:
    """geometry_msgs/PoseStamped -> PoseSample."""
    return PoseSample(
        t_s=from_time(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
        position_m=_arr3(msg.pose.position),
        quaternion=_q_wxyz(msg.pose.orientation),
    )


def json_to_msg(ts: Any, data: dict[str, object]) -> Any:
    """A JSON-able dict -> std_msgs/String."""
    return ts.types[STRING_TYPE](data=json.dumps(data, sort_keys=True))


def msg_to_json(msg: Any) -> dict[str, object] | str:
    """std_msgs/String -> the dict it holds (or the raw text if it is not a JSON object)."""
    try:
        value = json.loads(msg.data)
    except ValueError:
        return str(msg.data)
    return value if isinstance(value, dict) else str(msg.data)


def msg_to_odom(msg: Any) -> OdomSample:
    """nav_msgs/Odometry -> OdomSample (its pose; the twist and covariances are not used)."""
    return OdomSample(
        t_s=from_time(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
        child_frame_id=str(msg.child_frame_id),
        position_m=_arr3(msg.pose.pose.position),
        quaternion=_q_wxyz(msg.pose.pose.orientation),
    )


def odom_to_msg(ts: Any, o: OdomSample) -> Any:
    """OdomSample -> nav_msgs/Odometry (zero twist and covariances; for tests and recordings)."""
    pos = ts.types["geometry_msgs/msg/Point"](
        x=float(o.position_m[0]), y=float(o.position_m[1]), z=float(o.position_m[2])
    )
    pose = ts.types["geometry_msgs/msg/Pose"](position=pos, orientation=_quat(ts, o.quaternion))
    cov = np.zeros(36)
    pwc = ts.types["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov)
    zero = _vec3(ts, np.zeros(3))
    twist = ts.types["geometry_msgs/msg/Twist"](linear=zero, angular=zero)
    twc = ts.types["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov)
    return ts.types[ODOM_TYPE](
        header=header(ts, o.t_s, o.frame_id), child_frame_id=o.child_frame_id, pose=pwc, twist=twc
    )
