"""metadata.yaml for a rosbag2 folder that is still being written.

rosbags' Writer writes metadata.yaml only on close; BagWriter rewrites it (atomically) at every
flush from the writer's running counts, so a killed recording's folder is still a rosbag2 bag
(``ros2 bag info`` works; ``ros2 bag reindex`` can rebuild the MCAP summary) and freewalk's
readers find it.  The layout mirrors rosbags.rosbag2.Writer.close (format version 9).
"""

from __future__ import annotations

from io import StringIO
from typing import Any


def metadata_yaml(w: Any) -> str:
    """The metadata.yaml text of an open rosbags.rosbag2.Writer (MCAP storage)."""
    from rosbags.rosbag2.metadata import dump_qos_v9
    from ruamel.yaml import YAML

    count = sum(w.counts.values())
    start = w.min_timestamp if count else 0
    duration = max(0, w.max_timestamp - w.min_timestamp) if count else 0
    name = f"{w.path.name}.mcap"
    info = {
        "version": w.version,
        "storage_identifier": "mcap",
        "relative_file_paths": [name],
        "duration": {"nanoseconds": duration},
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
                "message_count": w.counts[c.id],
            }
            for c in w.connections
        ],
        "compression_format": "",
        "compression_mode": "",
        "files": [
            {
                "path": name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": None,
        "ros_distro": "rosbags",
    }
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    out = StringIO()
    yaml.dump({"rosbag2_bagfile_information": info}, out)
    return out.getvalue()
