"""The Hokuyo UTM-30LX over USB/serial (SCIP 2.0), yielding LaserScan in the ``laser`` frame.

Session (urg_library's order; shared/reference/protocols.md 4.1):

1. handshake: ``QT`` (stop a stream left running), ``SCIP2.0``; the baud rates in the config
   are tried in turn (USB ACM models ignore the rate, RS-232 URGs need the right one);
2. ``VV`` (vendor, product, firmware, serial), ``PP`` (DMIN, DMAX, ARES, AMIN, AMAX, AFRT,
   SCAN: the geometry), ``II`` (state);
3. time sync: ``TM0``, n x ``TM1`` (the 24-bit ms clock), ``TM2``; the host-minus-device
   offset is taken from the round trip with the smallest delay;
4. ``BM`` (laser on) and ``MD`` (continuous 3-char ranges); each scan's 64-char lines are
   checked against their checksums, concatenated and decoded;
5. ``QT`` to stop.

Scans are stamped on the host clock with the device's jitter-free clock:
``t_s = offset + (ts_ms + wraps * 2**24) / 1000`` (the counter wraps every 4.66 h).  A scan
with a checksum error, a short payload, a bad status or garbage in front is dropped and
counted in :attr:`HokuyoDriver.stats`; an unplug (the port fails) is retried with a fresh
session until ``reconnect_timeout_s``.  Angles come from PP: step i is at
(i - AFRT) * 2 pi / ARES counter-clockwise, so the UTM-30LX's steps 0..1080 span -135..+135
degrees (REP 103, x forward, z up).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from freewalk.core.messages import LaserScan
from freewalk.errors import DeviceError, ProtocolError
from freewalk.logsetup import get_logger
from freewalk.sensors import scip
from freewalk.sensors.serial_link import LinkStats, SerialLink
from freewalk.sensors.streaming import ReconnectingStream

log = get_logger(__name__)


@dataclass(frozen=True)
class HokuyoConfig:
    """Driver settings; defaults: the whole UTM-30LX field of view, every scan."""

    port: str
    baudrates: tuple[int, ...] = (115200, 19200, 38400, 57600, 250000, 500000, 750000)
    reply_timeout_s: float = 0.5
    start_step: int = 0
    end_step: int = 1080
    cluster: int = 1
    interval: int = 0
    time_sync_samples: int = 5
    reconnect: bool = True
    reconnect_timeout_s: float = 5.0
    frame_id: str = "laser"
    min_period_s: float = 0.005  # blocking reads wake at most every 5 ms (CPU: see benchmark)


@dataclass
class HokuyoInfo:
    """What the handshake learned."""

    port: str
    baudrate: int
    version: dict[str, str] = field(default_factory=dict)
    params: dict[str, str] = field(default_factory=dict)
    state: dict[str, str] = field(default_factory=dict)
    geometry: scip.ScanGeometry = field(default_factory=scip.ScanGeometry)
    clock_offset_s: float = 0.0


class HokuyoDriver(ReconnectingStream[LaserScan]):
    """A SCIP 2.0 scanner: ``open()``, then ``scans()`` (blocking) or ``poll()`` (select loops)."""

    device_name = "scanner"

    def __init__(self, config: HokuyoConfig) -> None:
        self.config = config
        self.link = SerialLink(config.port, config.baudrates[0])
        self.stats = LinkStats()
        self.info: HokuyoInfo | None = None
        self._buf = bytearray()
        self._unwrap = scip.TimestampUnwrapper()
        self._n_steps = (config.end_step - config.start_step) // config.cluster + 1

    # ------------------------------------------------------------------ session
    def open(self) -> HokuyoInfo:
        """Handshake, identify, sync the clock, switch the laser on and start MD."""
        self.link.open()
        try:
            baud = self._handshake()
            info = HokuyoInfo(port=self.config.port, baudrate=baud)
            info.version = scip.parse_params(self._command(b"VV").lines)
            info.params = scip.parse_params(self._command(b"PP").lines)
            info.geometry = scip.ScanGeometry.from_pp(info.params)
            self._check_steps(info.geometry)
            info.state = scip.parse_params(self._command(b"II").lines)
            info.clock_offset_s = self._time_sync()
            self._command(b"BM", ok=(b"00", b"02"))  # 02: laser already on
            self._start_md()
        except ProtocolError as exc:
            self.link.close()
            raise DeviceError(
                f"{self.config.port}: the scanner's replies are corrupt: {exc}"
            ) from exc
        except DeviceError:
            self.link.close()
            raise
        self.info = info
        self._unwrap = scip.TimestampUnwrapper()
        log.info("%s: %s at %d baud", self.config.port, info.version.get("PROD", "?"), baud)
        return info

    def _check_steps(self, g: scip.ScanGeometry) -> None:
        c = self.config
        if not (g.amin <= c.start_step <= c.end_step <= g.amax and c.cluster >= 1):
            raise DeviceError(
                f"{c.port}: steps {c.start_step}..{c.end_step} (cluster {c.cluster}) are not "
                f"within the scanner's AMIN {g.amin}..AMAX {g.amax}"
            )

    def _handshake(self) -> int:
        heard = bytearray()
        for baud in self.config.baudrates:
            self.link.set_baudrate(baud)
            self.link.write(b"QT\n")
            heard += self.link.read_for(0.05)
            self.link.reset_input()
            try:
                self._command(b"SCIP2.0", ok=(b"00", b"0E"), timeout_s=0.3)
                return baud
            except ProtocolError as exc:
                heard += str(exc).encode()
        what = (
            "nothing answered"
            if not heard
            else f"something answered that does not speak SCIP 2.0 ({bytes(heard[:24])!r}...)"
        )
        raise DeviceError(
            f"{self.config.port}: not a Hokuyo SCIP 2.0 scanner: {what} at "
            f"{', '.join(map(str, self.config.baudrates))} baud (wrong port, "
            "wrong device or wrong baud rate?)"
        )

    def _command(
        self, cmd: bytes, ok: tuple[bytes, ...] = (b"00",), timeout_s: float | None = None
    ) -> scip.Reply:
        """Send one command and wait for its reply block (others are skipped)."""
        self.link.write(cmd + b"\n")
        end = time.monotonic() + (timeout_s or self.config.reply_timeout_s)
        buf = bytearray()
        while time.monotonic() < end:
            buf += self.link.read(0.02)
            while (i := buf.find(b"\n\n")) >= 0:
                block, buf = bytes(buf[:i]), buf[i + 2 :]
                if block.split(b"\n", 1)[0] != cmd:
                    continue  # a scan or a stale reply
                reply = scip.parse_block(block)
                if reply.status not in ok:
                    raise ProtocolError(
                        f"{cmd.decode()} refused with status "
                        f"{reply.status.decode(errors='replace')}"
                    )
                return reply
        raise ProtocolError(
            f"no reply to {cmd.decode()} within the timeout; heard {bytes(buf[:32])!r}"
        )

    def _time_sync(self) -> float:
        """Host-minus-device clock offset (s) from the fastest TM1 round trip."""
        self._command(b"TM0", ok=(b"00", b"02"))
        best = (np.inf, 0.0)
        for _ in range(self.config.time_sync_samples):
            t0 = time.time()
            reply = self._command(b"TM1")
            t1 = time.time()
            ts_ms = scip.decode(scip.data_payload(reply.lines[:1]))
            if t1 - t0 < best[0]:
                best = (t1 - t0, (t0 + t1) / 2.0 - ts_ms / 1000.0)
        self._command(b"TM2", ok=(b"00", b"03"))
        return best[1]

    def _start_md(self) -> None:
        c = self.config
        cmd = scip.md_command(c.start_step, c.end_step, c.cluster, c.interval, 0)
        self._command(cmd[:-1])
        self._buf.clear()

    def stop(self) -> None:
        """``QT``: laser off, stream stopped (best effort: the device may be gone)."""
        if self.link.is_open:
            try:
                self.link.write(b"QT\n")
            except DeviceError:
                pass

    # ------------------------------------------------------------------ streaming
    def poll(self, timeout_s: float = 0.0) -> list[LaserScan]:
        """The scans completed by whatever arrives within timeout_s (DeviceError on unplug)."""
        buf = self._buf
        buf += self.link.read(timeout_s)
        out: list[LaserScan] = []
        pos = 0
        while (i := buf.find(b"\n\n", pos)) >= 0:  # one pass, one delete: linear
            scan = self._parse_scan(bytes(buf[pos:i]))
            pos = i + 2
            if scan is not None:
                out.append(scan)
        del buf[:pos]
        return out

    def _parse_scan(self, block: bytes) -> LaserScan | None:
        lines = block.split(b"\n")
        if not lines[0].startswith(b"MD"):  # garbage in front: resynchronise on the echo
            j = lines[0].find(b"MD")
            self.stats.garbage_bytes += len(block) if j < 0 else j
            if j < 0:
                return None
            lines[0] = lines[0][j:]
        if len(lines) < 3 or not scip.line_ok(lines[1]) or lines[1][:2] != b"99":
            if len(lines) >= 2 and lines[1][:2] == b"00":
                return None  # the MD acknowledgement
            self.stats.status_errors += 1
            return None
        try:
            ts_ms = scip.decode(scip.data_payload(lines[2:3])[:4])
            payload = scip.data_payload(lines[3:])
        except ProtocolError:
            self.stats.checksum_errors += 1
            return None
        if len(payload) != 3 * self._n_steps:
            self.stats.truncated += 1
            return None
        return self._to_scan(ts_ms, scip.decode_array(payload, 3))

    def _to_scan(self, ts_ms: int, codes: np.ndarray) -> LaserScan:
        assert self.info is not None
        g, c = self.info.geometry, self.config
        self.stats.packets += 1
        t_s = self.info.clock_offset_s + self._unwrap(ts_ms) / 1000.0
        first = c.start_step + (c.cluster - 1) / 2.0  # a cluster's angle is its centre
        return LaserScan(
            t_s=t_s,
            angle_min_rad=g.step_angle_rad(first),
            angle_increment_rad=g.step_angle_rad(c.cluster) - g.step_angle_rad(0),
            ranges_m=g.ranges_m(codes),
            range_min_m=g.spec_min_mm / 1000.0,
            range_max_m=g.spec_max_mm / 1000.0,
            time_increment_s=g.time_increment_s * c.cluster,
            scan_time_s=g.scan_time_s,
            frame_id=c.frame_id,
        )

    def scans(self, duration_s: float | None = None) -> Iterator[LaserScan]:
        """Scans until duration_s (or forever); reconnects after an unplug when configured."""
        return self._reconnecting_stream(duration_s)
