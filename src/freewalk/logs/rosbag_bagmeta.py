"""metadata.yaml for a split rosbag2 folder that is still being written.

rosbags' Writer writes metadata.yaml only on close; BagWriter rewrites it (atomically) each
time it closes a file of the split bag, listing the closed files only, so a killed
recording's folder is a complete rosbag2 bag of those files (``ros2 bag info`` and rosbags
read it as it is).  The layout mirrors rosbags.rosbag2.Writer.close (format version 9).
"""

from __future__ import annotations

from collections.abc import Sequence
from io import StringIO
from typing import Any


def metadata_yaml(w: Any, files: Sequence[Any]) -> str:
    """The metadata.yaml text of a split bag: the connections of an open rosbags Writer and
    the closed files (each with ``name``, ``start_ns``, ``end_ns`` and per-connection
    ``counts``); the file being written is not listed until it is closed."""
    from rosbags.rosbag2.metadata import dump_qos_v9
    from ruamel.yaml import YAML

    per_conn: dict[int, int] = {}
    for f in files:
        for cid, n in f.counts.items():
            per_conn[cid] = per_conn.get(cid, 0) + n
    count = sum(per_conn.values())
    start = min((f.start_ns for f in files), default=0) if count else 0
    end = max((f.end_ns for f in files), default=0) if count else 0
    info = {
        "version": w.version,
        "storage_identifier": "mcap",
        "relative_file_paths": [f.name for f in files],
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": c.topic,
                    "type": c.msgtype,
                    "serialization_format": c.ext.serialization_format,
                    "offered_qos_profiles": dump_qos_v9(c.ext.offered_qos_profiles),
                    "type_description_hash": c.digest,
                },
                "message_count": per_conn.get(c.id, 0),
            }
            for c in w.connections
        ],
        "compression_format": "",
        "compression_mode": "",
        "files": [
            {
                "path": f.name,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                "duration": {"nanoseconds": max(0, f.end_ns - f.start_ns)},
                "message_count": sum(f.counts.values()),
            }
            for f in files
        ],
        "custom_data": None,
        "ros_distro": "rosbags",
    }
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    out = StringIO()
    yaml.dump({"rosbag2_bagfile_information": info}, out)
    return out.getvalue()
