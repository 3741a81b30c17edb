"""A MicroStrain 3DM-GX3-25 on a pty, strapped to the foot of a synthetic walker.

It answers 0xEA (device ID), 0xE9 (firmware), 0xDB (sampling settings), 0xCD (gyro bias),
0xC4 (continuous 0xCB / 0xCC), 0xFA (stop) and single 0xCB / 0xCC polls, with 43- / 79-byte
packets at 1000 / decimation Hz, big-endian, 16-bit sums, a 62,500 ticks/s timer starting at
``timer_start_ticks`` (set it near 2**32 to exercise the wrap).

The walk (our own, simple and smooth): the walker heads along a circle of radius
``turn_radius_m`` at ``step_length_m`` per ``stride_s``; each stride is a stance (foot flat
and still) and a swing of ``swing_fraction`` of the stride, in which the foot advances one
stride length along x(tau) = L (tau - sin(2 pi tau) / (2 pi)) and pitches by
theta(tau) = +A sin(2 pi tau) (FLU pitch, nose down first: toe off, then heel strike; an
earlier version had the sign the other way, which the live chain read as backward steps).
Truth is built in ENU/FLU and converted to the device's NED/FRD once; the accelerometer
reports specific force R^T (a + g e_z), the magnetometer a fixed earth field (0, 20, -44) uT
(ENU) in the body.

``walker="sim"`` feeds the 0xCB stream from the project's closed-loop walker instead
(:class:`freewalk.sim.gait.WalkingPerson`, walking 1.2 m/s on a 10 m circle, with its
3DM-GX3-25 noise and bias model); the 0xCC stream (which needs the device's orientation
matrix) always comes from the walk above.
"""

from __future__ import annotations

import math
import struct
import time
from pathlib import Path
from typing import Any

import numpy as np

from freewalk.errors import ConfigError
from freewalk.geometry.frames import R_enu_flu_from_ned_frd, frd_to_flu
from freewalk.sensors import microstrain_protocol as mp
from freewalk.sensors.emulators.pty_device import Faults, PtyDevice

EARTH_FIELD_ENU_T = np.array([0.0, 20e-6, -44e-6])


class FootWalk:
    """Sampled truth of the synthetic walk: specific force, rates, field, R_enu_flu."""

    def __init__(
        self,
        stride_s: float = 1.1,
        swing_fraction: float = 0.4,
        step_length_m: float = 1.4,
        pitch_amplitude_rad: float = 0.6,
        turn_radius_m: float = 10.0,
    ) -> None:
        self.stride_s, self.swing = stride_s, swing_fraction
        self.L, self.A = step_length_m, pitch_amplitude_rad
        self.yaw_rate = (step_length_m / stride_s) / turn_radius_m  # rad/s, counter-clockwise

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """(f_flu m/s^2, w_flu rad/s, m_flu T, R_enu_flu) at times t (N,)."""
        n = t.shape[0]
        Ts = self.swing * self.stride_s
        phase = np.mod(t, self.stride_s) - (self.stride_s - Ts)  # swing at the stride's end
        tau = np.clip(phase / Ts, 0.0, 1.0)
        in_swing = (phase > 0).astype(float)
        k = 2 * math.pi
        # pitch > 0 is nose (toe) down in FLU: the toe goes down first (toe off), then up
        # (heel strike) -- the sign the foot mechanism reads a forward step by (Fig. 60)
        theta = self.A * np.sin(k * tau) * in_swing
        theta_dot = self.A * k / Ts * np.cos(k * tau) * in_swing
        acc_fwd = self.L * k / Ts**2 * np.sin(k * tau) * in_swing
        psi = self.yaw_rate * t
        cy, sy, cp, sp = np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta)
        # R_enu_flu = Rz(psi) Ry(theta)
        R = np.zeros((n, 3, 3))
        R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cy * cp, -sy, cy * sp
        R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sy * cp, cy, sy * sp
        R[:, 2, 0], R[:, 2, 2] = -sp, cp
        a_enu = np.column_stack([cy * acc_fwd, sy * acc_fwd, np.zeros(n)])
        a_enu[:, 2] += mp.G
        f = np.einsum("nji,nj->ni", R, a_enu)  # R^T (a + g e_z)
        # body rates: Ry(theta)^T [0, 0, psi_dot] + [0, theta_dot, 0]
        w = np.column_stack([-sp * self.yaw_rate, theta_dot, cp * self.yaw_rate])
        m = np.einsum("nji,j->ni", R, EARTH_FIELD_ENU_T)
        return f, w, m, R


class MicrostrainEmulator(PtyDevice):
    """The device side of the 3DM-GX3-25 single-byte protocol over a pty."""

    tick_s = 0.002

    def __init__(
        self,
        baudrate: int = 115200,
        link: str | Path | None = None,
        faults: Faults | None = None,
        seed: int = 0,
        timer_start_ticks: int = 0,
        noise: bool = True,
        walker: str = "simple",
    ) -> None:
        if walker not in ("simple", "sim"):
            raise ConfigError(f"unknown walker '{walker}': choose simple or sim")
        self.walk = FootWalk()
        self.walker = walker
        self.seed = seed
        self._person: Any = None
        self.timer_start_ticks = timer_start_ticks
        self._np_rng = np.random.default_rng(seed)
        self.noise = noise
        self._t0 = time.monotonic()
        self._inbuf = bytearray()
        self.decimation = 1
        self.stream_cmd: int | None = None
        self._stream_t0 = 0.0
        self._sent = 0
        self.packets_sent = 0
        self.bias = np.zeros(3)
        super().__init__(baudrate=baudrate, link=link, faults=faults)

    def ticks(self, t_dev: float) -> int:
        return (self.timer_start_ticks + round(t_dev * mp.TICKS_PER_S)) % mp.TIMER_WRAP

    def on_unplug(self) -> None:
        self.stream_cmd = None
        self._inbuf.clear()

    def _packets(self, t_dev: np.ndarray, cmd: int) -> list[bytes]:
        f, w, m, R = self.walk.sample(t_dev)
        if self.noise:
            f = f + self._np_rng.normal(0, 0.02, f.shape)
            w = w + self._np_rng.normal(0, 0.005, w.shape)
        out = []
        for i, t in enumerate(t_dev):
            M = R_enu_flu_from_ned_frd(R[i]).T  # the same map turns R_enu_flu into R_ned_frd
            p = mp.RawPacket(
                cmd,
                frd_to_flu(f[i]) / mp.G,
                frd_to_flu(w[i]) + self.bias,
                frd_to_flu(m[i]) / mp.GAUSS_T,
                self.ticks(float(t)),
                M if cmd == mp.ACCEL_RATE_MAG_ORIENT else None,
            )
            out.append(mp.pack_packet(p))
        return out

    # ------------------------------------------------------------------ commands
    def on_bytes(self, data: bytes) -> None:
        self._inbuf += data
        while self._inbuf:
            n = self._command(bytes(self._inbuf))
            if n == 0:
                return  # wait for the rest of a command
            del self._inbuf[:n]

    def _command(self, b: bytes) -> int:
        """Handle the command at the start of b; bytes consumed (0 = incomplete)."""
        c, now = b[0], time.monotonic() - self._t0
        timer = struct.pack(">I", self.ticks(now))
        need = {
            mp.STOP: 3,
            mp.CONTINUOUS: 4,
            mp.GYRO_BIAS: 5,
            mp.SAMPLING: 20,
            mp.DEVICE_ID: 2,
        }.get(c, 1)
        if len(b) < need:
            return 0
        if c == mp.STOP and b[1:3] == b"\x75\xb4":
            self.stream_cmd = None
        elif c == mp.CONTINUOUS and b[1:3] == b"\xc1\x29" and b[3] in mp.DATA_FORMATS:
            self.stream_cmd, self._stream_t0, self._sent = b[3], time.monotonic(), 0
            self.send(mp.seal(bytes([mp.CONTINUOUS, b[3]]) + timer))
        elif c == mp.SAMPLING and b[1:3] == b"\xa8\xb9":
            if b[3] == 1:
                self.decimation = max(1, struct.unpack(">H", b[4:6])[0])
            body = struct.pack(">BHHBB", mp.SAMPLING, self.decimation, 3, 15, 17) + bytes(6)
            self.send(mp.seal(body + timer))
        elif c == mp.GYRO_BIAS and b[1:3] == b"\xc1\x29":
            self.send(mp.seal(bytes([mp.GYRO_BIAS]) + struct.pack(">3f", *self.bias) + timer))
        elif c == mp.DEVICE_ID:
            text = {0: "6223.01234", 1: "6223-4220", 2: "3DM-GX3-25", 3: "5g 300deg/s"}
            name = text.get(b[1], "").encode().ljust(16)[:16]
            self.send(mp.seal(bytes([mp.DEVICE_ID, b[1]]) + name))
        elif c == mp.FIRMWARE:
            self.send(mp.seal(bytes([mp.FIRMWARE]) + struct.pack(">I", 1100)))
        elif c in mp.DATA_FORMATS:
            self.send(self._packets(np.array([now]), c)[0])
        return need  # unknown bytes are ignored one by one, as the device does

    # ------------------------------------------------------------------ streaming
    @property
    def rate_hz(self) -> float:
        return 1000.0 / self.decimation

    def tick(self, now: float) -> None:
        if self.stream_cmd is None:
            return
        due = int((now - self._stream_t0) * self.rate_hz) - self._sent
        if due <= 0:
            return
        due = min(due, 200)  # after a stall, do not flood
        k = self._sent + np.arange(1, due + 1)
        t_dev = (self._stream_t0 - self._t0) + k / self.rate_hz
        self._sent += due
        if self.walker == "sim" and self.stream_cmd == mp.ACCEL_RATE_MAG:
            packets = self._sim_packets(due)
        else:
            packets = self._packets(t_dev, self.stream_cmd)
        for packet in packets:
            fault = self.next_fault()
            if fault == "checksum":
                packet = packet[:10] + bytes([packet[10] ^ 0x40]) + packet[11:]
            elif fault == "truncate":
                packet = packet[: len(packet) // 2]
            elif fault == "garbage":
                packet = self.garbage(7) + packet
            self.send(packet)
            self.packets_sent += 1

    def _sim_packets(self, n: int) -> list[bytes]:
        """n more 0xCB packets from freewalk.sim.gait.WalkingPerson (FLU/SI -> FRD/g/gauss)."""
        from freewalk.sim.gait import WalkingPerson

        if self._person is None or self._person.foot_rate_hz != self.rate_hz:
            self._person = WalkingPerson(seed=self.seed, foot_rate_hz=self.rate_hz)
            self._person_t0 = self._stream_t0 - self._t0
        step = self._person.advance(n / self.rate_hz, speed_m_s=1.2, turn_rate_rad_s=0.12)
        return [
            mp.pack_packet(
                mp.RawPacket(
                    mp.ACCEL_RATE_MAG,
                    frd_to_flu(s.accel_m_s2) / mp.G,
                    frd_to_flu(s.gyro_rad_s),
                    frd_to_flu(s.mag_t if s.mag_t is not None else np.zeros(3)) / mp.GAUSS_T,
                    self.ticks(self._person_t0 + s.t_s),
                )
            )
            for s in step.foot
        ]
