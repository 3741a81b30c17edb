"""A Hokuyo UTM-30LX that speaks SCIP 2.0 on a pty, its scans cast in a simulated room.

It answers SCIP2.0, VV, PP, II, BM, QT, TM0/1/2, RS, GD and MD (continuous streaming, one scan
every 60 / SCAN s) with the UTM-30LX's PP values.  The scanner walks a circle of radius
``walk_radius_m`` around the room's centre at ``walk_speed_m_s`` (the ranges come from
:class:`freewalk.sim.laser.SimulatedLaser`).  Its 24-bit millisecond clock starts at
``clock_start_ms`` (set it near 2**24 to exercise the wrap).  Faults (checksum, truncate,
garbage) corrupt whole scans, as a noisy cable would.  A beam with no return is sent as the
device sends it, an error code below DMIN that the driver decodes as NaN
(``no_return="error-code"``, the default), or as DMAX (+inf, ``"dmax"``).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from freewalk.errors import ConfigError
from freewalk.logs.rooms import load_room
from freewalk.sensors import scip
from freewalk.sensors.emulators.pty_device import Faults, PtyDevice
from freewalk.sim.laser import LaserConfig, SimulatedLaser

PP = {
    "MODL": "UTM-30LX",
    "DMIN": "23",
    "DMAX": "60000",
    "ARES": "1440",
    "AMIN": "0",
    "AMAX": "1080",
    "AFRT": "540",
    "SCAN": "2400",
}
VV = {
    "VEND": "Hokuyo Automatic Co.,Ltd.",
    "PROD": "SOKUIKI Sensor TOP-URG UTM-30LX",
    "FIRM": "1.20.00(freewalk emulator)",
    "PROT": "SCIP 2.0",
    "SERI": "H0000000",
}


def _param_lines(params: dict[str, str]) -> bytes:
    out = b""
    for k, v in params.items():
        body = f"{k}:{v}".encode()
        out += body + b";" + bytes([scip.checksum(body)]) + b"\n"
    return out


def _status(code: bytes) -> bytes:
    return scip.with_checksum(code) + b"\n"


NO_RETURN = ("error-code", "dmax")
NO_ECHO_CODE = 1  # an error code below DMIN: no object in range


class HokuyoEmulator(PtyDevice):
    """The device side of SCIP 2.0 over a pty."""

    def __init__(
        self,
        room: str = "hive",
        baudrate: int = 115200,
        link: str | Path | None = None,
        faults: Faults | None = None,
        seed: int = 0,
        clock_start_ms: int = 0,
        walk_radius_m: float = 1.5,
        walk_speed_m_s: float = 1.0,
        rate_hz: float = 40.0,
        no_return: str = "error-code",
    ) -> None:
        if no_return not in NO_RETURN:
            raise ConfigError(f"no_return must be one of {NO_RETURN}, got {no_return!r}")
        self.no_return = no_return
        self.geometry = scip.ScanGeometry(scan_rpm=round(rate_hz * 60.0))
        self.pp = {**PP, "SCAN": str(self.geometry.scan_rpm)}
        self.plan = load_room(room)
        self.laser = SimulatedLaser(self.plan, LaserConfig(scan_period_s=1.0 / rate_hz), seed=seed)
        self.clock_start_ms = clock_start_ms
        self.walk_radius_m = walk_radius_m
        self.walk_speed_m_s = walk_speed_m_s
        self._t0 = time.monotonic()
        self._inbuf = bytearray()
        self._md: bytes | None = None  # the running MD command (without LF)
        self._md_steps = (0, 1080, 1)
        self._next_scan = 0.0
        self.laser_on = False
        self.time_mode = False
        self.scans_sent = 0
        super().__init__(baudrate=baudrate, link=link, faults=faults)

    # ------------------------------------------------------------------ clock and world
    def device_ms(self, now: float | None = None) -> int:
        t = (time.monotonic() if now is None else now) - self._t0
        return (self.clock_start_ms + int(t * 1000.0)) % scip.TIMESTAMP_WRAP

    def pose(self, now: float) -> np.ndarray:
        """T_map_laser on the circle walk (heading along the path)."""
        cx, cy = (float(v) for v in self.plan.center)
        w = self.walk_speed_m_s / self.walk_radius_m
        a = w * (now - self._t0)
        return np.array(
            [
                cx + self.walk_radius_m * math.cos(a),
                cy + self.walk_radius_m * math.sin(a),
                a + math.pi / 2,
            ]
        )

    def on_unplug(self) -> None:
        self._md = None
        self.laser_on = False
        self._inbuf.clear()

    # ------------------------------------------------------------------ commands
    def on_bytes(self, data: bytes) -> None:
        self._inbuf += data
        while (i := self._inbuf.find(b"\n")) >= 0:
            line = bytes(self._inbuf[:i]).rstrip(b"\r")
            del self._inbuf[: i + 1]
            if line:
                self._command(line)

    def _command(self, line: bytes) -> None:
        cmd = line.split(b";", 1)[0]
        echo = line + b"\n"
        if cmd == b"SCIP2.0" or cmd in (b"RS", b"RT"):
            self.send(echo + _status(b"00") + b"\n")
        elif cmd == b"VV":
            self.send(echo + _status(b"00") + _param_lines(VV) + b"\n")
        elif cmd == b"PP":
            self.send(echo + _status(b"00") + _param_lines(self.pp) + b"\n")
        elif cmd == b"II":
            state = {
                "MODL": "UTM-30LX",
                "LASR": "ON" if self.laser_on else "OFF",
                "SCSP": "Initial(2400[rpm])",
                "MESM": "Measuring by Normal Mode",
                "SBPS": "USB only",
                "TIME": scip.encode(self.device_ms(), 4).decode(),
                "STAT": "Sensor works well.",
            }
            self.send(echo + _status(b"00") + _param_lines(state) + b"\n")
        elif cmd == b"BM":
            self.send(echo + _status(b"02" if self.laser_on else b"00") + b"\n")
            self.laser_on = True
        elif cmd == b"QT":
            self._md, self.laser_on = None, False
            self.send(echo + _status(b"00") + b"\n")
        elif cmd in (b"TM0", b"TM2"):
            self.time_mode = cmd == b"TM0"
            self.send(echo + _status(b"00") + b"\n")
        elif cmd == b"TM1":
            ts = scip.with_checksum(scip.encode(self.device_ms(), 4))
            self.send(echo + _status(b"00") + ts + b"\n\n")
        elif cmd.startswith((b"MD", b"GD")) and len(cmd) == (15 if cmd[:2] == b"MD" else 12):
            self._range_command(cmd, echo)
        else:
            self.send(echo + _status(b"0E") + b"\n")

    def _range_command(self, cmd: bytes, echo: bytes) -> None:
        try:
            start, end, cluster = int(cmd[2:6]), int(cmd[6:10]), max(1, int(cmd[10:12]))
        except ValueError:
            self.send(echo + _status(b"02") + b"\n")
            return
        if not 0 <= start <= end <= self.geometry.amax:
            self.send(echo + _status(b"04") + b"\n")
            return
        self._md_steps = (start, end, cluster)
        if cmd[:2] == b"GD":
            self.send(echo + _status(b"00") + self._scan_body(time.monotonic()) + b"\n")
            return
        self.laser_on = True
        self._md = cmd
        self.send(echo + _status(b"00") + b"\n")
        self._next_scan = time.monotonic() + self.geometry.scan_time_s

    # ------------------------------------------------------------------ streaming
    def _scan_body(self, now: float) -> bytes:
        """The timestamp line and the data lines of one scan."""
        start, end, cluster = self._md_steps
        r = self.laser.scan(0.0, self.pose(now)).ranges_m[start : end + 1]
        if cluster > 1:
            n = len(r) // cluster * cluster
            r = np.min(r[:n].reshape(-1, cluster), axis=1)
        ts = scip.with_checksum(scip.encode(self.device_ms(now), 4)) + b"\n"
        codes = self.geometry.codes(r)
        if self.no_return == "error-code":
            # as the UTM-30LX does: a beam with no echo reports an error code (below DMIN),
            # which the driver decodes as NaN
            codes = np.where(np.isposinf(r), NO_ECHO_CODE, codes)
        return ts + scip.encode_array(codes, 3)

    def tick(self, now: float) -> None:
        if self._md is None or now < self._next_scan:
            return
        self._next_scan = max(self._next_scan + self.geometry.scan_time_s, now - 0.1)
        body = self._scan_body(now)
        packet = self._md + b"\n" + _status(b"99") + body
        fault = self.next_fault()
        if fault == "checksum":  # one flipped char in the middle of the data
            k = len(packet) // 2 + (packet[len(packet) // 2] == 0x0A)
            packet = packet[:k] + bytes([packet[k] ^ 0x01]) + packet[k + 1 :]
        elif fault == "truncate":  # the last data lines lost (cut at a line end)
            packet = packet[: packet.rfind(b"\n", 0, len(packet) - 140) + 1]
        elif fault == "garbage":
            packet = self.garbage() + packet
        self.send(packet + b"\n")
        self.scans_sent += 1
