"""FQA in ENU/FLU: exact on clean data, agrees with ahrs, tracks through +-90 pitch, 180 yaw."""

from __future__ import annotations

import numpy as np
import pytest

from freewalk.geometry.frames import frd_to_flu, ned_to_enu, q_enu_flu_from_ned_frd
from freewalk.geometry.quaternion import q_angle_between, q_conj, q_from_euler, q_rotate, q_to_euler
from freewalk.inertial.fqa import fqa, fqa_batch

G = 9.80665
DIP = np.radians(60.0)
MAG_REF = np.array([0.0, np.cos(DIP), -np.sin(DIP)]) * 48e-6  # ENU: north and down


def measure(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Noiseless accel (specific force, +g up) and mag in the body of orientation q."""
    qc = q_conj(q)
    return q_rotate(qc, [0.0, 0.0, G]), q_rotate(qc, MAG_REF)


def test_level_sensor_is_identity() -> None:
    # level, field along body +y (north) and down: identity (x east, y north, z up)
    assert (
        q_angle_between(fqa([0.0, 0.0, G], [0.0, 1.0, -1.0], mag_ref=MAG_REF), [1.0, 0.0, 0.0, 0.0])
        < 1e-9
    )
    # field along body +x: the body x axis points north, i.e. yaw +90 deg in ENU
    assert q_to_euler(fqa([0.0, 0.0, G], [1.0, 0.0, -1.0], mag_ref=MAG_REF))[2] == pytest.approx(
        np.pi / 2
    )


def test_nose_down_pitch_sign() -> None:
    # REP 103: positive pitch turns +x down; the up vector then has a negative body x.
    th = np.radians(30.0)
    q = fqa([-G * np.sin(th), 0.0, G * np.cos(th)])
    assert q_to_euler(q)[1] == pytest.approx(th, abs=1e-9)


def test_random_orientations_exact() -> None:
    rng = np.random.default_rng(3)
    for _ in range(500):
        q = q_from_euler(
            rng.uniform(-np.pi, np.pi), rng.uniform(-1.5, 1.5), rng.uniform(-np.pi, np.pi)
        )
        a, m = measure(q)
        assert q_angle_between(fqa(a, m, mag_ref=MAG_REF), q) < 1e-7


@pytest.mark.parametrize("pitch_deg", [84.0, 85.0, 89.9, 90.0, 90.1, -89.9, -90.0, -90.1, 95.0])
def test_tracks_through_vertical_pitch(pitch_deg: float) -> None:
    for yaw in (-2.0, 0.3, 1.0):
        for roll in (-0.5, 0.0, 0.7):
            q = q_from_euler(roll, np.radians(pitch_deg), yaw)
            a, m = measure(q)
            assert q_angle_between(fqa(a, m, mag_ref=MAG_REF), q) < 1e-7


def test_continuous_sweep_through_90_pitch() -> None:
    qs = [q_from_euler(0.2, np.radians(p), 0.5) for p in np.linspace(80.0, 100.0, 401)]
    est = [fqa(*measure(q), mag_ref=MAG_REF) for q in qs]
    err = [q_angle_between(e, q) for e, q in zip(est, qs, strict=True)]
    assert max(err) < 1e-7


@pytest.mark.parametrize("yaw_deg", [180.0, -180.0, 179.999, -179.999])
def test_yaw_180_does_not_fail(yaw_deg: float) -> None:
    q = q_from_euler(0.0, 0.0, np.radians(yaw_deg))
    a, m = measure(q)
    est = fqa(a, m, mag_ref=MAG_REF)
    assert np.linalg.norm(est) == pytest.approx(1.0)
    assert q_angle_between(est, q) < 1e-6
    q2 = q_from_euler(np.pi, 0.0, 0.0)  # roll 180 (upside down)
    assert q_angle_between(fqa(*measure(q2), mag_ref=MAG_REF), q2) < 1e-7


def test_agrees_with_ahrs_where_it_works() -> None:
    ahrs = pytest.importorskip("ahrs")
    rng = np.random.default_rng(7)
    ref_ned = ned_to_enu(MAG_REF) * 1e6  # ENU -> NED is the same swap; uT
    oracle = ahrs.filters.FQA(mag_ref=ref_ned)
    for _ in range(200):
        q = q_from_euler(rng.uniform(-3.0, 3.0), rng.uniform(-1.4, 1.4), rng.uniform(-3.0, 3.0))
        a, m = measure(q)
        q_ned = oracle.estimate(frd_to_flu(a), frd_to_flu(m) * 1e6)  # FLU -> FRD is its own inverse
        assert q_angle_between(q_enu_flu_from_ned_frd(q_ned), fqa(a, m, mag_ref=MAG_REF)) < 1e-6


def test_without_magnetometer_keeps_previous_yaw() -> None:
    q = q_from_euler(0.3, -0.4, 2.5)
    a, _ = measure(q)
    assert q_angle_between(fqa(a, q_prev=q), q) < 1e-9
    assert q_to_euler(fqa(a))[2] == pytest.approx(0.0, abs=1e-9)
    q_v = q_from_euler(0.1, np.radians(89.95), 1.0)  # near the singularity too
    assert q_angle_between(fqa(measure(q_v)[0], q_prev=q_v), q_v) < 1e-6


def test_batch_matches_single() -> None:
    rng = np.random.default_rng(1)
    qs = np.array([q_from_euler(*rng.uniform(-1.0, 1.0, 3)) for _ in range(20)])
    acc = np.array([measure(q)[0] for q in qs])
    mag = np.array([measure(q)[1] for q in qs])
    batch = fqa_batch(acc, mag, MAG_REF)
    assert np.all(q_angle_between(batch, qs) < 1e-7)
    bad = fqa_batch(np.zeros((1, 3)))
    assert np.isnan(bad).all()


@pytest.mark.parametrize("accel", [[0.0, 0.0, 0.0], [np.nan, 0.0, 9.8], [np.inf, 0.0, 1.0]])
def test_invalid_accelerometer_raises(accel: list[float]) -> None:
    with pytest.raises(ValueError, match="accelerometer"):
        fqa(accel)


def test_vertical_field_falls_back_to_previous_yaw() -> None:
    q = q_from_euler(0.0, 0.0, 1.2)
    assert q_angle_between(fqa([0, 0, G], [0.0, 0.0, -1.0], q_prev=q), q) < 1e-9
