"""The MicroStrain 3DM-GX3-25 over RS-232/USB (single-byte protocol), yielding ImuSample (FLU, SI).

Session (shared/reference/protocols.md 4.1):

1. stop a stream left running (0xFA 75 B4), flush;
2. identify: 0xEA device ID (model name); the configured baud rates are tried in turn, and a
   port where nothing valid answers is "not a 3DM-GX3" (wrong device or wrong baud rate);
3. 0xDB sampling settings: decimation = 1000 / rate_hz, orientation computed for 0xCC;
4. optional 0xCD gyro bias capture (the sensor must be still for ``gyro_bias_ms``);
5. 0xC4 C1 29 <0xCB | 0xCC>: continuous mode; packets are framed by
   :class:`~freewalk.sensors.microstrain_protocol.PacketStream` (checksum, truncation and
   garbage are dropped, counted, and the stream resynchronises);
6. 0xFA to stop.

Time: the 62,500 ticks/s timer is unwrapped (32-bit) and mapped onto the host clock by the
offset measured at the first packet: ``t_s = offset + ticks / 62500``, so samples keep the
device's jitter-free spacing.  An unplug is retried until ``reconnect_timeout_s``.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass

from freewalk.core.messages import ImuSample
from freewalk.errors import ConfigError, DeviceError, ProtocolError
from freewalk.geometry.quaternion import q_from_matrix
from freewalk.logsetup import get_logger
from freewalk.sensors import microstrain_protocol as mp
from freewalk.sensors.serial_link import LinkStats, SerialLink
from freewalk.sensors.streaming import ReconnectingStream

log = get_logger(__name__)


@dataclass(frozen=True)
class MicrostrainConfig:
    """Driver settings; defaults: 1 kHz accel + rate + mag (the GX3-25's maximum rate)."""

    port: str
    rate_hz: float = 1000.0  # = 1000 / decimation
    orientation: bool = False  # True: 0xCC packets with the orientation matrix
    baudrates: tuple[int, ...] = (115200, 921600, 460800, 230400, 57600, 38400, 19200, 9600)
    gyro_bias_ms: int = 0  # 0: skip the 0xCD capture
    reply_timeout_s: float = 0.3
    reconnect: bool = True
    reconnect_timeout_s: float = 5.0
    frame_id: str = "foot_imu"
    min_period_s: float = 0.005  # blocking reads wake at most every 5 ms (CPU: see benchmark)

    @property
    def decimation(self) -> int:
        d = round(1000.0 / self.rate_hz)
        if not 1 <= d <= 65535 or abs(1000.0 / d - self.rate_hz) > 1e-6 * self.rate_hz:
            raise ConfigError(f"rate {self.rate_hz:g} Hz is not 1000 / an integer decimation")
        return d


@dataclass
class MicrostrainInfo:
    port: str
    baudrate: int
    model: str
    sampling: mp.SamplingSettings
    gyro_bias_rad_s: list[float] | None = None


class MicrostrainDriver(ReconnectingStream[ImuSample]):
    """A 3DM-GX3-25: ``open()``, then ``samples()`` (blocking) or ``poll()`` (select loops)."""

    device_name = "IMU"

    def __init__(self, config: MicrostrainConfig) -> None:
        self.config = config
        _ = config.decimation  # validate early
        self.link = SerialLink(config.port, config.baudrates[0])
        self.stats = LinkStats()
        self.info: MicrostrainInfo | None = None
        self.data_cmd = mp.ACCEL_RATE_MAG_ORIENT if config.orientation else mp.ACCEL_RATE_MAG
        self._stream = mp.PacketStream(self.data_cmd, self.stats)
        self._unwrap = mp.TimerUnwrapper()
        self._offset_s: float | None = None

    # ------------------------------------------------------------------ session
    def open(self) -> MicrostrainInfo:
        self.link.open()
        try:
            baud, model = self._identify()
            c = self.config
            sampling = mp.parse_sampling(
                self._request(mp.cmd_sampling(c.decimation, orientation=c.orientation), mp.SAMPLING)
            )
            bias = None
            if c.gyro_bias_ms:
                bias = mp.parse_gyro_bias(
                    self._request(
                        mp.cmd_gyro_bias(c.gyro_bias_ms),
                        mp.GYRO_BIAS,
                        timeout_s=c.gyro_bias_ms / 1000.0 + 1.0,
                    )
                ).tolist()
            self._request(mp.cmd_continuous(self.data_cmd), mp.CONTINUOUS)
        except ProtocolError as exc:
            self.link.close()
            raise DeviceError(f"{self.config.port}: the IMU's replies are corrupt: {exc}") from exc
        except DeviceError:
            self.link.close()
            raise
        self.info = MicrostrainInfo(self.config.port, baud, model, sampling, bias)
        self._stream = mp.PacketStream(self.data_cmd, self.stats)
        self._unwrap, self._offset_s = mp.TimerUnwrapper(), None
        log.info("%s: %s at %d baud, %g Hz", self.config.port, model, baud, sampling.rate_hz)
        return self.info

    def _identify(self) -> tuple[int, str]:
        heard = 0
        for baud in self.config.baudrates:
            self.link.set_baudrate(baud)
            self.link.write(mp.cmd_stop())
            heard += len(self.link.read_for(0.03))
            self.link.reset_input()
            try:
                return baud, mp.parse_device_id(self._request(mp.cmd_device_id(2), mp.DEVICE_ID))
            except ProtocolError:
                heard += 1
        what = "nothing answered" if not heard else "something answered, not in its protocol"
        raise DeviceError(
            f"{self.config.port}: not a MicroStrain 3DM-GX3 IMU: {what} at "
            f"{', '.join(map(str, self.config.baudrates))} baud (wrong port, "
            "wrong device or wrong baud rate?)"
        )

    def _request(self, cmd: bytes, reply_cmd: int, timeout_s: float | None = None) -> bytes:
        """Send a command; return the first valid reply of the expected length."""
        self.link.write(cmd)
        size = mp.REPLY_LEN[reply_cmd]
        end = time.monotonic() + (timeout_s or self.config.reply_timeout_s)
        buf = bytearray()
        while time.monotonic() < end:
            buf += self.link.read(0.02)
            i = buf.find(bytes([reply_cmd]))
            while 0 <= i <= len(buf) - size:
                if mp.valid(bytes(buf[i : i + size])):
                    return bytes(buf[i : i + size])
                i = buf.find(bytes([reply_cmd]), i + 1)
        raise ProtocolError(
            f"no valid 0x{reply_cmd:02X} reply within the timeout ({len(buf)} bytes heard)"
        )

    def stop(self) -> None:
        if self.link.is_open:
            try:
                self.link.write(mp.cmd_stop())
            except DeviceError:
                pass

    # ------------------------------------------------------------------ streaming
    def poll(self, timeout_s: float = 0.0) -> list[ImuSample]:
        """The samples completed by whatever arrives within timeout_s (DeviceError on unplug)."""
        data = self.link.read(timeout_s)
        if not data:
            return []
        rows = self._stream.feed_rows(data)
        if not len(rows):
            return []
        b = mp.decode_batch(rows)
        if self._offset_s is None:
            self._offset_s = time.time() - self._unwrap(int(b.timer_ticks[0])) / mp.TICKS_PER_S
        t = [self._offset_s + self._unwrap(int(x)) / mp.TICKS_PER_S for x in b.timer_ticks]
        q = [None] * len(b) if b.R_enu_flu is None else [q_from_matrix(R) for R in b.R_enu_flu]
        fid = self.config.frame_id
        self.stats.packets += len(b)
        return [
            ImuSample(t[i], b.accel_m_s2[i], b.gyro_rad_s[i], b.mag_t[i], q[i], fid)
            for i in range(len(b))
        ]

    def samples(self, duration_s: float | None = None) -> Iterator[ImuSample]:
        """Samples until duration_s (or forever); reconnects after an unplug when configured."""
        return self._reconnecting_stream(duration_s)
