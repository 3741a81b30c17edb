"""The shipped Foxglove layout and rviz config read only topics a session bag has."""

from __future__ import annotations

from freewalk.runtime.recorder import POSE_TOPIC, SESSION_TOPIC, TOPICS
from freewalk.viz.layouts import FOXGLOVE_LAYOUT, RVIZ_CONFIG, foxglove_layout, layout_topics


def test_foxglove_layout_reads_the_bag_topics_and_every_panel_is_placed() -> None:
    layout = foxglove_layout()
    bag_topics = {*TOPICS.values(), "/tf", SESSION_TOPIC, POSE_TOPIC}
    topics = layout_topics(layout)
    assert topics <= bag_topics and {"/scan", "/tf", POSE_TOPIC} <= topics

    def leaves(node: object) -> list[str]:
        if isinstance(node, str):
            return [node]
        assert isinstance(node, dict)
        return leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])
    colors = {
        p["label"]: p["color"] for c in layout["configById"].values() for p in c.get("paths", [])
    }
    assert colors["virtual path"] == "#e01010" and colors["real path (estimate)"] == "#1f45e0"


def test_files_ship_inside_the_package() -> None:
    assert FOXGLOVE_LAYOUT.is_file() and "freewalk/viz" in FOXGLOVE_LAYOUT.as_posix()
    text = RVIZ_CONFIG.read_text()
    assert "Fixed Frame: map" in text and "/scan" in text
