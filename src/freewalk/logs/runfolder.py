"""The run folder: the one place that knows its layout and file names.

``freewalk demo`` and ``freewalk live`` write it, ``replay``, ``stream`` and ``view``
read it::

    RUN/session/                 ROS 2 bag (MCAP): the inputs, the settings, the poses (TF)
    RUN/session.json             the session's settings (runtime/spec.py SessionSpec)
    RUN/map.json                 the line map the session localised in (logs/mapfile.py)
    RUN/room.json                the floor plan, when there is one
    RUN/trajectory_virtual.tum   base_link in virtual_world, every frame
    RUN/trajectory_real.tum      base_link in map as the system estimates it, every frame
    RUN/trajectory_truth.tum     base_link in map, the simulator's truth (simulation only)
    RUN/virtual_poses.jsonl      VirtualPose JSON (core/pose.py schema) every tf_every frames
    RUN/paths.png                real path blue, virtual path red, over the line map (Fig. 75)
    RUN/summary.json             the run's figures (runtime/outputs.py)
    RUN/replay/                  a replay's own run folder (the same layout, no bag)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class RunFolder:
    """Paths of one run folder's files (nothing is created until written)."""

    root: Path

    BAG = "session"
    SPEC = "session.json"
    MAP = "map.json"
    ROOM = "room.json"
    VIRTUAL = "trajectory_virtual.tum"
    REAL = "trajectory_real.tum"
    TRUTH = "trajectory_truth.tum"
    POSES = "virtual_poses.jsonl"
    PATHS = "paths.png"
    SUMMARY = "summary.json"
    REPLAY = "replay"
    COMPARED = (VIRTUAL, REAL)  # what a replay must reproduce byte for byte

    @classmethod
    def at(cls, root: str | Path) -> RunFolder:
        return cls(Path(root))

    @property
    def bag(self) -> Path:
        return self.root / self.BAG

    @property
    def spec(self) -> Path:
        return self.root / self.SPEC

    @property
    def map(self) -> Path:
        return self.root / self.MAP

    @property
    def room(self) -> Path:
        return self.root / self.ROOM

    @property
    def trajectory_virtual(self) -> Path:
        return self.root / self.VIRTUAL

    @property
    def trajectory_real(self) -> Path:
        return self.root / self.REAL

    @property
    def trajectory_truth(self) -> Path:
        return self.root / self.TRUTH

    @property
    def virtual_poses(self) -> Path:
        return self.root / self.POSES

    @property
    def paths_png(self) -> Path:
        return self.root / self.PATHS

    @property
    def summary(self) -> Path:
        return self.root / self.SUMMARY

    @property
    def replay(self) -> RunFolder:
        return RunFolder(self.root / self.REPLAY)

    def file(self, name: str) -> Path:
        """A file of the folder by its name (e.g. one of COMPARED)."""
        return self.root / name

    def holds_session(self) -> bool:
        """True when a session was recorded here already."""
        return self.bag.exists()

    def is_free(self) -> bool:
        """True when a run may be written here: no such path yet, or an empty folder."""
        p = self.root
        return not p.exists() or (p.is_dir() and not any(p.iterdir()))

    def next_free(self) -> RunFolder:
        """This folder, or the next free one (demo-0-2, demo-0-3, ...)."""
        candidate, n = self, 1
        while not candidate.is_free():
            n += 1
            candidate = RunFolder(self.root.with_name(f"{self.root.name}-{n}"))
        return candidate
