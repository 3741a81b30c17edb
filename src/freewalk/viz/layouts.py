"""The layouts shipped for opening a session bag in Foxglove and rviz (docs/runtime.md).

``FOXGLOVE_LAYOUT``: a Foxglove layout (Layouts -> Import from file) laid out as the
live page: the room in a 3D panel from above (``map``, the TF frames, ``/scan``),
the real path (blue, ``base_link`` in ``map``) and the virtual path (red,
``base_link_virtual`` in ``virtual_world``) as XY plots, the gyros, and the
``/freewalk/virtual_pose`` and ``/freewalk/session`` records.
``RVIZ_CONFIG``: an rviz2 display config (grid, TF, the scan; top-down on ``map``).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

FOXGLOVE_LAYOUT = Path(str(resources.files("freewalk.viz").joinpath("foxglove_layout.json")))
RVIZ_CONFIG = Path(str(resources.files("freewalk.viz").joinpath("freewalk.rviz")))


def foxglove_layout() -> dict[str, Any]:
    """The Foxglove layout as a dict."""
    return dict(json.loads(FOXGLOVE_LAYOUT.read_text(encoding="utf-8")))


def layout_topics(layout: dict[str, Any]) -> set[str]:
    """Every topic a layout's panels read (``/topic`` at the start of their message paths)."""
    found: set[str] = set()
    for panel in layout.get("configById", {}).values():
        paths = [panel.get("topicPath", "")] + [p.get("value", "") for p in panel.get("paths", [])]
        paths += [panel.get("xAxisPath", {}).get("value", ""), *panel.get("topics", {})]
        for p in paths:
            if p.startswith("/"):
                found.add(p.split(".", 1)[0])
    return found
