"""CAN backends: setpoints-in -> frame-on-the-wire latency and sustained output rate.

All 8 BlueROV2 Heavy thrusters, DroneCAN and VESC, on python-can's in-process virtual bus
with the simulated ESCs answering (the link must be up for non-neutral output). Latency is
from ``sink.write`` to the arrival, in a recorder on the same channel, of the first frame
carrying that write's value (for DroneCAN the last of the 3 frames of the RawCommand
transfer). Baselines, same process, pacing and recorder: ``bus.send`` of pre-encoded frames (no
sink, no encoding) on the bus alone, and the same beside the simulated ESCs answering as they
do for the sink (their decoding and status replies share this process's GIL with the recorder:
in the sink's run they delay the recorder's timestamps too, which real ESCs would not), so the
difference to the second is what the sink adds. Goal: p99 < 2 ms, and within 1 ms of the
pre-encoded send.

    .venv/bin/python bench/bench_backends.py [--writes 200] [--rate 100]
"""
from __future__ import annotations

import argparse
import threading
import time
import uuid

import can
import numpy as np

from marine_sim.runtime.setpoints import setpoints_for_commands
from marine_sim.backends import make_sink
from marine_sim.backends.esc_sim import esc_sim_for_hardware
from marine_sim.backends.hardware import parse_hardware
from marine_sim.cli.bench import machine_line
from marine_sim.vehicle.file import load_vehicle

DISTINCT = 20      # distinct t1 setpoints cycled through, so each write is recognisable


class Recorder(can.Listener):
    def __init__(self):
        self.frames, self.lock = [], threading.Lock()

    def on_message_received(self, msg):
        t = time.monotonic()
        with self.lock:
            self.frames.append((t, msg))

    def on_error(self, exc):
        print(f"recorder error: {exc}")


def hardware(protocol: str, rate: float, channel: str):
    thrusters = [{"name": f"t{i + 1}", "index": (i if protocol == "dronecan" else 10 + i),
                  "command": "raw" if protocol == "dronecan" else "duty"} for i in range(8)]
    raw = {"vehicle": "bluerov2_heavy", "backend": "can", "command_rate": rate,
           "stale_timeout": 0.5, "link_timeout": 0.5, "thrusters": thrusters,
           "can": {"interface": "virtual", "channel": channel, "protocol": protocol}}
    return parse_hardware(raw, f"<bench {protocol}>")


def paced(writes: int, rate: float, action) -> list:
    """Call ``action(k)`` for k < writes at ``rate`` [Hz] on a fixed schedule; the monotonic
    time just before each call (sink and baseline share it, so only the sending differs)."""
    times = []
    next_t = time.monotonic()
    for k in range(writes):
        next_t += 1.0 / rate
        time.sleep(max(0.0, next_t - time.monotonic()))
        times.append(time.monotonic())
        action(k)
    return times


def run_sink(protocol: str, writes: int, rate: float):
    channel = f"bench-{uuid.uuid4().hex}"
    hw = hardware(protocol, rate, channel)
    vehicle = load_vehicle("bluerov2_heavy")
    buses = [can.Bus(interface="virtual", channel=channel) for _ in range(2)]
    rec = Recorder()
    notifier = can.Notifier(buses[1], [rec], timeout=0.01)
    sim = esc_sim_for_hardware(hw, buses[0], status_rate=20.0).start()
    sink = make_sink(hw, vehicle)
    sink.open(strict=True)
    sink.arm(True)
    sps = [setpoints_for_commands(vehicle.actuators, [2.0 + k] + [5.0] * 7, "thrust")
           for k in range(DISTINCT)]
    while sink.health()["link"] != "up":
        time.sleep(0.01)
    expected = [_expected(protocol, sink, sp) for sp in sps]
    write_times = paced(writes, rate, lambda k: sink.write(sps[k % DISTINCT], 0.0))
    time.sleep(0.05)
    sink.close()
    sim.stop()
    notifier.stop()
    for b in buses:
        b.shutdown()
    return _match(protocol, rec.frames, write_times, expected), _rate(protocol, rec.frames,
                                                                         write_times)


def _expected(protocol, sink, sp):
    from marine_sim.backends.shaping import wire_fractions
    f = wire_fractions(sp, sink.channels, sink.slots)[0]
    return int(round(f * (8191 if protocol == "dronecan" else 100000)))


def _match(protocol, frames, write_times, expected):
    """Latency of each write: first recognised frame with its value after the write."""
    from dronecan import transport
    values, pending = [], []
    for t, m in frames:
        if protocol == "dronecan":
            if (m.arbitration_id >> 8) & 0xFFFF != 1030:
                continue
            if m.data[-1] & 0x80:
                pending = []
            pending.append(transport.Frame(m.arbitration_id, m.data))
            if m.data[-1] & 0x40:
                tr = transport.Transfer()
                tr.from_frames(pending)
                values.append((t, int(tr.payload.cmd[0])))
        elif m.arbitration_id == 10 and len(m.data) == 4:
            values.append((t, int.from_bytes(m.data, "big", signed=True)))
    lat, j = [], 0
    for k, tw in enumerate(write_times):
        want = expected[k % DISTINCT]
        while j < len(values) and values[j][0] < tw:
            j += 1
        hit = next((t for t, v in values[j:j + 4] if v == want), None)
        if hit is not None:
            lat.append(hit - tw)
    return np.array(lat)


def _rate(protocol, frames, write_times):
    t0, t1 = write_times[0], write_times[-1]
    n = sum(1 for t, m in frames if t0 <= t <= t1 and (
        ((m.arbitration_id >> 8) & 0xFFFF == 1030 and m.data[-1] & 0x40)
        if protocol == "dronecan" else m.arbitration_id == 10))
    return n / (t1 - t0)


def run_baseline(protocol: str, writes: int, rate: float, escs: bool = False):
    """bus.send of pre-encoded frames, same pacing and recorder; ``escs``: with the simulated
    ESCs on the bus, answering as in :func:`run_sink`."""
    channel = f"bench-{uuid.uuid4().hex}"
    tx, rx = (can.Bus(interface="virtual", channel=channel) for _ in range(2))
    rec = Recorder()
    notifier = can.Notifier(rx, [rec], timeout=0.01)
    esc_bus = can.Bus(interface="virtual", channel=channel) if escs else None
    sim = (esc_sim_for_hardware(hardware(protocol, rate, channel), esc_bus, status_rate=20.0)
           .start() if escs else None)
    if protocol == "dronecan":
        from marine_sim.backends.dronecan_codec import DroneCanCodec
        chans = hardware("dronecan", rate, channel).thrusters
        frames = DroneCanCodec(chans).encode([1000] * 8)
    else:
        from marine_sim.backends.vesc_codec import command_message
        frames = [command_message(0, 10 + i, 30000) for i in range(8)]
    def send_frames(_k):
        for m in frames:
            tx.send(m)
    sent = paced(writes, rate, send_frames)
    time.sleep(0.05)
    if sim is not None:
        sim.stop()
        esc_bus.shutdown()
    notifier.stop()
    tx.shutdown()
    rx.shutdown()
    per = len(frames)
    key = per - 1 if protocol == "dronecan" else 0   # DroneCAN: the transfer's last frame
    ours = {(m.arbitration_id, bytes(m.data)) for m in frames}    # not the ESCs' replies
    arrivals = [t for t, m in rec.frames if (m.arbitration_id, bytes(m.data)) in ours][key::per]
    return np.array(arrivals[:len(sent)]) - np.array(sent[:len(arrivals)])


def fmt(lat):
    if len(lat) == 0:
        return "no samples"
    p50, p99 = np.percentile(lat * 1e3, [50, 99])
    return f"p50 {p50:6.3f} ms  p99 {p99:6.3f} ms  max {lat.max() * 1e3:6.3f} ms (n={len(lat)})"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--writes", type=int, default=200)
    p.add_argument("--rate", type=float, default=100.0, help="command_rate and write rate [Hz]")
    args = p.parse_args(argv)
    print(machine_line())
    print(f"CAN backends, 8 thrusters, virtual bus, {args.writes} writes at {args.rate:g} Hz")
    for protocol in ("dronecan", "vesc"):
        lat, rate = run_sink(protocol, args.writes, args.rate)
        base = run_baseline(protocol, args.writes, args.rate)
        beside = run_baseline(protocol, args.writes, args.rate, escs=True)
        print(f"{protocol:8s} sink     write->wire {fmt(lat)}  output {rate:6.1f} frames/s "
              f"(of {args.rate:g})")
        print(f"{protocol:8s} baseline send->wire  {fmt(base)}  (pre-encoded bus.send)")
        print(f"{protocol:8s} baseline send->wire  {fmt(beside)}  (the same beside the simulated "
              "ESCs)")
        if len(lat) and len(beside):
            gap = (np.percentile(lat, 99) - np.percentile(beside, 99)) * 1e3
            print(f"{protocol:8s} sink p99 - pre-encoded p99 beside the ESCs: {gap:+.3f} ms "
                  "(goal <= 1 ms)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
