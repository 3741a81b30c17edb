"""A Panda3D first-person view of a procedural farm, driven by VirtualPose (Ch. VI-C).

The dissertation's user walked through "a virtual environment of a farm" rendered
with Panda3D.  This one is built from code, no downloaded assets: a ground of
fields, fences round them, rows of trees, a red barn with a roof, a farmhouse and
a sky.  The camera is the virtual head: ``VirtualPose.position_m`` plus the eye
height, turned by ``head_q``.  An inset in the lower right shows the REAL room
(the line map, frame ``map``) and the real path so far, with the user's position.

Frames: the virtual world (ENU-like, z up) maps onto Panda3D's world unchanged
(both right-handed with z up); Panda3D's heading H is measured from +y, so
``H = yaw - 90 deg``; its pitch is nose-up positive (REP 103: nose-down), and its
roll turns the right side up (REP 103: down), hence ``P = -pitch``, ``R = -roll``.

Offscreen rendering (``offscreen=True``, or automatically without a display) uses
``window-type offscreen`` and the software renderer ``p3tinydisplay``, so tests and
headless machines can take screenshots.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from freewalk.core.pose import VirtualPose
from freewalk.errors import require
from freewalk.geometry.quaternion import q_to_euler

SKY = (0.55, 0.75, 0.95, 1.0)
INSET_BOX = 0.5  # side of the inset's room drawing, aspect2d units
Color = tuple[float, float, float, float]


def _debug_logging() -> bool:
    import logging

    return logging.getLogger("freewalk").isEnabledFor(logging.DEBUG)


def has_display() -> bool:
    """True when an X11/Wayland display is available for a window."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def panda_hpr(pose: VirtualPose) -> tuple[float, float, float]:
    """Panda3D (H, P, R) in degrees of the head (module docstring)."""
    roll, pitch, yaw = (float(v) for v in q_to_euler(pose.head_q))
    return math.degrees(yaw) - 90.0, -math.degrees(pitch), -math.degrees(roll)


class _Builder:
    """Flat-coloured boxes, prisms and cones as one Panda3D geom."""

    def __init__(self, core: Any) -> None:
        self.core = core
        fmt = core.GeomVertexFormat.getV3n3c4()
        self.vdata = core.GeomVertexData("farm", fmt, core.Geom.UHStatic)
        self.vw = core.GeomVertexWriter(self.vdata, "vertex")
        self.nw = core.GeomVertexWriter(self.vdata, "normal")
        self.cw = core.GeomVertexWriter(self.vdata, "color")
        self.tris = core.GeomTriangles(core.Geom.UHStatic)
        self.n = 0

    def quad(self, corners: list[tuple[float, float, float]], color: Color) -> None:
        """A planar quad (counter-clockwise seen from its front)."""
        self.poly(corners, color)

    def poly(self, corners: list[tuple[float, float, float]], color: Color) -> None:
        p = np.asarray(corners, dtype=float)
        normal = np.cross(p[1] - p[0], p[2] - p[0])
        normal = normal / (np.linalg.norm(normal) or 1.0)
        for c in p:
            self.vw.addData3(*c)
            self.nw.addData3(*normal)
            self.cw.addData4(*color)
        for k in range(1, len(p) - 1):
            self.tris.addVertices(self.n, self.n + k, self.n + k + 1)
        self.n += len(p)

    def box(
        self, x: float, y: float, z: float, sx: float, sy: float, sz: float, color: Color
    ) -> None:
        """An axis-aligned box with its base centred at (x, y, z)."""
        x0, x1, y0, y1, z0, z1 = x - sx / 2, x + sx / 2, y - sy / 2, y + sy / 2, z, z + sz
        self.quad([(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)], color)
        self.quad([(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)], color)
        self.quad([(x1, y1, z0), (x0, y1, z0), (x0, y1, z1), (x1, y1, z1)], color)
        self.quad([(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)], color)
        self.quad([(x0, y1, z0), (x0, y0, z0), (x0, y0, z1), (x0, y1, z1)], color)

    def cone(
        self, x: float, y: float, z: float, r: float, h: float, color: Color, sides: int = 8
    ) -> None:
        """A cone (a tree's canopy) on the base circle at height z."""
        a = np.linspace(0.0, 2 * math.pi, sides + 1)
        for k in range(sides):
            p0 = (x + r * math.cos(a[k]), y + r * math.sin(a[k]), z)
            p1 = (x + r * math.cos(a[k + 1]), y + r * math.sin(a[k + 1]), z)
            self.poly([p0, p1, (x, y, z + h)], color)

    def roof(
        self,
        x: float,
        y: float,
        z: float,
        sx: float,
        sy: float,
        h: float,
        color: Color,
        gable: Color,
    ) -> None:
        """A gable roof along x over a box of footprint sx by sy, eaves at height z."""
        x0, x1, y0, y1 = x - sx / 2, x + sx / 2, y - sy / 2, y + sy / 2
        ridge = z + h
        self.quad([(x0, y0, z), (x1, y0, z), (x1, y, ridge), (x0, y, ridge)], color)
        self.quad([(x1, y1, z), (x0, y1, z), (x0, y, ridge), (x1, y, ridge)], color)
        self.poly([(x1, y0, z), (x1, y1, z), (x1, y, ridge)], gable)
        self.poly([(x0, y1, z), (x0, y0, z), (x0, y, ridge)], gable)

    def node(self, name: str) -> Any:
        geom = self.core.Geom(self.vdata)
        geom.addPrimitive(self.tris)
        node = self.core.GeomNode(name)
        node.addGeom(geom)
        return node


def build_farm(core: Any, seed: int = 0, extent_m: float = 240.0) -> Any:
    """The farm scene as one GeomNode (deterministic for a seed)."""
    rng = np.random.default_rng(seed)
    b = _Builder(core)
    grass, field_a, field_b = (0.36, 0.58, 0.25, 1), (0.62, 0.52, 0.28, 1), (0.45, 0.62, 0.22, 1)
    e = extent_m
    b.quad([(-e, -e, 0), (e, -e, 0), (e, e, 0), (-e, e, 0)], grass)
    fence, post = (0.55, 0.42, 0.30, 1), (0.40, 0.30, 0.20, 1)
    # Fields on a 40 m grid with a fence round each one.
    for i in range(-5, 5):
        for j in range(-5, 5):
            cx, cy = 40.0 * i + 20.0, 40.0 * j + 20.0
            if abs(cx) < 30 and abs(cy) < 30:
                continue  # the farmyard
            if rng.random() < 0.6:
                color = field_a if (i + j) % 2 else field_b
                h = 0.02
                b.quad(
                    [
                        (cx - 17, cy - 17, h),
                        (cx + 17, cy - 17, h),
                        (cx + 17, cy + 17, h),
                        (cx - 17, cy + 17, h),
                    ],
                    color,
                )
                for k in range(-4, 5):
                    for px, py in (
                        (cx + 4.5 * k, cy - 18),
                        (cx + 4.5 * k, cy + 18),
                        (cx - 18, cy + 4.5 * k),
                        (cx + 18, cy + 4.5 * k),
                    ):
                        b.box(px, py, 0.0, 0.15, 0.15, 1.2, post)
                for sx, sy, ox, oy in (
                    (36, 0.08, 0, -18),
                    (36, 0.08, 0, 18),
                    (0.08, 36, -18, 0),
                    (0.08, 36, 18, 0),
                ):
                    b.box(cx + ox, cy + oy, 0.8, sx, sy, 0.1, fence)
    # Trees: rows along the farm tracks and a scatter.
    trunk, leaves = (0.42, 0.28, 0.16, 1), (0.16, 0.42, 0.16, 1)
    trees = [(x, y) for x in np.arange(-200, 201, 20.0) for y in (-2.5, 2.5)]
    trees += [tuple(rng.uniform(-e * 0.9, e * 0.9, size=2)) for _ in range(120)]
    for x, y in trees:
        h = float(rng.uniform(4.0, 8.0))
        b.box(float(x), float(y), 0.0, 0.4, 0.4, h * 0.4, trunk)
        b.cone(float(x), float(y), h * 0.3, h * 0.3, h * 0.75, leaves)
    # The farmyard: a red barn with a roof, a farmhouse, a silo.
    b.box(12, 10, 0, 16, 10, 6, (0.70, 0.15, 0.12, 1))
    b.roof(12, 10, 6, 16.6, 10.6, 3.5, (0.35, 0.33, 0.32, 1), (0.70, 0.15, 0.12, 1))
    b.box(12, 4.95, 0, 4, 0.2, 4, (0.95, 0.95, 0.9, 1))  # the barn door
    b.box(-14, 12, 0, 9, 7, 4.5, (0.93, 0.90, 0.80, 1))
    b.roof(-14, 12, 4.5, 9.6, 7.6, 2.5, (0.45, 0.20, 0.15, 1), (0.93, 0.90, 0.80, 1))
    b.box(24, 18, 0, 3.5, 3.5, 10, (0.75, 0.75, 0.78, 1))
    b.cone(24, 18, 10, 2.0, 1.5, (0.55, 0.55, 0.6, 1))
    return b.node("farm")


class FarmViewer:
    """The first-person farm view with an inset of the real room and path."""

    def __init__(
        self,
        room_segments: ArrayLike | None = None,
        size: tuple[int, int] = (800, 600),
        offscreen: bool | None = None,
        seed: int = 0,
        origin_xy: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        core = require("panda3d.core", "viewer")
        self.core = core
        offscreen = (not has_display()) if offscreen is None else offscreen
        prc = [
            f"win-size {size[0]} {size[1]}",
            "audio-library-name null",
            "window-title freewalk: the virtual farm",
            "sync-video false",
            "notify-level-display error",
            "notify-level-device fatal",
            "notify-level-x11display fatal",
        ]
        if not _debug_logging():  # Panda3D's own chatter only at -vv
            prc += [
                "print-pipe-types false",
                "notify-level error",
                "default-directnotify-level error",
            ]
        if offscreen:
            prc += ["window-type offscreen", "load-display p3tinydisplay"]
        core.loadPrcFileData("freewalk", "\n".join(prc))  # type: ignore[attr-defined]
        showbase = require("direct.showbase.ShowBase", "viewer")
        self.base = showbase.ShowBase()  # type: ignore[attr-defined]
        self.base.disableMouse()
        self.base.setBackgroundColor(*SKY)
        self.base.camLens.setFov(75.0)
        self.base.camLens.setNearFar(0.1, 600.0)
        farm = self.base.render.attachNewNode(build_farm(core, seed))
        farm.setPos(origin_xy[0], origin_xy[1], 0.0)  # the farmyard where the walk starts
        self._lights()
        self._segments = (
            np.zeros((0, 4))
            if room_segments is None
            else np.asarray(room_segments, dtype=float).reshape(-1, 4)
        )
        self._real: list[tuple[float, float]] = []
        self._inset: tuple[float, float, float] | None = None
        self._inset_path: Any = None
        self._clock: Any = None
        self._build_inset()

    def _lights(self) -> None:
        core, render = self.core, self.base.render
        amb = core.AmbientLight("ambient")  # type: ignore[attr-defined]
        amb.setColor((0.55, 0.55, 0.55, 1))
        sun = core.DirectionalLight("sun")  # type: ignore[attr-defined]
        sun.setColor((0.75, 0.72, 0.65, 1))
        sun_np = render.attachNewNode(sun)
        sun_np.setHpr(35, -55, 0)
        render.setLight(render.attachNewNode(amb))
        render.setLight(sun_np)

    # ---- the inset: the real room, the real path ---------------------------------------------

    def _inset_transform(self) -> tuple[float, float, float]:
        """(scale, x offset, y offset) mapping map metres into the inset's aspect2d box."""
        seg = self._segments
        if len(seg) == 0:
            return 1.0, 0.0, 0.0
        pts = seg.reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        size = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-6))
        scale = INSET_BOX / size
        ar = self.base.getAspectRatio()
        x0 = ar - 0.075 - INSET_BOX + (INSET_BOX - scale * (hi[0] - lo[0])) / 2 - scale * lo[0]
        y0 = -0.88 + (INSET_BOX - scale * (hi[1] - lo[1])) / 2 - scale * lo[1]
        return scale, x0, y0

    def _text(self, name: str, x: float, y: float, size: float = 0.045) -> Any:
        """A dark text label on the inset (aspect2d coordinates)."""
        node = self.core.TextNode(name)  # type: ignore[attr-defined]
        node.setTextColor(0.1, 0.1, 0.1, 1)
        path = self.base.aspect2d.attachNewNode(node)
        path.setScale(size)
        path.setPos(x, 0, y)
        return node

    def _build_inset(self) -> None:
        core = self.core
        cm = core.CardMaker("inset-bg")  # type: ignore[attr-defined]
        ar = self.base.getAspectRatio()
        cm.setFrame(ar - 0.65, ar - 0.0, -1.0, -0.27)
        bg = self.base.aspect2d.attachNewNode(cm.generate())
        bg.setColor(0.92, 0.92, 0.88, 1)  # opaque: the software renderer seams alpha cards
        s, ox, oy = self._inset_transform()
        walls = core.LineSegs("room")  # type: ignore[attr-defined]
        walls.setColor(0, 0, 0, 1)
        walls.setThickness(1.5)
        for x1, y1, x2, y2 in self._segments:
            walls.moveTo(ox + s * x1, 0, oy + s * y1)
            walls.drawTo(ox + s * x2, 0, oy + s * y2)
        # The scale bar: a round length of about a third of the room, labelled in metres.
        from freewalk.viz.figures import nice_length

        bar_m = nice_length(INSET_BOX / s / 3.0) if len(self._segments) else 1.0
        x_bar, y_bar = ar - 0.62, -0.955
        walls.moveTo(x_bar, 0, y_bar)
        walls.drawTo(x_bar + s * bar_m, 0, y_bar)
        for xe in (x_bar, x_bar + s * bar_m):
            walls.moveTo(xe, 0, y_bar - 0.012)
            walls.drawTo(xe, 0, y_bar + 0.012)
        self.base.aspect2d.attachNewNode(walls.create())
        self._text("inset-bar", x_bar + s * bar_m + 0.02, y_bar - 0.015, 0.04).setText(
            f"{bar_m:g} m"
        )
        self._text("inset-title", ar - 0.62, -0.33).setText("real room (map), path so far")
        self._clock = self._text("inset-time", ar - 0.24, -0.955 - 0.015, 0.04)
        self._inset = (s, ox, oy)

    def _update_inset(self) -> None:
        if self._inset_path is not None:
            self._inset_path.removeNode()
        if len(self._real) < 1:
            return
        s, ox, oy = self._inset if self._inset is not None else (1.0, 0.0, 0.0)
        path = self.core.LineSegs("real-path")  # type: ignore[attr-defined]
        path.setColor(0.1, 0.2, 0.9, 1)
        path.setThickness(2.0)
        x, y = self._real[0]
        path.moveTo(ox + s * x, 0, oy + s * y)
        for x, y in self._real[1:]:
            path.drawTo(ox + s * x, 0, oy + s * y)
        x, y = self._real[-1]
        dot = 0.012
        path.setColor(0.9, 0.1, 0.1, 1)
        path.moveTo(ox + s * x - dot, 0, oy + s * y)
        path.drawTo(ox + s * x + dot, 0, oy + s * y)
        path.moveTo(ox + s * x, 0, oy + s * y - dot)
        path.drawTo(ox + s * x, 0, oy + s * y + dot)
        self._inset_path = self.base.aspect2d.attachNewNode(path.create())

    # ---- driving it -------------------------------------------------------------------------

    def show(self, pose: VirtualPose, real_path_xy: ArrayLike | None = None) -> None:
        """Put the camera at the pose's head; add the real pose to the inset path."""
        p = pose.position_m
        self.base.camera.setPos(float(p[0]), float(p[1]), float(p[2]) + pose.eye_height_m)
        self.base.camera.setHpr(*panda_hpr(pose))
        if real_path_xy is not None:
            self._real = [(float(a), float(b)) for a, b in np.asarray(real_path_xy).reshape(-1, 2)]
        elif pose.T_map_base is not None:
            self._real.append((float(pose.T_map_base[0]), float(pose.T_map_base[1])))
        if self._clock is not None:
            self._clock.setText(f"t = {pose.t_s:.1f} s")
        self._update_inset()

    def render(self) -> None:
        """Draw one frame (and handle window events)."""
        self.base.taskMgr.step()

    def frame_rgb(self) -> NDArray[np.uint8]:
        """Render and return the picture as an (H, W, 3) uint8 array, top row first."""
        self.base.graphicsEngine.renderFrame()
        self.base.graphicsEngine.renderFrame()
        tex = self.base.win.getScreenshot()
        data = bytes(tex.getRamImageAs("RGB"))
        img = np.frombuffer(data, dtype=np.uint8).reshape(tex.getYSize(), tex.getXSize(), 3)
        return np.ascontiguousarray(img[::-1])

    def screenshot(self, path: str | Path) -> Path:
        """Render and save the current view as PNG or JPEG by its extension (atomically)."""
        from freewalk.viz.figures import save_rgb

        return save_rgb(self.frame_rgb(), path)

    def close(self) -> None:
        self.base.destroy()


class ViewerSink:
    """A session sink that shows every frame in a live FarmViewer window."""

    def __init__(self, viewer: FarmViewer, every: int = 1) -> None:
        self.viewer = viewer
        self.every = max(1, every)

    def on_events(self, events: object) -> None:
        """Sensor events are not drawn."""

    def on_frame(self, pose: VirtualPose) -> None:
        if pose.frame % self.every == 0:
            self.viewer.show(pose)
            self.viewer.render()

    def close(self) -> None:
        self.viewer.close()


def load_run_poses(run_dir: str | Path) -> list[VirtualPose]:
    """The VirtualPoses a run folder recorded (RUN/virtual_poses.jsonl)."""
    from freewalk.core.pose import pose_from_json
    from freewalk.errors import InputError
    from freewalk.logs.runfolder import RunFolder

    path = RunFolder.at(run_dir).virtual_poses
    if not path.is_file():
        raise InputError("no virtual_poses.jsonl: not a freewalk run folder", path=run_dir)
    lines = path.read_text(encoding="utf-8").splitlines()
    return [
        pose_from_json(line, source=f"{path}:{i + 1}")
        for i, line in enumerate(lines)
        if line.strip()
    ]


def view_run(
    run_dir: str | Path,
    screenshot: str | Path | None = None,
    t_s: float | None = None,
    size: tuple[int, int] = (800, 600),
) -> Path | None:
    """Show a recorded run: a screenshot at t_s (offscreen), or play it in a window."""
    from freewalk.errors import ConfigError, InputError
    from freewalk.logs.mapfile import read_map

    run = Path(run_dir)
    poses = load_run_poses(run)
    if not poses:
        raise InputError("virtual_poses.jsonl holds no poses", path=run)
    from freewalk.logs.runfolder import RunFolder

    line_map = read_map(RunFolder.at(run).map)
    first = poses[0].position_m
    real = np.array([p.T_map_base[:2] for p in poses if p.T_map_base is not None]).reshape(-1, 2)
    t_first, t_last = poses[0].t_s, poses[-1].t_s
    if t_s is not None and not (t_first <= t_s <= t_last):
        raise ConfigError(
            f"--time {t_s:g} s is outside the run; allowed: {t_first:g} to {t_last:g} s "
            f"(the run's first and last pose)"
        )
    if screenshot is not None:
        from freewalk.viz.figures import RASTER_FORMATS, figure_format

        figure_format(screenshot, RASTER_FORMATS)
        t = poses[len(poses) // 2].t_s if t_s is None else t_s
        k = int(np.argmin([abs(p.t_s - t) for p in poses]))
        viewer = FarmViewer(
            line_map.segments, size, offscreen=True, origin_xy=(float(first[0]), float(first[1]))
        )
        try:
            viewer.show(poses[k], real[: k + 1])
            return viewer.screenshot(screenshot)
        finally:
            viewer.close()
    if not has_display():
        raise ConfigError("no display to open a window on; give --screenshot OUT.png")
    import time

    viewer = FarmViewer(
        line_map.segments, size, offscreen=False, origin_xy=(float(first[0]), float(first[1]))
    )
    t0 = time.monotonic()
    for pose in poses:
        viewer.show(pose)
        viewer.render()
        ahead = pose.t_s - poses[0].t_s - (time.monotonic() - t0)
        if ahead > 0:
            time.sleep(ahead)
    viewer.close()
    return None
