"""The line-feature transformation correction (eq. 3.16-3.17, the 10-longest rule)."""

import numpy as np
import pytest

from freewalk.errors import ConfigError
from freewalk.mapping.correction import (
    CorrectionConfig,
    correct,
    correction_transform,
    find_pairs,
)
from freewalk.mapping.linemap import transform_segments

# Two walls of a room corner and a third, in the scanner frame (metres).
Y = np.array(
    [
        [3.0, -4.0, 3.0, 4.0],  # wall ahead, r = 3, theta = 0
        [-4.0, 2.5, 2.5, 2.5],  # wall to the left, r = 2.5, theta = pi/2
        [-3.0, -3.0, 1.0, -3.0],  # wall to the right
        [1.0, 1.0, 1.5, 1.0],
    ]
)  # short: never paired


def test_single_pair_is_eq_3_16_and_3_17() -> None:
    A = np.array([[2.8, -4.0, 2.8, 4.0]])  # segment A: r = 2.8, theta = 0
    B = np.array([[3.0, -4.0, 3.0, 4.0]])  # segment B: r = 3.0, theta = 0
    T = correction_transform(A, B, [(0, 0)])
    np.testing.assert_allclose(T, [0.2, 0.0, 0.0], atol=1e-12)  # x_d = (r_B - r_A) cos(theta_B)


def test_recovers_a_small_misalignment_from_non_parallel_pairs() -> None:
    T_err = np.array([0.12, -0.08, 0.03])
    X = transform_segments(T_err, Y)  # the old scan, slightly off
    T, pairs = correct(X, Y)
    assert sorted(i for i, _ in pairs) == [0, 1, 2]
    fixed = transform_segments(T, X)
    np.testing.assert_allclose(fixed[:3], Y[:3], atol=2e-3)


def test_thresholds_reject_pairs() -> None:
    far = transform_segments([0.0, 0.0, 0.5], Y)  # 0.5 rad > 0.4 rad
    assert find_pairs(far, Y) == []
    shifted = transform_segments([0.7, 0.7, 0.0], Y)  # mid-points 1 m apart > 0.5 m
    assert find_pairs(shifted, Y) == []
    short = Y.copy()
    short[:, 2:] = short[:, :2] + 0.2 * (short[:, 2:] - short[:, :2])  # all < 2 m
    assert find_pairs(short, short) == []
    assert np.allclose(correct(short, short)[0], 0.0)


def test_only_the_ten_longest_are_used() -> None:
    many = np.array([[0.0, 3.0 + k, 2.5 + 0.1 * k, 3.0 + k] for k in range(15)])
    pairs = find_pairs(many, many, CorrectionConfig())
    assert len(pairs) == 10 and {i for i, _ in pairs} == set(range(5, 15))


def test_literal_pairing_and_bad_config() -> None:
    X = transform_segments([0.05, 0.0, 0.0], Y)
    assert find_pairs(X, Y, CorrectionConfig(pairing="length"))
    with pytest.raises(ConfigError):
        CorrectionConfig(pairing="nope")
