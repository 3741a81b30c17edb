"""SensorConnect estimation-filter exports (``est*``, ``:valid`` flags) and PyShoe .mat walks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io

from freewalk.errors import FormatError
from freewalk.logs.imu_pyshoe import read_pyshoe
from freewalk.logs.imu_sensorconnect import read_sensorconnect
from freewalk.logs.sources import detect_imu_format, load_imu_log

G = 9.80665
P = "inertial-6253.76535:"
EST_COLS = [f"estCompensatedAccel{a}" for a in "XYZ"] + [f"estAngularRate{a}" for a in "XYZ"]
EST_HEADER = "Time," + ",".join(f"{P}{c},{P}{c}:valid" for c in EST_COLS)
SHORT_WALK = "2017-11-22-11-52-02.mat"


def est_rows(n: int = 400, dt: float = 0.004) -> list[str]:
    vals = [0.0, 0.0, -G, 0.01, 0.02, 0.03]
    return [f"{i * dt:.6f}," + ",".join(f"{v},1" for v in vals) for i in range(n)]


def write(tmp: Path, rows: list[str], header: str = EST_HEADER) -> Path:
    p = tmp / "est.csv"
    p.write_text("\n".join([header, *rows]) + "\n")
    return p


def test_real_estimation_filter_export(shared_data: Path) -> None:
    log = load_imu_log(shared_data / "imu/gait-driven/SensorConnectData_45.csv.gz")
    imu = log.imu
    assert log.format == "sensorconnect" and log.meta["channels"] == "estimated"
    assert imu.rate_hz == pytest.approx(250.0, rel=0.01)
    a0 = imu.accel_m_s2[:100].mean(axis=0)  # m/s^2 with gravity, FRD -> FLU: +g up
    assert np.linalg.norm(a0) == pytest.approx(G, rel=0.02) and a0[2] > 0
    counts = log.meta["counts"]
    assert counts["invalid_samples"] == 0 and counts["invalid_orientation"] > 20000
    assert imu.quaternion is None  # mostly-invalid orientation is not half-used
    assert np.asarray(log.meta["footprints_m"]).shape[1] == 2


def test_an_invalid_flag_drops_and_counts_the_sample(tmp_path: Path) -> None:
    rows = est_rows()
    f = rows[7].split(",")
    f[2] = "0"  # estCompensatedAccelX:valid
    rows[7] = ",".join(f)
    log = read_sensorconnect(write(tmp_path, rows))
    assert len(log.imu) == 399 and log.meta["counts"]["invalid_samples"] == 1
    assert log.meta["counts"]["nan_rows"] == 0
    assert 7 * 0.004 not in log.imu.t_s.round(6).tolist()


def test_many_invalid_flags_refuse_the_file(tmp_path: Path) -> None:
    rows = [r.replace(",1", ",0", 1) if i % 3 == 0 else r for i, r in enumerate(est_rows())]
    with pytest.raises(FormatError, match="flagged-invalid"):
        read_sensorconnect(write(tmp_path, rows))


def test_a_missing_column_is_one_error(tmp_path: Path) -> None:
    header = EST_HEADER.replace(f"{P}estAngularRateZ,{P}estAngularRateZ:valid", "x,y")
    with pytest.raises(FormatError, match="estAngularRateZ") as info:
        read_sensorconnect(write(tmp_path, est_rows(), header))
    assert ":1:" in str(info.value)


def test_a_rate_change_mid_file_is_one_error(tmp_path: Path) -> None:
    rows = est_rows(400, 0.004)
    t_end = 400 * 0.004
    vals = ",".join(f"{v},1" for v in [0.0, 0.0, -G, 0.01, 0.02, 0.03])
    rows += [f"{t_end + i * 0.01:.6f},{vals}" for i in range(400)]
    with pytest.raises(FormatError, match=r"sample rate changes from 250\.0 Hz to 100\.0 Hz"):
        read_sensorconnect(write(tmp_path, rows))


def test_real_pyshoe_walk(shared_data: Path) -> None:
    path = shared_data / "imu/pyshoe-vicon" / SHORT_WALK
    assert detect_imu_format(path) == "pyshoe"
    log = load_imu_log(path)
    imu, gt = log.imu, np.asarray(log.meta["truth_positions_m"])
    assert log.format == "pyshoe" and gt.shape == (len(imu), 3)
    assert imu.rate_hz == pytest.approx(200.0, rel=0.01)
    a0 = imu.accel_m_s2[:50].mean(axis=0)
    assert a0[2] > 9.0  # (x, y, -z): +g up
    assert log.meta["authors_best_error_m"] == pytest.approx(0.024)
    assert set(log.meta["authors_trial_error_m"]) == {"shoe", "ared", "amvd", "mbgtd", "vicon"}


def test_pyshoe_axes_are_a_proper_rotation_of_the_mocap(shared_data: Path) -> None:
    """README axes: the dead-reckoned path fits the mocap; the mirror reading does not."""
    from dataclasses import replace

    from freewalk.inertial.adaptive import detect_adaptive
    from freewalk.inertial.eskf import eskf_navigate
    from freewalk.inertial.evaluation import truth_error

    log = load_imu_log(shared_data / "imu/pyshoe-vicon" / SHORT_WALK)
    gt = np.asarray(log.meta["truth_positions_m"])
    st = detect_adaptive(log.imu)
    ours = truth_error(eskf_navigate(log.imu, st).positions_m, gt)["armse_2d_m"]
    mirror = replace(
        log.imu,
        accel_m_s2=log.imu.accel_m_s2 * [1, -1, 1],
        gyro_rad_s=log.imu.gyro_rad_s * [-1, 1, -1],
    )  # mirrored in y
    theirs = truth_error(eskf_navigate(mirror, st).positions_m, gt)["armse_2d_m"]
    assert ours < 0.15 and theirs > 3 * ours


def _mat(tmp: Path, **arrays: object) -> Path:
    p = tmp / "walk.mat"
    scipy.io.savemat(p, arrays)
    return p


def test_pyshoe_bad_files(tmp_path: Path, shared_data: Path) -> None:
    n = 300
    ts = np.arange(n) * 0.005
    imu = np.tile([0.0, 0.0, -G, 0.0, 0.0, 0.0], (n, 1))
    gt = np.zeros((n, 3))
    with pytest.raises(FormatError, match="no gt"):
        read_pyshoe(_mat(tmp_path, imu=imu, ts=ts[None]))
    with pytest.raises(FormatError, match="expected"):
        read_pyshoe(_mat(tmp_path, imu=imu[:, :5], ts=ts[None], gt=gt))
    with pytest.raises(FormatError, match="not a PyShoe walk"):
        read_pyshoe(shared_data / "imu/gait-driven/SensorConnectData_31.mat")
    bad = tmp_path / "broken.mat"
    bad.write_bytes(b"MATLAB 5.0 MAT-file" + b"\0" * 50)
    with pytest.raises(FormatError, match="cannot read"):
        load_imu_log(bad)
    # NaN samples dropped with their truth; NaN truth kept and counted
    imu2, gt2 = imu.copy(), gt.copy()
    imu2[10] = np.nan
    gt2[20] = np.nan
    log = read_pyshoe(_mat(tmp_path, imu=imu2, ts=ts[None], gt=gt2))
    assert len(log.imu) == n - 1 and log.meta["counts"]["nan_rows"] == 1
    assert log.meta["counts"]["truth_nan_rows"] == 1
    ts3 = np.r_[ts[:200], ts[199] + 0.02 * np.arange(1, 201)]
    with pytest.raises(FormatError, match="sample rate changes"):
        read_pyshoe(
            _mat(tmp_path, imu=np.tile(imu[:1], (400, 1)), ts=ts3[None], gt=np.zeros((400, 3)))
        )
