"""The 3DM-GX3-25 driver against the emulator on a pty: handshake, streaming, every fault."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from freewalk.core.messages import ImuSample
from freewalk.errors import ConfigError, DeviceError
from freewalk.geometry.quaternion import q_rotate
from freewalk.sensors.emulators.hokuyo_emulator import HokuyoEmulator
from freewalk.sensors.emulators.microstrain_emulator import MicrostrainEmulator
from freewalk.sensors.microstrain import MicrostrainConfig, MicrostrainDriver


@pytest.fixture
def emulator() -> Iterator[MicrostrainEmulator]:
    with MicrostrainEmulator(seed=2) as em:
        yield em


def _collect(d: MicrostrainDriver, n: int, max_s: float = 3.0) -> list[ImuSample]:
    out: list[ImuSample] = []
    for s in d.samples(max_s):
        out.append(s)
        if len(out) >= n:
            break
    return out


def test_handshake_sets_the_rate(emulator: MicrostrainEmulator) -> None:
    with MicrostrainDriver(MicrostrainConfig(port=emulator.path, rate_hz=100.0)) as d:
        assert d.info is not None
        assert d.info.model == "3DM-GX3-25"
        assert d.info.sampling.decimation == 10 and emulator.rate_hz == 100.0
        samples = _collect(d, 20)
    dt = np.diff([s.t_s for s in samples])
    assert np.median(dt) == pytest.approx(0.01, abs=1e-4)


def test_streams_1khz_in_flu_si(emulator: MicrostrainEmulator) -> None:
    with MicrostrainDriver(MicrostrainConfig(port=emulator.path)) as d:
        samples = _collect(d, 600)
        assert d.stats.checksum_errors == d.stats.truncated == d.stats.garbage_bytes == 0
    t = np.array([s.t_s for s in samples])
    assert np.all(np.diff(t) > 0) and np.median(np.diff(t)) == pytest.approx(1e-3, abs=2e-5)
    acc = np.array([s.accel_m_s2 for s in samples])
    mag = np.array([s.mag_t for s in samples])
    # the walk starts in stance, level: specific force +g up (FLU), field ~ 48 uT
    assert np.mean(acc[:100, 2]) == pytest.approx(9.80665, abs=0.05)
    assert np.mean(np.linalg.norm(mag, axis=1)) == pytest.approx(48.3e-6, rel=0.01)
    assert samples[0].frame_id == "foot_imu" and samples[0].quaternion is None


def test_orientation_mode_quaternion_agrees_with_gravity(emulator: MicrostrainEmulator) -> None:
    with MicrostrainDriver(MicrostrainConfig(port=emulator.path, orientation=True)) as d:
        samples = _collect(d, 1200)
    for s in samples[::50]:
        assert s.quaternion is not None
        assert np.linalg.norm(s.quaternion) == pytest.approx(1.0, abs=1e-6)
    # in stance (first 0.6 s) the specific force rotated into ENU points up
    up = np.mean(
        [q_rotate(s.quaternion, s.accel_m_s2) for s in samples[:500] if s.quaternion is not None],
        axis=0,
    )
    np.testing.assert_allclose(up, [0, 0, 9.80665], atol=0.05)


def test_timer_wrap() -> None:
    with (
        MicrostrainEmulator(timer_start_ticks=(1 << 32) - 10_000) as em,
        MicrostrainDriver(MicrostrainConfig(port=em.path)) as d,
    ):
        samples = _collect(d, 400)
        assert d._unwrap.wraps == 1
    assert np.all(np.diff([s.t_s for s in samples]) > 0)


@pytest.mark.parametrize(
    "kind, counter",
    [("checksum", "checksum_errors"), ("truncate", "truncated"), ("garbage", "garbage_bytes")],
)
def test_faults_are_dropped_counted_and_the_stream_resyncs(
    emulator: MicrostrainEmulator, kind: str, counter: str
) -> None:
    with MicrostrainDriver(MicrostrainConfig(port=emulator.path)) as d:
        _collect(d, 50)
        for _ in range(3):  # isolated faults, 20 good packets apart
            emulator.queue_fault(kind)
            _collect(d, 20)
        after = _collect(d, 300)
        expected = 21 if kind == "garbage" else 3  # 3 x 7 garbage bytes
        assert getattr(d.stats, counter) == expected
        others = {"checksum_errors", "truncated", "garbage_bytes"} - {counter}
        assert all(getattr(d.stats, k) == 0 for k in others)
    assert len(after) == 300


def test_wrong_baud_rate_is_reported_and_autobaud_finds_it() -> None:
    with MicrostrainEmulator(baudrate=460800) as em:
        with pytest.raises(DeviceError, match="wrong baud rate"):
            MicrostrainDriver(MicrostrainConfig(port=em.path, baudrates=(115200,))).open()
        with MicrostrainDriver(MicrostrainConfig(port=em.path)) as d:
            assert d.info is not None and d.info.baudrate == 460800


def test_a_device_that_is_not_a_microstrain() -> None:
    with HokuyoEmulator() as em:
        with pytest.raises(DeviceError, match="not a MicroStrain"):
            MicrostrainDriver(MicrostrainConfig(port=em.path, baudrates=(115200,))).open()


def test_rate_must_be_1000_over_an_integer() -> None:
    with pytest.raises(ConfigError, match="decimation"):
        MicrostrainDriver(MicrostrainConfig(port="/dev/null", rate_hz=300.0))


def test_unplug_mid_stream_then_reconnect(tmp_path: Path) -> None:
    link = tmp_path / "ttyUSB0"
    with (
        MicrostrainEmulator(link=link) as em,
        MicrostrainDriver(MicrostrainConfig(port=str(link))) as d,
    ):
        before = _collect(d, 100)
        em.unplug()
        threading.Timer(0.4, em.replug).start()
        after = _collect(d, 100, max_s=6.0)
        assert d.stats.reconnects == 1
    assert len(after) == 100 and after[0].t_s > before[-1].t_s


def test_the_simulated_walker_feeds_the_stream() -> None:
    with (
        MicrostrainEmulator(walker="sim", seed=3) as em,
        MicrostrainDriver(MicrostrainConfig(port=em.path, rate_hz=200.0)) as d,
    ):
        samples = _collect(d, 300)
        assert d.stats.checksum_errors == d.stats.truncated == d.stats.garbage_bytes == 0
    acc = np.array([s.accel_m_s2 for s in samples])
    assert np.median(np.diff([s.t_s for s in samples])) == pytest.approx(0.005, abs=2e-4)
    norm = np.linalg.norm(acc, axis=1)
    assert norm[0] == pytest.approx(9.81, abs=0.3)  # standing still at first: +g
    assert norm.max() > 15.0  # then the foot swings
    assert np.ptp(np.array([s.gyro_rad_s for s in samples])[:, 1]) > 1.0  # the foot swings
