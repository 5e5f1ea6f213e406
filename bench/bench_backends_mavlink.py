"""MAVLink sink: setpoints-in -> datagram-on-the-wire latency and sustained output rate,
BlueROV2 Heavy (8 thrusters), rc_override and motor_test, over UDP on 127.0.0.1.

Latency: ``sink.write()`` to the moment the ArduSub peer (test/peers/mavlink_peer.py, its own
thread) has received and parsed the frame that carries that write (a unique pulse on the last
thruster; for motor_test the 8th COMMAND_LONG of the frame). Baseline: the same frame sent with
raw pymavlink ``mav.send`` from this thread to the same peer, measured the same way; the
difference is what the sink adds (wake-up of its I/O thread, shaping, encoding). Rates:
frames/s reaching the peer when written in a tight loop, and the periodic refresh without
writes against the configured command_rate. Writes come at twice the command rate (the most the
sink core sends for fresh writes). Goal: p99 < 2 ms.
Run: .venv/bin/python bench/bench_backends_mavlink.py
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from peers.mavlink_peer import ArduSubPeer  # noqa: E402

from marine_sim.runtime.sink import Setpoints  # noqa: E402
from marine_sim.backends.hardware import HardwareConfig, MavlinkLink, ThrusterChannel  # noqa: E402
from marine_sim.backends.mavlink_sink import MavlinkSink  # noqa: E402
from marine_sim.cli.bench import machine_line  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402

SAMPLES = 400
RATE = 50.0


def carries(msg, output, pulse) -> bool:
    if output == "rc_override":
        return msg.get_type() == "RC_CHANNELS_OVERRIDE" and msg.chan8_raw == pulse
    # motor_test: the 8th thruster is ArduSub motor 7 (param1 0-based = servo - 1)
    return msg.get_type() == "COMMAND_LONG" and msg.param1 == 7 and int(msg.param3) == pulse


def arrival(peer, output, pulse, since, timeout=0.05):
    """Monotonic time the peer received the frame carrying ``pulse`` (None: not seen)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with peer._lock:
            for t, m in reversed(peer.log):
                if t < since:
                    break
                if carries(m, output, pulse):
                    return t
        time.sleep(0.0005)             # the peer stamps arrival itself: polling adds no error
    return None


def setpoints(pulse):
    z = np.zeros(8)
    pwm = np.array([1600, 1400, 1600, 1400, 1550, 1450, 1550, pulse], float)
    return Setpoints(z, z, z, z, pwm, (pwm - 1500) / 400, z, armed=True)


def raw_frame_sender(peer, output):
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{peer.port}", source_system=255,
                                      source_component=190)
    conn.mav = mav2.MAVLink(conn, srcSystem=255, srcComponent=190)

    def send(pulse):
        pwm = [1600, 1400, 1600, 1400, 1550, 1450, 1550, pulse]
        if output == "rc_override":
            conn.mav.send(conn.mav.rc_channels_override_encode(1, 1, *pwm, *[0] * 10))
        else:
            for k, p in enumerate(pwm, 1):
                conn.mav.send(conn.mav.command_long_encode(1, 1, 209, 0, k - 1, 1, p, 0.5, 0, 2,
                                                           0))   # param1: 0-based motor
    return conn, send


def percentiles(lat):
    a = np.array([x for x in lat if x is not None]) * 1e3
    return f"p50 {np.percentile(a, 50):.3f} ms  p99 {np.percentile(a, 99):.3f} ms  " \
           f"max {a.max():.3f} ms  (n={a.size}, lost {len(lat) - a.size})"


def latency(peer, output, send):
    lat = []
    for k in range(SAMPLES):
        pulse = 1100 + (k % 2) * 700 + k % 97     # unique within the search window
        t0 = time.monotonic()
        send(pulse)
        t1 = arrival(peer, output, pulse, t0)
        lat.append(None if t1 is None else t1 - t0)
        # twice the command rate: the most a sink puts out for fresh writes (the core's
        # FRESH_MIN_GAP); faster writes wait for the gap, by design
        time.sleep(max(0.0, t0 + 1.05 / (2 * RATE) - time.monotonic()))
    return lat


def rates(sink, peer, output):
    kind = "RC_CHANNELS_OVERRIDE" if output == "rc_override" else "COMMAND_LONG"
    per_frame = 1 if output == "rc_override" else 8
    t0 = time.monotonic()
    n, end = 0, t0 + 1.0
    while time.monotonic() < end:
        sink.write(setpoints(1500 + n % 300), 0.0)
        n += 1
    time.sleep(0.05)
    tight = len(peer.messages(kind, t0)) / per_frame / (end - t0)
    t1 = time.monotonic()
    time.sleep(1.0)                                # no writes: the periodic refresh only
    idle = len(peer.messages(kind, t1)) / per_frame / (time.monotonic() - t1)
    return n / (end - t0), tight, idle


def run(output, vehicle):
    peer = ArduSubPeer().start()
    chans = tuple(ThrusterChannel(f"t{k}", k) for k in range(1, 9))
    hw = HardwareConfig("bench", "bluerov2_heavy", "mavlink", RATE, 10.0, 2.0, chans,
                        mavlink=MavlinkLink(f"udpout:127.0.0.1:{peer.port}", output=output))
    sink = MavlinkSink(hw, vehicle)
    sink.open()
    try:
        while sink.health()["link"] != "up":
            time.sleep(0.01)
        sink.arm(True)
        assert sink.armed, sink.health()
        base_conn, raw_send = raw_frame_sender(peer, output)
        base = latency(peer, output, raw_send)
        base_conn.close()
        lat = latency(peer, output, lambda p: sink.write(setpoints(p), 0.0))
        writes, tight, idle = rates(sink, peer, output)
    finally:
        sink.close()
        peer.stop()
    print(f"{output}: 8 thrusters, UDP 127.0.0.1")
    print(f"  raw pymavlink send -> peer  {percentiles(base)}")
    print(f"  sink.write()       -> peer  {percentiles(lat)}")
    print(f"  tight-loop writes {writes:,.0f}/s -> {tight:,.0f} frames/s on the wire; "
          f"idle refresh {idle:.1f} frames/s (command_rate {RATE:.0f} Hz)")


def main():
    print(machine_line())
    vehicle = load_vehicle("bluerov2_heavy")
    for output in ("rc_override", "motor_test"):
        run(output, vehicle)


if __name__ == "__main__":
    main()
