"""SensorConnect and xio readers: real files load in our frames; bad files counted or refused."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from freewalk.errors import FormatError
from freewalk.geometry.quaternion import q_rotate
from freewalk.logs.imu_sensorconnect import read_sensorconnect
from freewalk.logs.imu_sensorconnect import sniff as sniff_sc
from freewalk.logs.imu_xio import read_xio
from freewalk.logs.imu_xio import sniff as sniff_xio
from freewalk.logs.sources import detect_imu_format, load_imu_log

G = 9.80665
SC_HEADER = (
    "Time,inertial-1.2:scaledAccelX,inertial-1.2:scaledAccelY,inertial-1.2:scaledAccelZ,"
    "inertial-1.2:scaledGyroX,inertial-1.2:scaledGyroY,inertial-1.2:scaledGyroZ"
)
XIO_HEADER = (
    "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),"
    "Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)"
)


def sc_rows(n: int = 50) -> list[str]:
    return [f"{i * 0.005:.4f},0.0,0.0,-1.0,0.01,0.02,0.03" for i in range(n)]


def write(tmp: Path, name: str, header: str, rows: list[str], gz: bool = False) -> Path:
    text = "\n".join([header, *rows]) + "\n"
    p = tmp / name
    if gz:
        with gzip.open(p, "wt") as fh:
            fh.write(text)
    else:
        p.write_text(text)
    return p


def test_real_sensorconnect_file(shared_data: Path) -> None:
    path = shared_data / "imu/gait-driven/SensorConnectData_31.csv.gz"
    log = load_imu_log(path)
    imu = log.imu
    assert log.format == "sensorconnect" and len(imu) == 8549
    assert imu.rate_hz == pytest.approx(200.0, rel=0.01)
    # FRD -> FLU: still at the start, specific force about +1 g, up in the world
    a0 = imu.accel_m_s2[:100].mean(axis=0)
    assert np.linalg.norm(a0) == pytest.approx(G, rel=0.01)
    assert a0[2] > 0
    # the device's own orientation, converted to ENU <- FLU, puts that force on +z
    up = q_rotate(imu.quaternion[50], a0)
    assert up[2] / np.linalg.norm(up) > 0.999
    assert imu.mag_t is not None and 20e-6 < np.linalg.norm(imu.mag_t[0]) < 70e-6
    assert np.asarray(log.meta["footprints_m"]).shape == (34, 2)
    assert log.meta["n_strides_truth"] == 33


def test_real_xio_file_and_its_repeats(shared_data: Path) -> None:
    path = shared_data / "imu/xio-gait-tracking/short_walk.csv.gz"
    assert detect_imu_format(path) == "xio"
    log = load_imu_log(path)
    counts = log.meta["counts"]
    assert counts["repeated_timestamps"] == 205 and counts["rows"] == 16539
    assert len(log.imu) == 16539 - 205
    assert np.all(np.diff(log.imu.t_s) > 0)
    a0 = log.imu.accel_m_s2[:100].mean(axis=0)
    assert np.linalg.norm(a0) == pytest.approx(G, rel=0.02) and a0[2] > 0


def test_xio_axes_are_flu(shared_data: Path) -> None:
    """Each stride moves along +x of the foot's heading: x forward, so the axes are FLU."""
    from freewalk.inertial.pipeline import track_foot

    tr = track_foot(load_imu_log(shared_data / "imu/xio-gait-tracking/short_walk.csv.gz").imu)
    assert abs(tr.heading_offset_rad) < np.radians(20.0)


def test_sniffers() -> None:
    assert sniff_sc(SC_HEADER) and not sniff_xio(SC_HEADER)
    assert sniff_xio(XIO_HEADER) and not sniff_sc(XIO_HEADER)
    assert not sniff_sc("") and not sniff_xio("a,b,c")


def test_synthetic_sensorconnect_converts_units(tmp_path: Path) -> None:
    log = read_sensorconnect(write(tmp_path, "a.csv.gz", SC_HEADER, sc_rows(), gz=True))
    assert np.allclose(log.imu.accel_m_s2[0], [0.0, 0.0, G])
    assert np.allclose(log.imu.gyro_rad_s[0], [0.01, -0.02, -0.03])
    assert log.imu.mag_t is None and log.imu.quaternion is None and "footprints_m" not in log.meta


def test_counted_defects(tmp_path: Path) -> None:
    rows = sc_rows(60)
    rows[10] = rows[9]  # repeated timestamp
    rows[20] = "0.0001,0.0,0.0,-1.0,0.0,0.0,0.0"  # back in time
    rows[30] = "0.15,nan,0.0,-1.0,0.0,0.0,0.0"  # NaN
    rows[40] = "0.2,0.0,0.0,-1.0,0.0,,0.0"  # empty field
    rows.append("9.0,0.0,0.0,-1.0,0.0,0.0,0.0")  # a gap
    rows.append("9.005,0.0,0.0")  # truncated last line
    log = read_sensorconnect(write(tmp_path, "b.csv", SC_HEADER, rows))
    c = log.meta["counts"]
    assert (c["repeated_timestamps"], c["non_monotonic"], c["nan_rows"]) == (1, 1, 2)
    assert (c["gaps"], c["truncated_last_line"]) == (1, 1)
    assert len(log.imu) == 61 - 4


def test_saturation_is_counted(tmp_path: Path) -> None:
    rows = [f"{i * 0.0025:.4f},2000.0,0.0,0.0,0.0,0.0,1.0" for i in range(5)]
    rows += [f"{(i + 5) * 0.0025:.4f},10.0,0.0,0.0,0.0,0.0,1.0" for i in range(5)]
    log = read_xio(write(tmp_path, "s.csv", XIO_HEADER, rows))
    assert log.meta["counts"]["saturated_gyro"] == 5
    assert np.allclose(log.imu.gyro_rad_s[5], [np.radians(10.0), 0.0, 0.0])


@pytest.mark.parametrize(
    ("header", "rows", "match"),
    [
        (
            SC_HEADER.replace(",inertial-1.2:scaledGyroZ", ""),
            [r.rsplit(",", 1)[0] for r in sc_rows()],
            "missing column.*scaledGyroZ",
        ),
        (SC_HEADER, [*sc_rows(5), "0.1,abc,0,0,0,0,0", *sc_rows(5)], r":7: bad row"),
        (SC_HEADER, [*sc_rows(5), "0.1,0,0", *sc_rows(5)], r":7: bad row \(3 fields"),
        (SC_HEADER, [], "no data rows"),
        (SC_HEADER, [f"{1.0 - i * 0.01:.3f},0,0,-1,0,0,0" for i in range(30)], "backward"),
    ],
)
def test_bad_files_raise_one_clear_error(
    tmp_path: Path, header: str, rows: list[str], match: str
) -> None:
    with pytest.raises(FormatError, match=match) as info:
        read_sensorconnect(write(tmp_path, "bad.csv", header, rows))
    assert "bad.csv" in str(info.value)


def test_unknown_format_and_empty_file(tmp_path: Path) -> None:
    p = write(tmp_path, "x.csv", "a,b,c", ["1,2,3"])
    with pytest.raises(FormatError, match="unknown IMU file format"):
        load_imu_log(p)
    e = tmp_path / "e.csv"
    e.write_text("")
    with pytest.raises(FormatError, match="empty file"):
        read_xio(e)


def test_round_trip_through_own_csv_writer(tmp_path: Path) -> None:
    """What we read equals what was written, in SI and FLU (writer = the test's own rows)."""
    rng = np.random.default_rng(5)
    t = np.arange(40) * 0.0025
    g = rng.normal(0.0, 50.0, (40, 3))
    a = rng.normal(0.0, 1.0, (40, 3))
    rows = [
        ",".join(f"{v:.9g}" for v in (ti, *gi, *ai)) for ti, gi, ai in zip(t, g, a, strict=True)
    ]
    log = read_xio(write(tmp_path, "r.csv", XIO_HEADER, rows))
    assert np.allclose(log.imu.gyro_rad_s, np.radians(g), rtol=1e-8)
    assert np.allclose(log.imu.accel_m_s2, a * G, rtol=1e-8)
    assert np.allclose(log.imu.t_s, t)
