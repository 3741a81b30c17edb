"""A robot log's odometry and laser mounting, as :class:`freewalk.logs.sources.LaserLog` holds them.

From a bag: the nav_msgs/Odometry messages (one topic; ``/odom`` when there are several)
become a Trajectory2D T_odom_base (frame = the messages' frame_id, child = their
child_frame_id) in stamp order, and tf_static's transform between that base frame and the
scans' frame becomes T_base_laser.  Odometry with a non-finite pose is dropped and counted
(``meta["odometry dropped"]``); jumps are the prior's business
(:class:`freewalk.mapping.odometry.OdometryPrior` counts and skips them).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.geometry.quaternion import q_yaw
from freewalk.geometry.se2 import se2_inverse
from freewalk.geometry.trajectory import Trajectory2D
from freewalk.logs.rosbag_codec import OdomSample, TfSample
from freewalk.logsetup import get_logger

log = get_logger(__name__)
ODOM_TOPIC = "/odom"


def _planar(translation_m: FloatArray, q_wxyz: FloatArray) -> FloatArray:
    return np.array([float(translation_m[0]), float(translation_m[1]), q_yaw(q_wxyz)])


def odometry_trajectory(samples: Sequence[OdomSample]) -> tuple[Trajectory2D | None, int]:
    """(T_odom_base in stamp order, number of samples dropped as non-finite or repeated)."""
    rows = [
        (o.t_s, *_planar(o.position_m, o.quaternion))
        for o in samples
        if np.all(np.isfinite(o.position_m)) and np.all(np.isfinite(o.quaternion))
    ]
    if not rows:
        return None, len(samples)
    a = np.asarray(rows, dtype=float)
    a = a[np.argsort(a[:, 0], kind="stable")]
    keep = np.concatenate([[True], np.diff(a[:, 0]) > 0])  # one pose per stamp
    a = a[keep]
    traj = Trajectory2D(
        t_s=a[:, 0],
        poses=a[:, 1:],
        frame=samples[0].frame_id or "odom",
        child_frame=samples[0].child_frame_id or "base_link",
    )
    return traj, len(samples) - len(a)


def mounting(tfs: Sequence[TfSample], base: str, laser: str) -> FloatArray | None:
    """T_base_laser from static transforms (direct or inverted); None when none links them."""
    for tf in tfs:
        T = _planar(tf.translation_m, tf.quaternion)
        if tf.parent.lstrip("/") == base.lstrip("/") and tf.child.lstrip("/") == laser.lstrip("/"):
            return T
        if tf.parent.lstrip("/") == laser.lstrip("/") and tf.child.lstrip("/") == base.lstrip("/"):
            return se2_inverse(T)
    return None


def odometry_of_bag(
    path: Path, extras: Sequence[tuple[str, float, object]], laser_frame: str
) -> tuple[Trajectory2D | None, FloatArray | None, dict[str, object]]:
    """(odometry T_odom_base, T_base_laser, meta) from a bag's odometry and tf_static items."""
    by_topic: dict[str, list[OdomSample]] = {}
    tfs: list[TfSample] = []
    for topic, _t, item in extras:
        if isinstance(item, OdomSample):
            by_topic.setdefault(topic, []).append(item)
        elif isinstance(item, TfSample):
            tfs.append(item)
    meta: dict[str, object] = {}
    odometry: Trajectory2D | None = None
    if by_topic:
        topic = ODOM_TOPIC if ODOM_TOPIC in by_topic else sorted(by_topic)[0]
        odometry, dropped = odometry_trajectory(by_topic[topic])
        meta.update({"odometry topic": topic, "odometry dropped": dropped})
        if dropped:
            log.warning(
                "%s: %d odometry messages dropped (non-finite or repeated stamp)", path, dropped
            )
    base = odometry.child_frame if odometry is not None else "base_link"
    T_base_laser = mounting(tfs, base, laser_frame)
    if T_base_laser is None and tfs:
        log.warning(
            "%s: tf_static does not link %s to %s: laser mounting unknown", path, base, laser_frame
        )
    return odometry, T_base_laser, meta
