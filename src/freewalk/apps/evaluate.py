"""The ``evaluate`` job: score any TUM trajectory on a relations file (Kümmerle et al. 2009).

The trajectory may come from freewalk (its TUM header names the child frame, ``laser``)
or from any other system (no header: taken as ``base_link``, what the relations are
about).  A laser trajectory is carried to base_link by the laser's mounting: from
``laser_offset`` when given, else from the bag's tf_static (``bag``); without either the
laser is taken to sit at base_link and the report says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError, InputError
from freewalk.logs.relations import read_relations
from freewalk.logs.tum import read_tum_2d
from freewalk.logsetup import get_logger
from freewalk.mapping.relations import MAX_DT_S, RelationErrors, relation_errors

log = get_logger(__name__)


@dataclass(frozen=True)
class EvaluateRequest:
    """What to score: a TUM file, a relations file, and where the laser sits."""

    trajectory: Path
    relations: Path
    bag: Path | None = None
    laser_offset: tuple[float, float, float] | None = None  # T_base_laser x, y (m), yaw (rad)
    child_frame: str | None = None  # None: the TUM header's, else base_link
    max_dt_s: float = MAX_DT_S


@dataclass(frozen=True, eq=False)
class EvaluateReport:
    """The errors and how they were obtained."""

    errors: RelationErrors
    child_frame: str
    T_base_sensor: FloatArray
    offset_source: str
    summary: dict[str, object] = field(default_factory=dict)


def tum_child_frame(path: Path) -> str | None:
    """The ``child_frame NAME`` of a freewalk TUM header, if the file has one."""
    try:
        with path.open(encoding="utf-8", errors="replace") as f:
            for line in f:
                if not line.startswith("#"):
                    return None
                tok = line[1:].split()
                if "child_frame" in tok[:-1]:
                    return tok[tok.index("child_frame") + 1]
    except OSError:
        return None
    return None


def _offset(req: EvaluateRequest, child: str) -> tuple[FloatArray, str]:
    if child in ("base_link", "base", "base_footprint"):
        return np.zeros(3), "none needed (base_link poses)"
    if req.laser_offset is not None:
        return np.asarray(req.laser_offset, dtype=float), "--laser-offset"
    if req.bag is not None:
        from freewalk.logs.sources import load_laser_log

        bag_log = load_laser_log(req.bag)
        if bag_log.T_base_laser is None:
            raise InputError(
                "the bag's tf_static gives no base_link -> laser transform", path=req.bag
            )
        return bag_log.T_base_laser, f"tf_static of {Path(req.bag).name}"
    log.warning(
        "%s: poses of %s and no --bag or --laser-offset: the laser is taken to be at base_link",
        req.trajectory,
        child,
    )
    return np.zeros(3), "assumed identity (no --bag / --laser-offset)"


def evaluate_trajectory(req: EvaluateRequest) -> EvaluateReport:
    """Score the trajectory: mean/std of the translational and rotational relation errors."""
    if not req.max_dt_s > 0:
        raise ConfigError(f"the stamp tolerance must be > 0, got {req.max_dt_s}")
    traj = read_tum_2d(req.trajectory)
    rel = read_relations(req.relations)
    child = req.child_frame or tum_child_frame(req.trajectory) or "base_link"
    T_base_sensor, where = _offset(req, child)
    try:
        errors = relation_errors(
            traj.t_s, traj.poses, rel.t1_s, rel.t2_s, rel.motion, T_base_sensor, req.max_dt_s
        )
    except InputError as exc:
        raise InputError(str(exc), path=req.trajectory) from None
    if errors.unmatched:
        log.warning(
            "%s: %d of %d relations have a stamp with no pose within %g ms: not scored",
            req.trajectory,
            errors.unmatched,
            errors.total,
            1e3 * req.max_dt_s,
        )
    summary: dict[str, object] = {
        "trajectory": str(req.trajectory),
        "relations": str(req.relations),
        "poses": len(traj),
        "child_frame": child,
        "laser_offset_x_m_y_m_yaw_deg": (
            f"{T_base_sensor[0]:.3f}, {T_base_sensor[1]:.3f}, {np.degrees(T_base_sensor[2]):.2f}"
        ),
        "offset_from": where,
        **errors.summary(),
    }
    return EvaluateReport(errors, child, T_base_sensor, where, summary)
