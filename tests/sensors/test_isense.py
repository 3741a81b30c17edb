"""The InterSense binding against a stand-in libisense.so built with gcc from isense.h's layout."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from freewalk.errors import DependencyError, DeviceError
from freewalk.geometry.quaternion import q_rotate
from freewalk.sensors import isense
from freewalk.sensors.isense import IsenseConfig, IsenseTracker

STUB = Path(__file__).with_name("isense_stub.c")


@pytest.fixture(scope="module")
def stub_lib(tmp_path_factory: pytest.TempPathFactory) -> str:
    gcc = shutil.which("gcc") or shutil.which("cc")
    assert gcc is not None, "a C compiler is needed to build the isense stand-in"
    out = tmp_path_factory.mktemp("isense") / "libisense.so"
    subprocess.run(
        [gcc, "-shared", "-fPIC", "-O1", "-o", str(out), str(STUB), "-lm"], check=True, timeout=60
    )
    return str(out)


def test_struct_layout_matches_the_c_declarations(stub_lib: str) -> None:
    lib = ctypes.CDLL(stub_lib)
    out = (ctypes.c_int * 6)()
    lib.stub_layout(out)
    assert list(out) == [
        ctypes.sizeof(isense.StationState),
        isense.StationState.TimeStamp.offset,
        isense.StationState.StillTime.offset,
        ctypes.sizeof(isense.StationInfo),
        isense.StationInfo.AngleFormat.offset,
        ctypes.sizeof(isense.TrackingData),
    ]


def test_quaternion_output_converted_to_enu_flu(stub_lib: str) -> None:
    with IsenseTracker(IsenseConfig(library=stub_lib, prediction_ms=20)) as trk:
        samples = [trk.read() for _ in range(50)]
        assert ctypes.CDLL(stub_lib).stub_prediction() == 20
    got = [s for s in samples if s is not None]
    assert len(got) == 50 and got[0].frame_id == "head_imu"
    s = got[-1]
    assert s.quaternion is not None and np.all(np.isnan(s.accel_m_s2))
    # the stub turns clockwise in NED at 0.5 rad/s: in ENU the heading turns clockwise too,
    # starting from north (+y in ENU)
    yaw_ned = 0.5 * 0.01 * 50
    fwd = q_rotate(s.quaternion, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(fwd, [np.sin(yaw_ned), np.cos(yaw_ned), 0.0], atol=1e-5)
    dt = np.diff([x.t_s for x in got])
    np.testing.assert_allclose(dt, 0.01, atol=1e-5)


def test_closes_its_handle(stub_lib: str) -> None:
    lib = ctypes.CDLL(stub_lib)
    before = lib.stub_open_handles()
    with IsenseTracker(IsenseConfig(library=stub_lib)):
        assert lib.stub_open_handles() == before + 1
    assert lib.stub_open_handles() == before


def test_no_tracker_on_the_port(stub_lib: str) -> None:
    with pytest.raises(DeviceError, match="no InterSense tracker answered on port 99"):
        IsenseTracker(IsenseConfig(library=stub_lib, comm_port=99)).open()


def test_unplugged_tracker(stub_lib: str) -> None:
    trk = IsenseTracker(IsenseConfig(library=stub_lib))
    trk.open()
    ctypes.CDLL(stub_lib).stub_unplug()
    with pytest.raises(DeviceError, match="stopped answering"):
        trk.read()
    trk.close()


def test_missing_library_names_what_to_install(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("FREEWALK_ISENSE_LIB", raising=False)
    monkeypatch.setattr(isense.ctypes.util, "find_library", lambda name: None)
    with pytest.raises(DependencyError, match="InterSense SDK"):
        IsenseTracker(IsenseConfig(library=str(tmp_path / "nope.so"))).open()


def test_a_library_that_is_not_isense(tmp_path: Path) -> None:
    libm = ctypes.util.find_library("m")
    assert libm is not None
    with pytest.raises(DeviceError, match="not InterSense"):
        IsenseTracker(IsenseConfig(library=libm)).open()
