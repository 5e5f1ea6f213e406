"""A protocol-level PX4 SITL peer (``simulator_mavlink`` side) for tests and benchmarks.

Like PX4 it is the TCP client: it connects (retrying), sends HEARTBEAT (autopilot 12) and
COMMAND_LONG 511 asking for HIL_STATE_QUATERNION every 5000 us, then answers every
HIL_SENSOR with one HIL_ACTUATOR_CONTROLS echoing its time_usec (flags 1 = lockstep, mode 1
disarmed / 129 armed), except the first ``boot_frames`` sensor frames, which it leaves
unanswered as a booting PX4 does.  While armed, the outputs the airframe does not drive carry
PX4's fill values exactly as PX4 v1.11 sends them (reference traces, px4_uuv_boot_arm_manual):
index 4 = -1.0 unless driven, every other undriven index -3.0; disarmed, all 16 are 0.0.
``driven`` = how many outputs the airframe drives (4: the HippoCampus uuv_x mixer).
MAVLink 2 through ``pymavlink.dialects.v20.common``.
"""
from __future__ import annotations

import socket
import time

from pymavlink.dialects.v20 import common as mavlink

from support.timing import slack


class Px4Peer:
    """``timeout`` [s]: for the connection and each HIL_SENSOR; ``first_timeout`` [s] for
    those until the first one after our first answer (default: 30 s on a quiet machine,
    stretched by the load): the link's first physics step may wait for its kernels to
    compile (seconds of CPU); a timeout a test sets on ``sock`` itself is kept."""

    def __init__(self, address, boot_frames: int = 50, timeout: float = 2.0, driven: int = 4,
                 mav_type: int = 0, first_timeout: float | None = None):
        self.timeout = timeout
        self.first_timeout = max(timeout, slack(30.0) if first_timeout is None
                                 else first_timeout)
        self.answered = 0
        self.warm = False        # a HIL_SENSOR came after an answer: the link has stepped
        end = time.monotonic() + timeout
        while True:
            try:
                self.sock = socket.create_connection(address, timeout=timeout)
                break
            except OSError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.005)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.boot_frames = boot_frames
        self.driven = driven
        self.sensors_seen = 0
        self.pending = []
        self.other = []          # HIL_GPS / HIL_STATE_QUATERNION received, in order
        self.send(self.mav.command_long_encode(0, 0, 511, 0, 115, 5000, 0, 0, 0, 0, 0))
        self.send(self.mav.heartbeat_encode(mav_type, 12, 0, 0, 0))   # v1.11 sends type 0

    def send(self, msg) -> None:
        self.sock.sendall(msg.pack(self.mav))

    def close(self) -> None:
        self.sock.close()

    def next_sensor(self):
        """The next HIL_SENSOR (others are kept in ``other``)."""
        while True:
            while self.pending:
                m = self.pending.pop(0)
                if m.get_type() == "HIL_SENSOR":
                    self.sensors_seen += 1
                    self.warm = self.warm or self.answered > 0
                    return m
                self.other.append(m)
            if self.warm or self.sock.gettimeout() != self.timeout:
                data = self.sock.recv(65536)
            else:
                self.sock.settimeout(self.first_timeout)
                try:
                    data = self.sock.recv(65536)
                finally:
                    self.sock.settimeout(self.timeout)
            if not data:
                raise ConnectionError("simulator closed the link")
            self.pending.extend(self.mav.parse_buffer(data) or [])

    def controls(self, outputs=(), armed: bool = True) -> list:
        """The 16 controls PX4 sends for ``outputs`` on the driven indices."""
        if not armed:
            return [0.0] * 16
        driven = list(outputs) + [0.0] * (self.driven - len(outputs))
        fill = [-1.0 if i == 4 else -3.0 for i in range(len(driven), 16)]
        return (driven + fill)[:16]

    def answer(self, sensor, outputs=(), armed: bool = True, controls=None) -> None:
        """HIL_ACTUATOR_CONTROLS for ``sensor``: ``controls`` (16 values) as given, or built
        from ``outputs``."""
        values = self.controls(outputs, armed) if controls is None else list(controls)
        self.answered += 1
        self.send(self.mav.hil_actuator_controls_encode(sensor.time_usec, values,
                                                        129 if armed else 1, 1))

    def frame(self, outputs=(), armed: bool = True):
        """One lockstep frame: wait for HIL_SENSOR, answer it unless still booting."""
        s = self.next_sensor()
        if self.sensors_seen > self.boot_frames:
            self.answer(s, outputs, armed)
        return s
