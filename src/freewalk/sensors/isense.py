"""InterSense InertiaCube2+ (head IMU) through InterSense's closed ``isense`` library (ctypes).

The library (libisense.so / isense.dll, from the InterSense SDK) is found by, in order:
``IsenseConfig.library``, the ``FREEWALK_ISENSE_LIB`` environment variable,
``ctypes.util.find_library("isense")``, plain ``libisense.so``.  Without it, opening raises one
DependencyError that says what to install.

API and layout follow InterSense's ``isense.h`` (copy in robotology/yarp; shared/reference/
protocols.md 4.2): ``ISD_OpenTracker(hParent, commPort, infoScreen, verbose)`` returns a handle
(<= 0 on failure); ``ISD_GetStationConfig`` / ``ISD_SetStationConfig`` select quaternion output
(``AngleFormat = ISD_QUATERNION``) and time stamps; ``ISD_GetTrackingData`` (newer SDKs; older
ones call it ``ISD_GetData``, used as a fallback) fills one ISD_STATION_STATE_TYPE per station:
status bytes, ``Orientation[4]`` (quaternion W, X, Y, Z), ``Position[3]``, ``TimeStamp`` (s),
buttons, analog channels, ``StillTime``.  Assumption, stated plainly: the header's DWORD / LONG /
Bool are 32-bit on Linux (as in its ``types.h``), 8 stations; this has been checked against a
stand-in library compiled from the same declarations (tests/sensors/isense_stub.c), not against
a real InertiaCube.

Frames: InterSense reports the sensor's orientation in its NED-like world (x north/boresight,
z down) with an FRD body; it enters freewalk as q_enu_flu (geometry.frames).  The tracker gives
orientation only: accel and gyro are NaN ("not measured") in the ImuSample.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from freewalk.core.messages import ImuSample
from freewalk.errors import DependencyError, DeviceError
from freewalk.geometry.frames import q_enu_flu_from_ned_frd

ISD_MAX_STATIONS = 8
ISD_MAX_BUTTONS = 8
ISD_MAX_CHANNELS = 10
ISD_MAX_AUX_INPUTS = 4
ISD_EULER, ISD_QUATERNION = 1, 2
_u8, _i16, _i32, _u32, _f32 = (
    ctypes.c_ubyte,
    ctypes.c_short,
    ctypes.c_int,
    ctypes.c_uint,
    ctypes.c_float,
)


class StationState(ctypes.Structure):
    """ISD_STATION_STATE_TYPE."""

    _fields_ = [
        ("TrackingStatus", _u8),
        ("NewData", _u8),
        ("CommIntegrity", _u8),
        ("bReserved3", _u8),
        ("Orientation", _f32 * 4),
        ("Position", _f32 * 3),
        ("TimeStamp", _f32),
        ("ButtonState", _i32 * ISD_MAX_BUTTONS),
        ("AnalogData", _i16 * ISD_MAX_CHANNELS),
        ("AuxInputs", _u8 * ISD_MAX_AUX_INPUTS),
        ("lReserved", _i32 * 3),
        ("dwReserved", _u32 * 4),
        ("StillTime", _f32),
        ("fReserved", _f32 * 3),
    ]


class TrackingData(ctypes.Structure):
    """ISD_TRACKER_DATA_TYPE / ISD_TRACKING_DATA_TYPE."""

    _fields_ = [("Station", StationState * ISD_MAX_STATIONS)]


class StationInfo(ctypes.Structure):
    """ISD_STATION_INFO_TYPE."""

    _fields_ = [
        ("ID", _u32),
        ("State", _i32),
        ("Compass", _i32),
        ("InertiaCube", _i32),
        ("Enhancement", _u32),
        ("Sensitivity", _u32),
        ("Prediction", _u32),
        ("AngleFormat", _u32),
        ("TimeStamped", _i32),
        ("GetInputs", _i32),
        ("GetEncoderData", _i32),
        ("bReserved1", _i32),
        ("CoordFrame", _u32),
        ("AccelSensitivity", _u32),
        ("dwReserved3", _u32),
        ("dwReserved4", _u32),
        ("TipOffset", _f32 * 3),
        ("fReserved4", _f32),
        ("GetCameraData", _i32),
        ("GetAuxInputs", _i32),
        ("bReserved3", _i32),
        ("bReserved4", _i32),
    ]


INSTALL_HINT = (
    "install the InterSense SDK and put libisense.so on LD_LIBRARY_PATH, or set "
    "FREEWALK_ISENSE_LIB=/path/to/libisense.so"
)


@dataclass(frozen=True)
class IsenseConfig:
    """Tracker settings: comm port 0 = auto-detect; station 1; ~180 Hz polling (IC2+)."""

    library: str | None = None
    comm_port: int = 0
    station: int = 1
    prediction_ms: int = 0  # the IC2 supports up to 50 ms
    poll_hz: float = 180.0
    frame_id: str = "head_imu"


def load_library(path: str | None = None) -> ctypes.CDLL:
    """The isense library, or DependencyError saying what to install."""
    tried = [
        p
        for p in (
            path,
            os.environ.get("FREEWALK_ISENSE_LIB"),
            ctypes.util.find_library("isense"),
            "libisense.so",
        )
        if p
    ]
    for candidate in tried:
        try:
            return ctypes.CDLL(candidate)
        except OSError:
            continue
    raise DependencyError(
        f"the InterSense isense library was not found (tried {', '.join(tried)}): {INSTALL_HINT}"
    )


def _bind(lib: ctypes.CDLL) -> dict[str, Any]:
    def fn(*names: str) -> Any:
        for name in names:
            if hasattr(lib, name):
                return getattr(lib, name)
        raise DeviceError(
            f"{lib._name}: is not InterSense's isense library (no {names[0]}); " + INSTALL_HINT
        )

    f = {
        "open": fn("ISD_OpenTracker"),
        "close": fn("ISD_CloseTracker"),
        "data": fn("ISD_GetTrackingData", "ISD_GetData"),
        "get_station": fn("ISD_GetStationConfig"),
        "set_station": fn("ISD_SetStationConfig"),
    }
    f["open"].argtypes = [ctypes.c_void_p, _u32, _i32, _i32]
    f["open"].restype = _i32
    f["close"].argtypes = [_i32]
    f["close"].restype = _i32
    f["data"].argtypes = [_i32, ctypes.POINTER(TrackingData)]
    f["data"].restype = _i32
    for k in ("get_station", "set_station"):
        f[k].argtypes = [_i32, ctypes.POINTER(StationInfo), ctypes.c_ushort, _i32]
        f[k].restype = _i32
    return f


class IsenseTracker:
    """One InterSense station as ImuSamples carrying the orientation quaternion (ENU/FLU)."""

    def __init__(self, config: IsenseConfig | None = None) -> None:
        self.config = config or IsenseConfig()
        self._f: dict[str, Any] | None = None
        self.handle = 0
        self._data = TrackingData()
        self._offset_s: float | None = None
        self.samples_read = 0

    def open(self) -> None:
        c = self.config
        self._f = _bind(load_library(c.library))
        handle = int(self._f["open"](None, c.comm_port, 0, 0))
        if handle <= 0:
            where = "any port" if c.comm_port == 0 else f"port {c.comm_port}"
            raise DeviceError(
                f"no InterSense tracker answered on {where} (ISD_OpenTracker "
                f"returned {handle}): is it plugged in and powered?"
            )
        self.handle = handle
        info = StationInfo()
        if self._f["get_station"](handle, ctypes.byref(info), c.station, 0):
            info.AngleFormat, info.TimeStamped = ISD_QUATERNION, 1
            info.Prediction = c.prediction_ms
            if not self._f["set_station"](handle, ctypes.byref(info), c.station, 0):
                raise DeviceError(
                    f"InterSense station {c.station}: cannot select quaternion "
                    "output (ISD_SetStationConfig failed)"
                )

    def read(self) -> ImuSample | None:
        """The station's latest orientation, or None when it has no new data."""
        if self._f is None or self.handle <= 0:
            raise DeviceError("InterSense tracker is not open")
        if not self._f["data"](self.handle, ctypes.byref(self._data)):
            raise DeviceError(
                "InterSense tracker stopped answering (ISD_GetTrackingData failed: unplugged?)"
            )
        st = self._data.Station[self.config.station - 1]
        if not st.NewData:
            return None
        q = np.array(st.Orientation[:4], dtype=float)
        norm = float(np.linalg.norm(q))
        if not np.isfinite(norm) or norm < 0.5:
            return None  # not tracking yet
        now = time.time()
        if self._offset_s is None:
            self._offset_s = now - float(st.TimeStamp)
        self.samples_read += 1
        nan3 = np.full(3, np.nan)
        return ImuSample(
            t_s=self._offset_s + float(st.TimeStamp),
            accel_m_s2=nan3,
            gyro_rad_s=nan3.copy(),
            quaternion=q_enu_flu_from_ned_frd(q / norm),
            frame_id=self.config.frame_id,
        )

    def samples(self, duration_s: float | None = None) -> Iterator[ImuSample]:
        """Poll at poll_hz until duration_s (or forever)."""
        end = None if duration_s is None else time.monotonic() + duration_s
        period = 1.0 / self.config.poll_hz
        while end is None or time.monotonic() < end:
            s = self.read()
            if s is not None:
                yield s
            time.sleep(period)

    def close(self) -> None:
        if self._f is not None and self.handle > 0:
            self._f["close"](self.handle)
        self.handle = 0

    def __enter__(self) -> IsenseTracker:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
