"""The Panda3D farm viewer renders offscreen: a real picture with sky above ground."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from freewalk.core.pose import ResetState, VirtualPose
from freewalk.geometry.quaternion import q_from_euler
from freewalk.viz.viewer import SKY, FarmViewer, panda_hpr

pytest.importorskip("panda3d")


def _pose(yaw: float = 0.3, pitch: float = 0.0) -> VirtualPose:
    return VirtualPose(
        t_s=1.0,
        frame=60,
        position_m=np.array([2.0, -3.0, 0.0]),
        yaw_rad=yaw,
        head_q=q_from_euler(0.0, pitch, yaw),
        injected_yaw_rate_rad_s=0.0,
        injected_yaw_total_rad=0.0,
        reset=ResetState(),
        T_virtual_world_map=np.zeros(3),
        T_map_base=np.array([5.0, 5.0, 0.0]),
    )


def test_panda_angles_follow_rep103() -> None:
    h, p, r = panda_hpr(_pose(yaw=0.0, pitch=0.2))
    assert h == pytest.approx(-90.0)  # facing +x is Panda's H = -90
    assert p == pytest.approx(-np.degrees(0.2))  # nose down in REP 103 is negative P
    assert r == pytest.approx(0.0, abs=1e-9)


def test_offscreen_screenshot_shows_sky_and_ground(tmp_path: Path) -> None:
    room = np.array([[0, 0, 10, 0], [10, 0, 10, 10], [10, 10, 0, 10], [0, 10, 0, 0]], float)
    viewer = FarmViewer(room, size=(320, 240), offscreen=True)
    try:
        viewer.show(_pose(), real_path_xy=[[5, 5], [6, 5], [6, 6]])
        rgb = viewer.frame_rgb().astype(float) / 255.0
        out = viewer.screenshot(tmp_path / "view.png")
    finally:
        viewer.close()
    assert out.is_file() and out.stat().st_size > 1000
    assert rgb.shape == (240, 320, 3)
    assert rgb.reshape(-1, 3).std(axis=0).max() > 0.05  # not a uniform picture
    top = rgb[5, 5]  # the sky
    assert np.allclose(top, SKY[:3], atol=0.05)
    bottom = rgb[-5, 5]  # the ground: green dominates
    assert bottom[1] > bottom[0] and bottom[1] > bottom[2]
    inset = rgb[-40:, -40:]  # the inset of the real room (white-ish card, dark lines)
    assert inset.mean() > 0.6 and inset.min() < 0.3


def test_live_sink_follows_a_session(tmp_path: Path) -> None:
    """The viewer as a session sink, driven frame by frame (offscreen here)."""
    from freewalk.logs.rooms import load_room
    from freewalk.redirect.registry import make_controller
    from freewalk.runtime.session import Session, SessionConfig
    from freewalk.runtime.simsource import ClosedLoopSource
    from freewalk.viz.viewer import ViewerSink

    plan = load_room("square-10")
    viewer = FarmViewer(plan.segments, size=(160, 120), offscreen=True, origin_xy=(5.0, 5.0))
    sink = ViewerSink(viewer, every=10)
    session = Session(
        make_controller("potential-field"),
        config=SessionConfig(start_pose=(5.0, 5.0, 0.0)),
        sinks=[sink],
    )
    try:
        poses = session.run(ClosedLoopSource(plan, (5.0, 5.0, 0.0), 1.0, seed=1), 1.0)
        cam = viewer.base.camera.getPos()
        assert cam[0] == pytest.approx(poses[60].position_m[0])
        assert cam[2] == pytest.approx(poses[60].eye_height_m)
        assert viewer.frame_rgb().std() > 5
    finally:
        session.close()
