"""Scripted walks: drive the closed-loop WalkingPerson with a list of segments.

``simulate_walk(script, seed)`` runs a :class:`WalkScript` (or a named one) and returns a
:class:`SyntheticWalk`: the foot and head IMU series plus the truth (body poses, foot poses,
stance flags, the step list with direction labels, the head orientation).  Named scripts:
``straight``, ``turns90``, ``turn-in-place``, ``mixed-steps``, ``look-around``, ``random``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from freewalk.core.messages import ImuSample, ImuSeries
from freewalk.core.types import FloatArray
from freewalk.errors import ConfigError
from freewalk.sim.gait import StepTruth, WalkerGaitParams, WalkingPerson
from freewalk.sim.imu import MagneticDisturbance

DEG = math.pi / 180.0


@dataclass(frozen=True)
class Segment:
    """Hold one command for duration_s; the head may look around sinusoidally."""

    duration_s: float
    speed_m_s: float = 0.0
    turn_rate_rad_s: float = 0.0
    walk_direction_rad: float = 0.0
    head_yaw_amplitude_rad: float = 0.0
    head_yaw_period_s: float = 4.0
    label: str = ""


@dataclass(frozen=True)
class WalkScript:
    name: str
    segments: tuple[Segment, ...]

    @property
    def duration_s(self) -> float:
        return sum(s.duration_s for s in self.segments)


@dataclass(frozen=True, eq=False)
class WalkTruth:
    """Ground truth: per foot sample and per head sample, plus segment times."""

    t_foot_s: FloatArray
    body_pose: FloatArray  # (N, 3) T_map_base [x, y, yaw] at the foot sample times
    foot_xyz_m: FloatArray  # (N, 3)
    foot_q: FloatArray  # (N, 4) q_map_foot [w, x, y, z]
    in_stance: NDArray[np.bool_]  # (N,)
    t_head_s: FloatArray
    head_q: FloatArray  # (M, 4) q_map_head
    head_yaw_rel_body_rad: FloatArray
    segments: tuple[tuple[float, float, str], ...]  # (t_start, t_end, label)


@dataclass(frozen=True, eq=False)
class SyntheticWalk:
    script: WalkScript
    seed: int
    foot: ImuSeries
    head: ImuSeries
    truth: WalkTruth
    steps: list[StepTruth] = field(default_factory=list)

    def body_path_length_m(self) -> float:
        xy = self.truth.body_pose[:, :2]
        return float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))

    def footprint_length_m(self) -> float:
        """The summed straight footprint-to-footprint moves of the instrumented foot."""
        return float(sum(s.length_m for s in self.steps))


def _walk(d: float, v: float = 1.2, label: str = "walk") -> Segment:
    return Segment(d, v, label=label)


def _stand(d: float = 2.0) -> Segment:
    return Segment(d, label="stand")


def named_script(name: str, seed: int = 0) -> WalkScript:
    """One of the named scripts (see the module docstring)."""
    turn = 45.0 * DEG
    if name == "straight":
        segs: tuple[Segment, ...] = (_stand(), _walk(20.0), _stand())
    elif name == "turns90":
        segs = (
            _stand(),
            _walk(5.0),
            Segment(2.0, 1.0, turn, label="turn"),
            _walk(5.0),
            Segment(2.0, 1.0, -turn, label="turn"),
            _walk(5.0),
            Segment(2.0, 1.0, -turn, label="turn"),
            _walk(5.0),
            _stand(),
        )
    elif name == "turn-in-place":
        segs = (
            _stand(),
            Segment(2.0, 0.0, turn, label="turn"),
            _stand(),
            _walk(4.0),
            _stand(),
            Segment(2.0, 0.0, -turn, label="turn"),
            _stand(),
            _walk(4.0),
            _stand(),
        )
    elif name == "mixed-steps":
        segs = (
            _stand(),
            _walk(4.0, 1.0),
            _stand(1.5),
            Segment(4.0, 0.6, 0.0, math.pi, label="backward"),
            _stand(1.5),
            Segment(4.0, 0.4, 0.0, math.pi / 2, label="left"),
            _stand(1.5),
            Segment(4.0, 0.4, 0.0, -math.pi / 2, label="right"),
            _stand(1.5),
            _walk(4.0, 1.0),
            _stand(),
        )
    elif name == "look-around":
        segs = (
            _stand(),
            Segment(20.0, 1.1, 0.0, 0.0, 60.0 * DEG, 5.0, "walk"),
            _stand(),
            Segment(8.0, 0.0, 0.0, 0.0, 70.0 * DEG, 4.0, "stand"),
            _stand(),
        )
    elif name == "random":
        rng = np.random.default_rng(seed)
        out = [_stand()]
        for _ in range(12):
            kind = rng.choice(
                ["walk", "turn", "turn_in_place", "stand", "back", "side"],
                p=[0.35, 0.25, 0.1, 0.1, 0.1, 0.1],
            )
            d = float(rng.uniform(2.0, 5.0))
            sgn = 1.0 if rng.uniform() < 0.5 else -1.0
            look = float(rng.uniform(0.0, 50.0)) * DEG
            if kind == "walk":
                out.append(Segment(d, float(rng.uniform(0.9, 1.4)), 0.0, 0.0, look, 5.0, "walk"))
            elif kind == "turn":
                out.append(Segment(2.0, 1.0, sgn * turn, label="turn"))
            elif kind == "turn_in_place":
                out.append(Segment(2.0, 0.0, sgn * turn, label="turn"))
            elif kind == "stand":
                out.append(_stand(float(rng.uniform(1.0, 2.0))))
            elif kind == "back":
                out.append(Segment(d, 0.6, 0.0, math.pi, label="backward"))
            else:
                out.append(
                    Segment(d, 0.4, 0.0, sgn * math.pi / 2, label="left" if sgn > 0 else "right")
                )
        out.append(_stand())
        segs = tuple(out)
    else:
        raise ConfigError(f"unknown walk script {name!r}; known: {', '.join(SCRIPT_NAMES)}")
    return WalkScript(name, segs)


SCRIPT_NAMES = ("straight", "turns90", "turn-in-place", "mixed-steps", "look-around", "random")


def simulate_walk(
    script: WalkScript | str,
    seed: int = 0,
    foot_rate_hz: float = 200.0,
    head_rate_hz: float = 100.0,
    noise: bool = True,
    disturbances: tuple[MagneticDisturbance, ...] = (),
    params: WalkerGaitParams | None = None,
    chunk_s: float = 0.01,
) -> SyntheticWalk:
    """Run a script through a WalkingPerson; deterministic for a seed."""
    sc = named_script(script, seed) if isinstance(script, str) else script
    person = WalkingPerson(
        seed,
        foot_rate_hz,
        head_rate_hz,
        params=params,
        noise=noise,
        disturbances=disturbances,
        record_truth=True,
    )
    foot: list[ImuSample] = []
    head: list[ImuSample] = []
    marks: list[tuple[float, float, str]] = []
    for seg in sc.segments:
        if not (seg.duration_s >= 0 and math.isfinite(seg.duration_s)):
            raise ConfigError(f"script {sc.name!r}: bad segment duration {seg.duration_s}")
        t0 = person.t_s
        n = max(1, round(seg.duration_s / chunk_s))
        dt = seg.duration_s / n
        w_head = 2.0 * math.pi / seg.head_yaw_period_s
        for i in range(n):
            tm = (i + 0.5) * dt
            rate = seg.head_yaw_amplitude_rad * w_head * math.cos(w_head * tm)
            st = person.advance(
                dt, seg.speed_m_s, seg.turn_rate_rad_s, rate, seg.walk_direction_rad
            )
            foot.extend(st.foot)
            head.extend(st.head)
        marks.append((t0, person.t_s, seg.label))
    a = person.truth_arrays()
    truth = WalkTruth(
        a["t_foot_s"],
        a["body_pose"],
        a["foot_xyz_m"],
        a["foot_q"],
        a["in_stance"] > 0.5,
        a["t_head_s"],
        a["head_q"],
        a["head_yaw_rel_body_rad"],
        tuple(marks),
    )
    return SyntheticWalk(
        sc,
        seed,
        ImuSeries.from_samples(foot),
        ImuSeries.from_samples(head),
        truth,
        list(person.steps),
    )
