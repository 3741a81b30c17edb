"""The IMU sensor models: noise level, bias, range, magnetic field and disturbance."""

from __future__ import annotations

import math

import numpy as np

from freewalk.sim.imu import (
    EARTH_FIELD_ENU_T,
    G_M_S2,
    GX3_25,
    INERTIACUBE2_PLUS,
    ImuSynth,
    MagneticDisturbance,
)

LEVEL = (1.0, 0.0, 0.0, 0.0)


def _still(
    synth: ImuSynth, n: int, q: tuple[float, float, float, float] = LEVEL
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = [
        synth.sample(k / synth.rate_hz, q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0))
        for k in range(n)
    ]
    return (
        np.array([x.accel_m_s2 for x in s]),
        np.array([x.gyro_rad_s for x in s]),
        np.array([x.mag_t for x in s]),
    )


def test_noise_matches_the_datasheet_density() -> None:
    synth = ImuSynth(GX3_25, 200.0, seed=1, frame_id="foot_imu")
    a, g, _ = _still(synth, 4000)
    # sigma per sample = density * sqrt(rate); bias drift is far smaller over 20 s
    assert abs(np.std(a[:, 0]) / (GX3_25.accel_noise_m_s2_rthz * math.sqrt(200)) - 1) < 0.1
    assert abs(np.std(g[:, 2]) / (GX3_25.gyro_noise_rad_s_rthz * math.sqrt(200)) - 1) < 0.1
    # the turn-on bias is constant and of the datasheet's size
    assert np.all(np.abs(np.mean(g, axis=0)) < 5 * GX3_25.gyro_turn_on_bias_rad_s)
    assert abs(np.mean(a[:, 2]) - G_M_S2) < 5 * GX3_25.accel_turn_on_bias_m_s2


def test_noise_free_reads_the_truth_in_the_sensor_frame() -> None:
    synth = ImuSynth(GX3_25, 100.0, seed=0, frame_id="foot_imu", noise=False)
    # rolled 90 deg about x (left side up): gravity's reaction appears on +y
    h = math.sqrt(0.5)
    a, g, m = _still(synth, 3, (h, h, 0.0, 0.0))
    np.testing.assert_allclose(a[0], [0.0, G_M_S2, 0.0], atol=1e-9)
    np.testing.assert_allclose(g[0], 0.0, atol=1e-12)
    bx, by, bz = EARTH_FIELD_ENU_T
    np.testing.assert_allclose(m[0], [bx, bz, -by], atol=1e-12)


def test_range_clips() -> None:
    synth = ImuSynth(GX3_25, 100.0, seed=0, frame_id="foot_imu", noise=False)
    s = synth.sample(0.0, LEVEL, (0.0, 0.0, 50.0), (100.0, 0.0, 0.0), (0.0, 0.0))
    assert s.gyro_rad_s[2] == GX3_25.gyro_range_rad_s
    assert s.accel_m_s2[0] == GX3_25.accel_range_m_s2


def test_magnetic_disturbance_is_local() -> None:
    d = MagneticDisturbance((5.0, 0.0), 1.0, (30e-6, 0.0, 0.0))
    synth = ImuSynth(GX3_25, 100.0, seed=0, frame_id="foot_imu", disturbances=(d,), noise=False)
    near = synth.field_enu_t(5.0, 0.0)
    far = synth.field_enu_t(-5.0, 0.0)
    assert near[0] == 30e-6 and abs(far[0]) < 1e-15


def test_head_unit_reports_its_own_orientation_with_small_error() -> None:
    synth = ImuSynth(INERTIACUBE2_PLUS, 100.0, seed=2, frame_id="head_imu")
    s = [
        synth.sample(k / 100.0, LEVEL, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0))
        for k in range(500)
    ]
    q = np.array([x.quaternion for x in s])
    ang = np.degrees(2 * np.arccos(np.clip(np.abs(q[:, 0]), 0, 1)))
    assert np.max(ang) < 5.0 and np.max(ang) > 0.0
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)


def test_seeded() -> None:
    a1, _, _ = _still(ImuSynth(GX3_25, 200.0, seed=5, frame_id="f"), 50)
    a2, _, _ = _still(ImuSynth(GX3_25, 200.0, seed=5, frame_id="f"), 50)
    a3, _, _ = _still(ImuSynth(GX3_25, 200.0, seed=6, frame_id="f"), 50)
    assert np.array_equal(a1, a2) and not np.array_equal(a1, a3)
