"""The SCIP 2.0 driver against the emulator on a pty: handshake, streaming, every fault."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from freewalk.core.messages import LaserScan
from freewalk.errors import DeviceError
from freewalk.sensors.emulators.hokuyo_emulator import HokuyoEmulator
from freewalk.sensors.emulators.microstrain_emulator import MicrostrainEmulator
from freewalk.sensors.hokuyo import HokuyoConfig, HokuyoDriver


@pytest.fixture
def emulator() -> Iterator[HokuyoEmulator]:
    with HokuyoEmulator(room="hive", seed=1) as em:
        yield em


def _collect(d: HokuyoDriver, n: int, max_s: float = 3.0) -> list[LaserScan]:
    out: list[LaserScan] = []
    for s in d.scans(max_s):
        out.append(s)
        if len(out) >= n:
            break
    return out


def test_handshake_reads_version_parameters_and_state(emulator: HokuyoEmulator) -> None:
    with HokuyoDriver(HokuyoConfig(port=emulator.path)) as d:
        info = d.info
        assert info is not None
        assert "UTM-30LX" in info.version["PROD"]
        assert info.params["ARES"] == "1440" and info.geometry.afrt == 540
        assert info.state["LASR"] == "OFF"  # II comes before BM
        assert info.baudrate == 115200
        assert emulator.laser_on


def test_streaming_scans_in_the_laser_frame(emulator: HokuyoEmulator) -> None:
    with HokuyoDriver(HokuyoConfig(port=emulator.path)) as d:
        scans = _collect(d, 12)
    assert len(scans) == 12
    s = scans[-1]
    assert s.n_beams == 1081 and s.frame_id == "laser"
    assert s.angle_min_rad == pytest.approx(np.deg2rad(-135))
    assert s.angle_max_rad == pytest.approx(np.deg2rad(135))
    assert s.scan_time_s == pytest.approx(0.025)
    assert s.valid_mask().sum() > 900  # inside the hive room most beams hit a wall
    assert np.nanmax(s.ranges_m[s.valid_mask()]) < 30.0
    dt = np.diff([x.t_s for x in scans])
    assert np.all(dt > 0) and np.median(dt) == pytest.approx(0.025, abs=0.004)
    assert d.stats.checksum_errors == d.stats.truncated == 0


def test_timestamp_wrap_keeps_time_monotonic() -> None:
    with (
        HokuyoEmulator(clock_start_ms=(1 << 24) - 300) as em,
        HokuyoDriver(HokuyoConfig(port=em.path)) as d,
    ):
        scans = _collect(d, 25)
        assert d._unwrap.wraps == 1
    dt = np.diff([x.t_s for x in scans])
    assert np.all(dt > 0) and np.max(dt) < 0.1


@pytest.mark.parametrize(
    "kind, counter", [("checksum", "checksum_errors"), ("truncate", "truncated")]
)
def test_corrupt_scans_are_dropped_and_counted(
    emulator: HokuyoEmulator, kind: str, counter: str
) -> None:
    with HokuyoDriver(HokuyoConfig(port=emulator.path)) as d:
        _collect(d, 2)
        for _ in range(3):
            emulator.queue_fault(kind)
        scans = _collect(d, 8)
        assert getattr(d.stats, counter) == 3
        assert len(scans) == 8 and all(s.n_beams == 1081 for s in scans)


def test_garbage_before_a_scan_is_skipped_and_the_scan_kept(emulator: HokuyoEmulator) -> None:
    with HokuyoDriver(HokuyoConfig(port=emulator.path)) as d:
        _collect(d, 2)
        emulator.queue_fault("garbage")
        _collect(d, 5)
        assert d.stats.garbage_bytes == 17
        assert d.stats.checksum_errors == d.stats.truncated == 0


def test_wrong_baud_rate_is_reported_and_autobaud_finds_the_right_one() -> None:
    with HokuyoEmulator(baudrate=19200) as em:
        with pytest.raises(DeviceError, match="wrong baud rate"):
            HokuyoDriver(HokuyoConfig(port=em.path, baudrates=(115200,))).open()
        with HokuyoDriver(HokuyoConfig(port=em.path)) as d:
            assert d.info is not None and d.info.baudrate == 19200
            assert len(_collect(d, 3)) == 3


def test_a_device_that_is_not_a_hokuyo() -> None:
    with MicrostrainEmulator() as em:
        with pytest.raises(DeviceError, match="not a Hokuyo"):
            HokuyoDriver(HokuyoConfig(port=em.path, baudrates=(115200, 19200))).open()


def test_nothing_on_the_port(tmp_path: Path) -> None:
    with pytest.raises(DeviceError, match="cannot open"):
        HokuyoDriver(HokuyoConfig(port=str(tmp_path / "ttyACM9"))).open()


def test_unplug_mid_stream_then_reconnect(tmp_path: Path) -> None:
    link = tmp_path / "ttyACM0"
    with (
        HokuyoEmulator(link=link) as em,
        HokuyoDriver(HokuyoConfig(port=str(link), reconnect_timeout_s=5.0)) as d,
    ):
        before = _collect(d, 4)
        em.unplug()
        threading.Timer(0.4, em.replug).start()
        after = _collect(d, 6, max_s=6.0)
        assert d.stats.reconnects == 1
    assert len(before) == 4 and len(after) == 6
    assert after[0].t_s > before[-1].t_s


def test_unplug_without_reconnect_raises(emulator: HokuyoEmulator) -> None:
    d = HokuyoDriver(HokuyoConfig(port=emulator.path, reconnect=False))
    d.open()
    _collect(d, 2)
    emulator.unplug()
    with pytest.raises(DeviceError, match="unplugged"):
        _collect(d, 5)
    d.close()
