"""A protocol-level ArduPilot SITL JSON peer for tests and benchmarks (not a test module).

It sends servo packets exactly as ``libraries/SITL/SIM_JSON.cpp`` does (uint16 magic 18458
with 16 channels or 29569 with 32, uint16 frame_rate, uint32 frame_count, uint16 pwm[],
little endian) and parses the replies with the rules of ArduPilot's own parser:

* the receive buffer accumulates datagrams; every ``\\n`` becomes NUL; the text between the
  last two NULs is parsed (so a reply without a leading newline is not parsed the first time);
* for every key of the keytable: find the section (``imu``; none for top-level keys), find
  the key after it, skip ``key":`` (len + 2 characters) and read the value right there:
  numbers like ``atof``, vectors like ``sscanf("[%f, %f, %f]")`` (``[`` must be the very next
  character: a space after the colon fails); a missing required key (timestamp, imu.gyro,
  imu.accel_body, velocity; position and attitude for the 2020 parser) rejects the reply;
* the timestamp must move forward by more than 0 and less than 0.1 s (else SITL does not
  advance its clock).

Additionally the reply must be valid JSON on one line (our own rule, stricter than SITL).
"""
from __future__ import annotations

import json
import math
import re
import socket
import struct

from support.timing import slack

MAGIC_16, MAGIC_32 = 18458, 29569
_NUM = r"[ \t\n\r\f\v]*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
_ATOF = re.compile(_NUM)
_VEC = {n: re.compile(r"\[" + r",".join([_NUM] * n)) for n in (3, 4)}
# (section, key, kind, required) as in SIM_JSON.h (2024-2026) plus the 2020 parser's needs
KEYTABLE = (("", "timestamp", "double", True), ("imu", "gyro", "vec3", True),
            ("imu", "accel_body", "vec3", True), ("", "position", "vec3", True),
            ("", "attitude", "vec3", True), ("", "quaternion", "quat", False),
            ("", "velocity", "vec3", True))


class ParseError(ValueError):
    pass


def parse_like_ardupilot(text: str) -> dict:
    """One NUL-free line -> {key: value} by SIM_JSON.cpp's rules (module docstring)."""
    out = {}
    for section, key, kind, required in KEYTABLE:
        p = text.find(section)
        if p < 0:
            raise ParseError(f"Failed to find {section}")
        p += len(section) + 1
        p = text.find(key, p)
        if p < 0:
            if required:
                raise ParseError(f"Failed to find key {section}/{key}")
            continue
        p += len(key) + 2
        if kind == "double":
            m = _ATOF.match(text, p)
            if not m:
                raise ParseError(f"{key}: not a number at {text[p:p + 12]!r}")
            out[key] = float(m.group(1))
        else:
            n = 4 if kind == "quat" else 3
            m = _VEC[n].match(text, p)
            if not m:
                raise ParseError(f"Failed to parse Vector{n}f for {section}/{key}: "
                                 f"{text[p:p + 16]!r}")
            out[key] = [float(v) for v in m.groups()]
    return out


class ArduPilotPeer:
    """Plays ArduPilot's side over real UDP on 127.0.0.1. ``timeout`` [s] for each reply;
    ``first_timeout`` [s] for the first one (default: 30 s on a quiet machine, stretched by the
    load), which may wait for the link's physics kernels to compile (seconds of CPU); a
    timeout a test sets on ``sock`` itself is kept."""

    def __init__(self, link_address, frame_rate: int = 1200, channels: int = 16,
                 timeout: float = 2.0, first_timeout: float | None = None):
        self.link = link_address
        self.timeout = timeout
        self.first_timeout = max(timeout, slack(30.0) if first_timeout is None
                                 else first_timeout)
        self.frame_rate, self.channels = frame_rate, channels
        self.frame_count = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(timeout)
        self.buffer = b""
        self.last_timestamp = None
        self.accepted = 0

    def close(self):
        self.sock.close()

    def packet(self, pwm, frame_count=None) -> bytes:
        pwm = list(pwm) + [0] * (self.channels - len(pwm))
        magic = MAGIC_16 if self.channels == 16 else MAGIC_32
        fc = self.frame_count if frame_count is None else frame_count
        return struct.pack(f"<HHI{self.channels}H", magic, self.frame_rate, fc, *pwm)

    def send(self, pwm, frame_count=None) -> None:
        self.sock.sendto(self.packet(pwm, frame_count), self.link)

    def restart(self) -> None:
        """A new SITL process: frame_count from 0, no timestamp history, empty buffer."""
        self.frame_count = 0
        self.last_timestamp = None
        self.buffer = b""

    def receive_raw(self) -> bytes:
        """One reply datagram, unparsed (benchmarks: ArduPilot parses in C, not Python)."""
        return self.sock.recvfrom(65536)[0]

    def receive(self) -> dict:
        """One reply, parsed as ArduPilot does; checks the timestamp step like SITL."""
        if self.accepted or self.sock.gettimeout() != self.timeout:
            data, _ = self.sock.recvfrom(65536)
        else:
            self.sock.settimeout(self.first_timeout)
            try:
                data, _ = self.sock.recvfrom(65536)
            finally:
                self.sock.settimeout(self.timeout)
        text = data.decode("ascii")
        if text.count("\n") != 2 or not (text.startswith("\n") and text.endswith("\n")):
            raise ParseError(f"reply must be one line framed by newlines: {text[:40]!r}")
        json.loads(text)   # valid JSON too (stricter than SITL)
        self.buffer += data.replace(b"\n", b"\0")
        p2 = self.buffer.rfind(b"\0")
        p1 = self.buffer.rfind(b"\0", 0, p2) if p2 > 0 else -1
        if p1 < 0:
            raise ParseError("no complete line in the buffer (missing leading newline)")
        state = parse_like_ardupilot(self.buffer[p1 + 1:p2].decode("ascii"))
        self.buffer = self.buffer[p2:]
        for key in ("timestamp", "gyro", "accel_body", "position", "velocity", "attitude"):
            vals = state[key] if isinstance(state[key], list) else [state[key]]
            if not all(math.isfinite(v) for v in vals):
                raise ParseError(f"{key} not finite: {vals}")
        ts = state["timestamp"]
        if self.last_timestamp is not None and not 0.0 < ts - self.last_timestamp < 0.1:
            raise ParseError(f"timestamp step {ts - self.last_timestamp} outside (0, 0.1) s")
        self.last_timestamp = ts
        self.accepted += 1
        return state

    def step(self, pwm) -> dict:
        """Send this frame's servos, wait for the state, next frame (SITL's lockstep)."""
        self.send(pwm)
        state = self.receive()
        self.frame_count += 1
        return state

    def boot(self, frames: int, disarmed_thrusters: int = 8):
        """ArduSub's start-up outputs: 1000 us on every channel for ``frames`` frames, then
        disarmed (1500 on the thrusters, 0 on the unused channels) for as many."""
        for _ in range(frames):
            self.step([1000] * self.channels)
        disarmed = [1500] * disarmed_thrusters + [0] * (self.channels - disarmed_thrusters)
        for _ in range(frames):
            state = self.step(disarmed)
        return state


class RunningLink:
    """An ArduPilot JSON link serving ``plant`` in a thread on a free loopback port, and a
    peer talking to it (``close()`` stops both)."""

    def __init__(self, plant, channel_map, frame_rate: int = 1200, channels: int = 16, **kw):
        import threading

        from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink

        self.plant = plant
        self.link = ArduPilotJsonLink(plant, channel_map, port=0, **kw)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.link.serve,
                                       kwargs=dict(should_stop=self.stop.is_set), daemon=True)
        self.thread.start()
        # the first frame may compile the dynamics (seconds on a loaded machine)
        self.peer = ArduPilotPeer(self.link.address, frame_rate=frame_rate, channels=channels,
                                  timeout=slack(5.0))

    def close(self):
        self.stop.set()
        self.thread.join(2)
        self.peer.close()
        self.link.close()
