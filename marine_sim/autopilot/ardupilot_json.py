"""ArduPilot (ArduSub) SITL "JSON" physics backend: lockstep over UDP (ArduPilot's
libraries/SITL/SIM_JSON.cpp, ArduPilot/ardupilot commit b85b13bf1366).

ArduPilot sends one binary servo packet per frame (little endian: uint16 magic, uint16
frame_rate [Hz], uint32 frame_count, uint16 pwm[16] with magic 18458 = 40 bytes, or pwm[32]
with magic 29569 = 72 bytes) and blocks until it gets back one JSON state whose timestamp
moved forward.  Each accepted packet advances the plant by exactly 1/frame_rate seconds and is
answered with::

    \\n{"timestamp":T,"imu":{"gyro":[p,q,r],"accel_body":[fx,fy,fz]},"position":[N,E,D],
       "velocity":[vN,vE,vD],"attitude":[roll,pitch,yaw],"quaternion":[w,x,y,z]}\\n

on one line, compact (ArduSub 4.1-era parsers skip `key":` and then require `[`: no space
after a colon), framed by a newline before and after (SITL parses the text between the last
two newlines it holds).  Units: s, rad/s and m/s^2 in body FRD (specific force: -g on z at
rest), m and m/s in NED; both the Euler angles (older parsers) and the quaternion (newer ones
prefer it) are sent.

Frame bookkeeping: the same frame_count again is SITL resending after 1 s without a reply
(SIM_JSON.cpp ``recv_fdm``): answered with the previous state, no step, when the resend came
after that reply went out (the reply was lost); not answered when it reached our socket
before the reply went out (the reply was late, not lost, and is on its way: a second copy
would be parsed as the next frame's state, with the timestamp standing still, and keep
ArduPilot one reply behind from then on; counted in ``crossed_resends``; the kernel's receive
stamp of the resend, SIOCGSTAMPNS, against the wall time of our reply). A smaller one is a
restarted SITL (the plant is reset and the frame counted as its first); a jump forward counts
the missed frames but still steps one frame.  Anything else (wrong size, unknown magic, frame_rate 0) is counted in
``bad_packets`` and ignored: no step, no reply.  Pulses outside the ESC's [pwm_min, pwm_max]
(ArduSub's 1000 us while it boots, 0 on disabled outputs) mean "no pulse": the thruster gets
its neutral pulse (undriven) and ``no_pulse`` counts them.  No packet for ``silence_timeout``
seconds of wall time: the link reports ``paused`` (physics only ever moves on a packet).
"""
from __future__ import annotations

import socket
import struct
import sys
import time
from dataclasses import dataclass

import numpy as np

try:
    import fcntl
except ImportError:     # not POSIX: no receive stamps, every resend is answered
    fcntl = None

from marine_sim.core.dynamics import F_EULER, F_POSITION, F_QUATERNION, F_VELOCITY_NED

MAGIC_16, MAGIC_32 = 18458, 29569
PACKET_SIZE = {MAGIC_16: 8 + 2 * 16, MAGIC_32: 8 + 2 * 32}
_HEADER = struct.Struct("<HHI")
STATE_TEMPLATE = ('\n{"timestamp":%.9f,"imu":{"gyro":[%.9g,%.9g,%.9g],'
                  '"accel_body":[%.9g,%.9g,%.9g]},"position":[%.9g,%.9g,%.9g],'
                  '"velocity":[%.9g,%.9g,%.9g],"attitude":[%.9g,%.9g,%.9g],'
                  '"quaternion":[%.9g,%.9g,%.9g,%.9g]}\n')
_STATE_BYTES = STATE_TEMPLATE.encode()   # bytes % floats: the same text, no str -> bytes step
# Linux ioctl: the receive stamp (CLOCK_REALTIME, struct timespec) of the last datagram read
SIOCGSTAMPNS = 0x8907 if sys.platform.startswith("linux") else None


@dataclass
class JsonLinkStatus:
    """Counters of one link (frames stepped, rejected packets, SITL restarts, resent frames
    and those of them that crossed a late reply, missed frames, thruster samples without a
    valid pulse) and its state: waiting (no
    packet yet), running, paused (autopilot silent), stopped."""

    state: str = "waiting"
    frames: int = 0
    bad_packets: int = 0
    restarts: int = 0
    duplicates: int = 0
    crossed_resends: int = 0
    missed_frames: int = 0
    no_pulse: int = 0
    frame_rate: int = 0
    last_frame_count: int = -1
    peer: tuple | None = None


def _enable_receive_stamps(sock) -> bool:
    """Make the kernel stamp every datagram this socket receives (the first SIOCGSTAMPNS
    turns stamping on and fails with ENOENT: nothing was stamped yet); False where the
    platform has no such ioctl."""
    if SIOCGSTAMPNS is None or fcntl is None:
        return False
    try:
        fcntl.ioctl(sock.fileno(), SIOCGSTAMPNS, bytes(16))
    except OSError as e:
        import errno
        return e.errno == errno.ENOENT
    return True


def _thruster_table(channels, directions, window) -> list:
    """[(channel, direction, pwm_min, neutral, pwm_max)] per thruster, as Python scalars."""
    w = np.asarray(window, dtype=float)
    return list(zip(np.asarray(channels).tolist(), np.asarray(directions, dtype=float).tolist(),
                    w[:, 0].tolist(), w[:, 1].tolist(), w[:, 2].tolist()))


def _pulses_to_thrusters(pulses: tuple, table: list):
    """Servo pulses (uint16 per output) -> (one pulse [us] per thruster, the number of
    thrusters without a valid pulse), ``table`` from :func:`_thruster_table`. Outside
    [pwm_min, pwm_max] (0 and ArduSub's 1000 us boot value included) -> neutral; direction -1
    mirrors the pulse about neutral. On Python scalars: per frame a handful of outputs, where
    numpy's per-call cost was most of the time."""
    n = len(pulses)
    cmd, missing = [], 0
    for channel, direction, lo, neutral, hi in table:
        raw = float(pulses[channel]) if channel < n else 0.0   # beyond a 16-output packet
        if lo <= raw <= hi:
            cmd.append(neutral + direction * (raw - neutral))
        else:
            cmd.append(neutral)
            missing += 1
    return cmd, missing


class ArduPilotJsonLink:
    """UDP server speaking SITL JSON to one ArduPilot; ``serve`` runs it (module docstring)."""

    def __init__(self, plant, channel_map, port: int = 9002, host: str = "127.0.0.1",
                 silence_timeout: float = 1.0):
        self.plant, self.map = plant, channel_map
        self.silence_timeout = float(silence_timeout)
        self.status = JsonLinkStatus()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.address = self.sock.getsockname()
        self._buf = bytearray(2048)
        self._view = memoryview(self._buf)
        self._window = plant.pwm_window
        self._thrusters = _thruster_table(channel_map.thruster_channel,
                                          channel_map.thruster_direction, self._window)
        self._fin_table = [(j, c, *(float(v) for v in channel_map.fin_pwm[j]),
                            float(channel_map.fin_direction[j]), float(plant.fin_limits[j]))
                           for j, c in enumerate(channel_map.fin_channel.tolist()) if c >= 0]
        self._pulse_format = {magic: struct.Struct(f"<{(size - 8) // 2}H")
                              for magic, size in PACKET_SIZE.items()}
        self._last_reply = b""
        self._replied_at = None     # time.time() just before the last reply went out
        self._stamps = _enable_receive_stamps(self.sock)
        self._last_rx = None
        self._timeout = None    # the socket's (blocking until poll sets one)

    def close(self) -> None:
        self.status.state = "stopped"
        self.sock.close()

    def serve(self, duration=None, should_stop=None, on_frame=None) -> JsonLinkStatus:
        """Answer packets until ``duration`` seconds of sim time have run (None = forever)
        or ``should_stop()`` is true; ``on_frame(link)`` after every stepped frame."""
        while not (should_stop is not None and should_stop()):
            if duration is not None and self.plant.t >= duration - 1e-9:
                break
            if self.poll(0.1) and on_frame is not None:
                on_frame(self)
        return self.status

    def poll(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for one packet and handle it; True if the physics stepped."""
        if timeout != self._timeout:   # settimeout is a syscall (and a GIL release) each call
            self.sock.settimeout(timeout)
            self._timeout = timeout
        try:
            n, addr = self.sock.recvfrom_into(self._buf)
        except socket.timeout:
            self._check_silence()
            return False
        except OSError:   # e.g. ICMP port unreachable reported on a later recv
            return False
        return self.handle(n, addr)

    def handle(self, n: int, addr) -> bool:
        """Handle one datagram of ``n`` bytes in the receive buffer from ``addr``."""
        frame = self._take(n, addr)
        return frame is not None and self.answer(frame)

    def take_ready(self):
        """A world's lockstep, first half: read one datagram if one is waiting (never
        blocks) and return its frame to :meth:`answer` later (None: nothing to step, e.g. a
        duplicate, answered with the last reply as :meth:`handle` does)."""
        if self._timeout != 0.0:
            self.sock.settimeout(0.0)
            self._timeout = 0.0
        try:
            n, addr = self.sock.recvfrom_into(self._buf)
        except (BlockingIOError, socket.timeout):
            return None
        except OSError:
            return None
        return self._take(n, addr)

    def check_silence(self) -> None:
        """Mark the link paused when the autopilot has been silent too long."""
        self._check_silence()

    def _take(self, n: int, addr):
        st = self.status
        self._last_rx = time.monotonic()
        if n < 8:
            st.bad_packets += 1
            return None
        magic, rate, fc = _HEADER.unpack_from(self._buf)
        if PACKET_SIZE.get(magic) != n or rate == 0:
            st.bad_packets += 1
            return None
        if st.last_frame_count >= 0:
            if fc == st.last_frame_count:       # SITL resends after 1 s without a reply
                st.duplicates += 1
                if self._resend_crossed_reply():
                    st.crossed_resends += 1
                else:
                    self._replied_at = time.time()
                    self.sock.sendto(self._last_reply, addr)
                return None
            if fc < st.last_frame_count:        # a restarted SITL counts from 0 again
                self.plant.reset()
                st.restarts += 1
            elif fc > st.last_frame_count + 1:
                st.missed_frames += fc - st.last_frame_count - 1
        return rate, fc, addr, self._pulse_format[magic].unpack_from(self._buf, 8)

    def answer(self, frame) -> bool:
        """Step the physics by the frame of :meth:`take_ready` and send the reply; True."""
        rate, fc, addr, pwm = frame
        st = self.status
        cmd, missing = _pulses_to_thrusters(pwm, self._thrusters)
        st.no_pulse += missing
        dt = 1.0 / rate
        plant = self.plant
        plant.set_sample_period(dt)
        plant.step(dt, cmd, "pwm", self._fins(pwm) if self._fin_table else None)
        self._last_reply = reply = self.state_bytes()
        st.frames += 1     # counted before the reply: a peer that has it sees the count
        st.frame_rate, st.last_frame_count, st.peer, st.state = rate, fc, addr, "running"
        # stamped before it goes: a peer thread may answer it before sendto returns here
        self._replied_at = time.time()
        self.sock.sendto(reply, addr)
        return True

    def _resend_crossed_reply(self) -> bool:
        """The datagram just read (a resent frame) reached our socket before our last reply
        went out: ArduPilot resent because that reply was late, and it has it now (module
        docstring). False without a receive stamp: answered, as after a lost reply."""
        if not self._stamps or self._replied_at is None:
            return False
        try:
            s, ns = struct.unpack("@ll", fcntl.ioctl(self.sock.fileno(), SIOCGSTAMPNS,
                                                      bytes(16)))
        except OSError:
            return False
        return s + ns * 1e-9 < self._replied_at

    def _fins(self, pwm):
        """Fin pulses -> deflections [rad] (trim = 0, linear to +-max each side); a fin whose
        pulse is invalid holds zero.  None when the map drives no fin."""
        if not self._fin_table:
            return None
        fins = np.zeros(len(self.map.fin_channel))
        for j, c, lo, trim, hi, direction, limit in self._fin_table:
            if c < len(pwm):
                p = float(pwm[c])
                if lo <= p <= hi:
                    s = (p - trim) / ((hi - trim) if p >= trim else (trim - lo))
                    fins[j] = direction * s * limit
        return fins

    def state_json(self) -> str:
        """The current plant state as one SITL JSON line (module docstring); draws an IMU
        sample, as every reply does."""
        return self.state_bytes().decode("ascii")

    def state_bytes(self) -> bytes:
        """:meth:`state_json` as the datagram's bytes."""
        plant = self.plant
        x = plant.frame
        f, w = plant.imu_sample()
        return _STATE_BYTES % (plant.t, *w, *f, *x[F_POSITION], *x[F_VELOCITY_NED],
                               *x[F_EULER], *x[F_QUATERNION])

    def _check_silence(self) -> None:
        st = self.status
        if (st.state == "running" and self._last_rx is not None
                and time.monotonic() - self._last_rx > self.silence_timeout):
            st.state = "paused"
