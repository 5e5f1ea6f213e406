"""Garbage into the MAVLink sink's UDP port (127.0.0.1) while a real ArduSub peer talks to it.

12,000 datagrams: random bytes, valid MAVLink 1 and 2 frames (claiming to be the autopilot)
with a wrong CRC or a flipped payload bit, truncated frames, frames with message ids no dialect
knows (MAVLink 2, correct CRC over an arbitrary CRC_EXTRA) and MAVLink 2 frames with unknown
incompat flags. The sink must not crash, must count them, must not believe them (armed state,
servo read-back) and must put only neutral or the commanded pulses on the wire.
"""
from __future__ import annotations

import random
import socket
import struct
import time

import numpy as np

from peers.mavlink_peer import ArduSubPeer  # noqa: E402
from test_backends_mavlink import wait_for  # noqa: E402
from support.timing import slack, time_factor_now, wait_until  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

from marine_sim.runtime.sink import Setpoints  # noqa: E402
from marine_sim.backends.hardware import HardwareConfig, MavlinkLink, ThrusterChannel  # noqa: E402
from marine_sim.backends.mavlink_sink import MavlinkSink  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402

N_PER_PHASE = 6000
COMMANDED = [1600, 1400, 1650, 1350, 1550, 1450, 1700, 1300]


def _encoder(sysid=1, compid=1):
    return mav2.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def _frames(rng):
    """Valid MAVLink 1 and 2 frames from the autopilot's ids: what a corruption starts from."""
    enc = _encoder()
    msgs = [enc.heartbeat_encode(12, 3, 0, 19, 4),                   # 'disarmed' heartbeat
            enc.servo_output_raw_encode(0, 0, *[rng.randrange(900, 2100) for _ in range(16)]),
            enc.command_ack_encode(400, 4)]
    out = []
    for m in msgs:
        out.append(bytearray(m.pack(enc, force_mavlink1=False)))
        out.append(bytearray(m.pack(enc, force_mavlink1=True)))
    return out


def _x25(data: bytes) -> int:
    crc = 0xFFFF
    for b in data:
        tmp = b ^ (crc & 0xFF)
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


def _unknown_id_v2(rng, seq):
    msgid = rng.choice([9999, 42424, 65000, 16777215])                # not in any dialect
    payload = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40)))
    head = struct.pack("<BBBBBB", len(payload), 0, 0, seq & 0xFF, 1, 1) + msgid.to_bytes(3, "little")
    crc = _x25(head + payload + bytes([rng.randrange(256)]))          # some CRC_EXTRA
    return b"\xfd" + head + payload + struct.pack("<H", crc)


def garbage(rng, i):
    kind = i % 6
    if kind == 0:
        return bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
    frame = rng.choice(_FRAMES)[:]
    if kind == 1:                                  # wrong CRC
        frame[-1] ^= 1 + rng.randrange(255)
    elif kind == 2:                                # flipped payload bit
        hl = 10 if frame[0] == 0xFD else 6
        k = hl + rng.randrange(max(1, len(frame) - hl - 2))
        frame[k] ^= 1 << rng.randrange(8)
    elif kind == 3:                                # truncated
        frame = frame[: rng.randrange(1, len(frame) - 1)]
    elif kind == 4:
        return _unknown_id_v2(rng, i)
    else:                                          # MAVLink 2, unknown incompat flag
        if frame[0] != 0xFD:
            frame = rng.choice([f for f in _FRAMES if f[0] == 0xFD])[:]
        frame[2] |= 0x80
    return bytes(frame)


_FRAMES = _frames(random.Random(7))


def drained(sink, sent):
    """Wait until the sink has counted the ``sent`` datagrams, or counted nothing more for
    20 ms (its socket is read empty; a datagram the kernel dropped never counts): pacing on
    what the receiver took, not on a fixed sleep a loaded machine may not keep up with."""
    last = [-1, time.monotonic()]

    def caught_up():
        n = int(sink.health().get("rx_malformed", 0))
        if n >= sent:
            return True
        if n != last[0]:
            last[:] = [n, time.monotonic()]
        return time.monotonic() - last[1] > 0.02
    wait_until(caught_up, slack(2.0), 0.002)


def test_fuzzed_datagrams_never_crash_are_counted_and_stay_safe():
    rng = random.Random(20261215)
    vehicle = load_vehicle("bluerov2_heavy")
    peer = ArduSubPeer().start()
    channels = tuple(ThrusterChannel(f"t{k}", k) for k in range(1, 9))
    f = time_factor_now()        # the garbage and the peer share this machine with the sink
    hw = HardwareConfig("fuzz.yaml", "bluerov2_heavy", "mavlink", 50.0, 0.3 * f, 1.5 * f, channels,
                        mavlink=MavlinkLink(f"udpout:127.0.0.1:{peer.port}", output="rc_override",
                                            heartbeat_rate=5.0))
    sink = MavlinkSink(hw, vehicle)
    sink.open()
    z = np.zeros(8)
    pwm = np.array(COMMANDED, float)
    sp = Setpoints(z, z, z, z, pwm, (pwm - 1500) / 400, z, armed=True)
    fuzzer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        end = time.monotonic() + slack(2.0)
        while sink.local_address() is None or sink.health()["link"] != "up":
            assert time.monotonic() < end
            time.sleep(0.01)
        target = ("127.0.0.1", sink.local_address()[1])
        sent = 0
        for phase in ("disarmed", "armed"):
            if phase == "armed":
                sink.arm(True)
                assert sink.armed
            t0 = time.monotonic()
            for i in range(N_PER_PHASE):
                fuzzer.sendto(garbage(rng, i), target)
                sent += 1
                if i % 100 == 99:                   # pace: stay inside the socket buffer
                    sink.write(sp, 0.0)
                    drained(sink, sent)
            assert wait_for(lambda: peer.messages("RC_CHANNELS_OVERRIDE", t0), slack(2.0)), phase
            frames = [[getattr(m, f"chan{c}_raw") for c in range(1, 9)]
                      for _t, m in peer.messages("RC_CHANNELS_OVERRIDE", t0)]
            allowed = [[1500] * 8] if phase == "disarmed" else [[1500] * 8, COMMANDED]
            assert all(f in allowed for f in frames), phase
            assert sink.alive
        drained(sink, sent)
        h = sink.health()
        assert sent == 2 * N_PER_PHASE
        # every datagram is corrupt and counts at least once, unless the kernel dropped it
        # (a loaded machine); measured: 11,864 of 12,000 on the development machine
        assert int(h["rx_malformed"]) >= 0.8 * sent, h["rx_malformed"]
        assert int(h.get("exceptions", "0")) == 0 and int(h["rx_frames"]) > 0
        # nothing forged got through: the peer never sent a servo pulse outside 1300..1700
        # or a 'disarmed' heartbeat while armed, so a forged one would show here
        assert all(v in (1500, *COMMANDED) or np.isnan(v)
                   for _s, v, _a in sink.servo_outputs().values())
        assert sink.armed, h["disarm_reason"]
        assert wait_for(lambda: sink.write(sp, 0.0) or peer.servo[:8] == COMMANDED, 5.0)
    finally:
        fuzzer.close()
        sink.close()
        neutral = wait_for(lambda: peer.servo[:8] == [1500] * 8, 5.0)
        peer.stop()
    assert neutral, peer.servo
