"""The odometry prior: the mounting carried through, jumps and gaps withheld and counted."""

from __future__ import annotations

import numpy as np

from freewalk.geometry.se2 import se2_compose, se2_inverse, se2_relative
from freewalk.mapping.odometry import OdometryConfig, OdometryPrior


def _drive(n: int = 50) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * 0.1
    P = np.column_stack([0.05 * np.arange(n), 0.01 * np.arange(n) ** 1.5, 0.02 * np.arange(n)])
    return t, P


def test_laser_motion_through_the_mounting() -> None:
    t, P = _drive()
    mount = np.array([0.3, -0.1, 0.2])
    prior = OdometryPrior.from_poses(t, P, mount)
    got = prior.motion(t[3], t[17])
    want = se2_relative(se2_compose(P[3], mount), se2_compose(P[17], mount))
    assert got is not None
    np.testing.assert_allclose(got, want, atol=1e-12)
    # between samples: interpolated
    mid = prior.motion(t[3], 0.5 * (t[4] + t[5]))
    assert mid is not None and np.all(np.isfinite(mid))
    assert prior.jumps == 0


def test_jump_counted_and_withheld() -> None:
    t, P = _drive()
    P[30:, 0] += 3.0  # the odometry teleports 3 m in 0.1 s
    prior = OdometryPrior.from_poses(t, P)
    assert prior.jumps == 1
    assert prior.motion(t[28], t[31]) is None
    assert prior.motion(t[31], t[40]) is not None
    assert prior.motion(t[0] - 1.0, t[3]) is None  # outside the span


def test_a_gap_in_the_messages_keeps_the_motion_a_jump_across_it_does_not() -> None:
    """The wheels integrate through a pause in the messages: the net motion is kept."""
    t, P = _drive()
    t[25:] += 5.0
    prior = OdometryPrior.from_poses(t, P)
    assert prior.jumps == 0
    got = prior.motion(t[24], t[26])
    assert got is not None
    np.testing.assert_allclose(got, se2_relative(P[24], P[26]), atol=1e-12)
    # a source that resets when it pauses: max_gap_s withholds across the gap
    short = OdometryPrior(t, P, config=OdometryConfig(max_gap_s=2.0))
    assert short.motion(t[24], t[26]) is None
    # across the gap, a step faster than the limits over the gap's 5 s is still a jump
    P2 = P.copy()
    P2[25:, 0] += 40.0
    jumpy = OdometryPrior.from_poses(t, P2)
    assert jumpy.jumps == 1 and jumpy.motion(t[24], t[26]) is None
    # as a hypothesis (for the scans to judge) the motion across the jump is there
    across = jumpy.motion(t[24], t[26], across_jumps=True)
    assert across is not None
    np.testing.assert_allclose(across, se2_relative(P2[24], P2[26]), atol=1e-12)
    assert se2_inverse(np.zeros(3)).shape == (3,)
