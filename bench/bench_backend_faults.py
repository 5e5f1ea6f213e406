"""What each hardware sink puts on the wire when something goes wrong, and how fast: measured
on the wire (a recorder on python-can's virtual bus for DroneCAN with the simulated ESCs; the
ArduSub peer over UDP on 127.0.0.1 for MAVLink), each beside the bound it must keep (the
hardware file's stale_timeout / link_timeout, one output period).

* stale: the last write -> the first all-neutral command frame (bound stale_timeout);
* link loss: the ESCs' last status frame (MAVLink: the autopilot's heartbeats stopped) -> the
  first all-neutral frame (bound link_timeout);
* write error (DroneCAN): one failing send -> the longest silence on the wire around it;
* close: close() -> the last frame, and whether it was neutral (MAVLink: DISARM ACKed);
* command timeout (the runner's command_timeout with a DroneCAN sink, at real-time factor
  0.84 and 0.1): the command's arrival -> all ESCs at zero (bound command_timeout + one
  period), beside the same run with the deadline kept only at the runner's sink updates;
* ArduSub stalled mid motor test (the peer frozen 1 s, longer than link_timeout): whether the
  lost test is detected and said (motor_test_lost), and when.

Over slcan (python-can's slcan interface on a pty pair, DroneCAN ESCs that speak like real
ones: test/peers/dronecan_esc_peer.py), each beside its promise:

* garbage: bad slcan lines, lying DLCs, non-ASCII bytes and broken DroneCAN transfers between
  the ESCs' status frames: link losses (0), the longest gap between commands at the ESCs (two
  periods; beside the same run without garbage), frames the sink counted vs frames on the
  line (equal), WARN lines (0);
* persistent write errors (every send raising for 300 ms): WARN lines (1), link losses (1),
  "up again" logged after a frame went out (yes), the wire's silence (300 ms + two periods);
* an ESC outage of three link timeouts: link losses (1), WARN lines (1);
* the adapter unplugged: the time to the link lost (one period), closing neutral frames that
  went out (reported as 0 of 5);
* another node with our DroneCAN node id: ERROR lines (1) and the time to it (1 s, its
  NodeStatus period).
Run: .venv/bin/python bench/bench_backend_faults.py [--repeats 5] [--quick]
"""
from __future__ import annotations

import argparse
import logging
import random
import sys
import time
import uuid
from pathlib import Path

import can
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from peers.mavlink_peer import ArduSubPeer  # noqa: E402
from support.slcan_rig import SlcanRig, garbage  # noqa: E402
from support.timing import wait_until  # noqa: E402

from marine_sim.runtime.setpoints import setpoints_for_commands  # noqa: E402
from marine_sim.backends import make_sink  # noqa: E402
from marine_sim.backends.esc_sim import esc_sim_for_hardware  # noqa: E402
from marine_sim.backends.hardware import parse_hardware  # noqa: E402
from marine_sim.cli.bench import machine_line  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_backends import Recorder  # noqa: E402

THRUSTS = [-20, -10, -4, 2, 4, 10, 15, 20]
RATE, STALE, LINK = 50.0, 0.25, 0.5


def dronecan_rig(stale=STALE):
    channel = f"faults-{uuid.uuid4().hex}"
    hw = parse_hardware({"vehicle": "bluerov2_heavy", "backend": "can", "command_rate": RATE,
                         "stale_timeout": stale, "link_timeout": LINK,
                         "can": {"interface": "virtual", "channel": channel},
                         "thrusters": [{"name": f"t{i + 1}", "index": i} for i in range(8)]},
                        "<bench dronecan>")
    vehicle = load_vehicle(hw.vehicle_path)
    sim = esc_sim_for_hardware(hw, can.Bus(interface="virtual", channel=channel)).start()
    rec_bus = can.Bus(interface="virtual", channel=channel)
    rec = Recorder()
    notifier = can.Notifier(rec_bus, [rec], timeout=0.01)
    sink = make_sink(hw, vehicle)
    sink.open(strict=True)
    sp = setpoints_for_commands(vehicle.actuators, THRUSTS, "thrust")
    return hw, sink, sim, rec, (notifier, rec_bus), sp


def commands(rec, hw, since):
    """(time, neutral?) of each of our RawCommand frames (the transfer's last frame)."""
    with rec.lock:
        frames = [(t, m) for t, m in rec.frames if t >= since]
    out = []
    for t, m in frames:
        if (m.arbitration_id >> 8) & 0xFFFF == 1030 and m.arbitration_id & 0x7F == \
                hw.can.node_id and m.data[-1] & 0x40:
            out.append((t, None))
    return out, frames


def drive(sink, sp, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        sink.write(sp, 0.0)
        time.sleep(1.0 / RATE)


def neutral_after(sim, since, timeout=3.0):
    """The time the simulated ESCs first hold all-zero commands after ``since``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if sim.last_values and all(v == 0 for v in sim.last_values.values()):
            return time.monotonic()
        time.sleep(0.0005)
    return float("nan")


def dronecan_faults(repeats):
    out = {"stale": [], "link": [], "write_gap": [], "close": []}
    for _ in range(repeats):
        hw, sink, sim, rec, keep, sp = dronecan_rig()
        try:
            sink.arm(True)
            time.sleep(0.3)
            drive(sink, sp, 0.3)
            t_last = sink._latest_t
            out["stale"].append(neutral_after(sim, t_last) - t_last)
            drive(sink, sp, 0.3)
            sim.replying = False
            with rec.lock:
                n0 = len(rec.frames)
            t_off = time.monotonic()
            while time.monotonic() < t_off + LINK + 0.3:
                sink.write(sp, 0.0)
                time.sleep(1.0 / RATE)
            with rec.lock:
                frames = list(rec.frames[:n0 + 10_000])
            ours = lambda m: (m.arbitration_id & 0x7F) == hw.can.node_id   # noqa: E731
            last_status = max(t for t, m in frames if not ours(m))
            zero = [t for t, m in frames if ours(m) and t > last_status
                    and (m.arbitration_id >> 8) & 0xFFFF == 1030 and m.data[-1] & 0x40
                    and all(b == 0 for b in m.data[:-1])]
            out["link"].append(zero[0] - last_status if zero else float("nan"))
            sim.replying = True
            time.sleep(0.5)
            drive(sink, sp, 0.2)
            bus = sink._bus
            real, fail = bus.send, [1]

            def failing(msg, timeout=None):
                if fail[0]:
                    fail[0] = 0
                    raise can.CanOperationError("injected")
                return real(msg, timeout=timeout)
            bus.send = failing
            t0 = time.monotonic()
            drive(sink, sp, 0.5)
            cmds, _f = commands(rec, hw, t0 - 0.1)
            out["write_gap"].append(float(np.max(np.diff([t for t, _ in cmds]))))
            t_close = time.monotonic()
            sink.close()
            cmds, _f = commands(rec, hw, t_close)
            out["close"].append((cmds[-1][0] - t_close) if cmds else float("nan"))
        finally:
            sink.close()
            sim.stop()
            keep[0].stop()
            keep[1].shutdown()
    return out


def mavlink_rig(vehicle, output):
    """(ArduSub peer, its sink, armed, and 1600 us setpoints on all eight thrusters)."""
    from marine_sim.runtime.sink import Setpoints
    peer = ArduSubPeer().start()
    hw = parse_hardware({"vehicle": "bluerov2_heavy", "backend": "mavlink",
                         "command_rate": RATE, "stale_timeout": STALE,
                         "link_timeout": LINK, "mavlink": {
                             "connection": f"udpout:127.0.0.1:{peer.port}",
                             "output": output, "heartbeat_rate": 5},
                         "thrusters": [{"name": f"t{k}", "servo": k, "command": "pwm"}
                                       for k in range(1, 9)]}, "<bench mavlink>")
    sink = make_sink(hw, vehicle)
    sink.open()
    z = np.zeros(8)
    # 1600 us: ESC output 0.25 of the vehicle's 1100-1900 us window
    sp = Setpoints(z, z, z, z, np.full(8, 1600.0), np.full(8, 0.25), z, armed=True)
    end = time.monotonic() + 3
    while sink.health()["link"] != "up" and time.monotonic() < end:
        time.sleep(0.01)
    sink.arm(True)
    return peer, sink, sp


def mavlink_faults(repeats):
    out = {"stale": [], "link": [], "disarm_ack": []}
    vehicle = load_vehicle("bluerov2_heavy")
    for _ in range(repeats):
        peer, sink, sp = mavlink_rig(vehicle, "rc_override")
        try:
            drive(sink, sp, 0.3)
            t_last = sink._latest_t
            end = time.monotonic() + 3
            while peer.servo[:8] != [1500] * 8 and time.monotonic() < end:
                time.sleep(0.0005)
            out["stale"].append(time.monotonic() - t_last)
            sink.arm(True)
            drive(sink, sp, 0.3)
            peer.heartbeat_enabled = False
            t_off = time.monotonic()
            while peer.servo[:8] != [1500] * 8 and time.monotonic() < t_off + 3:
                sink.write(sp, 0.0)
                time.sleep(0.001)
            out["link"].append(time.monotonic() - t_off)
            peer.heartbeat_enabled = True
            end = time.monotonic() + 5
            while sink.health()["link"] != "up" and time.monotonic() < end:
                time.sleep(0.01)
            sink.arm(True)
            drive(sink, sp, 0.2)
            sink.close()
            out["disarm_ack"].append(sink.disarm_ack == "MAV_RESULT_ACCEPTED"
                                       and not peer.armed)
        finally:
            sink.close()
            peer.stop()
    return out


class Lines(logging.Handler):
    """The sink's log records while a fault runs."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.records = []

    def emit(self, record):
        self.records.append(record)

    def count(self, level, text=""):
        return sum(r.levelno == level and text in r.getMessage() for r in self.records)


def logged(fn):
    log = logging.getLogger("marine_sim.backends")
    lines, level = Lines(), log.level
    log.addHandler(lines)
    log.setLevel(logging.INFO)
    try:
        return fn(lines)
    finally:
        log.removeHandler(lines)
        log.setLevel(level)


def wait(cond, timeout):
    return wait_until(cond, timeout, step=0.002)


def slcan_garbage(n_lines):
    rig = SlcanRig()
    try:
        rig.arm_and_drive()

        def run(lines_log):
            lines, _malformed = garbage(random.Random(23), n_lines)
            # the baseline: the same time driving without garbage, same rig, same run
            t_base = time.monotonic()
            time.sleep(len(lines) / 20 * 0.01 + 0.2)
            base = float(np.diff([c[0] for c in rig.ours(t_base)]).max())
            t0 = time.monotonic()
            for k in range(0, len(lines), 20):      # ~2,000 lines/s
                rig.peer.write_raw(lines[k:k + 20])
                time.sleep(0.01)
            time.sleep(0.2)
            cmds = rig.ours(t0)
            rig.peer.replying = False
            sent = rig.peer.frames_sent + rig.peer.raw_lines
            wait(lambda: int(rig.sink.health()["rx_frames"]) >= sent, 10.0)
            h = rig.sink.health()
            gaps = np.diff([c[0] for c in cmds])
            return dict(losses=int(h.get("link_losses", 0)), gap=float(gaps.max()), base=base,
                        driven=rig.driven(cmds), counted=int(h["rx_frames"]), sent=sent,
                        warns=lines_log.count(logging.WARNING), lines=len(lines))
        return logged(run)
    finally:
        rig.close()


def slcan_write_errors(seconds=0.3):
    from marine_sim.backends.can_sink import tolerant_slcan_bus

    rig = SlcanRig()
    cls = tolerant_slcan_bus()
    real = cls.send
    window = {"end": -np.inf, "first_ok": None}

    def send(self, msg, timeout=None):
        now = time.monotonic()
        if now < window["end"]:
            raise can.CanOperationError("Could not write to serial device (injected)")
        real(self, msg, timeout=timeout)
        if window["first_ok"] is None and window["end"] > 0:
            window["first_ok"] = time.time()
    cls.send = send
    try:
        rig.arm_and_drive()

        def run(lines_log):
            t0 = time.monotonic()
            window["end"] = t0 + seconds
            wait(lambda: rig.sink.health()["link"] == "up" and rig.driven(
                rig.ours(time.monotonic() - 0.1)[-1:]) and time.monotonic() > window["end"],
                 10.0)
            time.sleep(0.1)
            cmds = rig.ours(t0 - 0.2)
            ups = [r for r in lines_log.records if "up again" in r.getMessage()]
            return dict(warns=lines_log.count(logging.WARNING),
                        losses=int(rig.sink.health().get("link_losses", 0)),
                        up_after=bool(ups) and all(r.created >= window["first_ok"] for r in ups),
                        ups=len(ups), gap=float(np.diff([c[0] for c in cmds]).max()))
        return logged(run)
    finally:
        cls.send = real
        rig.close()


def slcan_outage():
    rig = SlcanRig()
    try:
        rig.arm_and_drive()

        def run(lines_log):
            rig.peer.replying = False
            time.sleep(3 * rig.hw.link_timeout)        # several reopen attempts
            rig.peer.replying = True
            wait(lambda: rig.sink.health()["link"] == "up", 10.0)
            return dict(losses=int(rig.sink.health().get("link_losses", 0)),
                        warns=lines_log.count(logging.WARNING), link=rig.hw.link_timeout)
        return logged(run)
    finally:
        rig.close()


def slcan_unplugged():
    rig = SlcanRig()
    try:
        rig.arm_and_drive()
        rig.wire.unplug(0)
        t0 = time.monotonic()
        wait(lambda: rig.sink.health()["link"] != "up", 5.0)
        lost = time.monotonic() - t0
        rig.driving.clear()
        rig.sink.close()
        return dict(lost=lost, close=rig.sink.health()["close_neutral"])
    finally:
        rig.close()


def slcan_node_id_conflict():
    rig = SlcanRig()
    try:
        rig.up()

        def run(lines_log):
            t0 = time.monotonic()
            rig.peer.extra_node_ids = [rig.hw.can.node_id]
            wait(lambda: rig.sink.health()["conflict"], 5.0)
            t = time.monotonic() - t0
            time.sleep(2.1)
            return dict(after=t, errors=lines_log.count(logging.ERROR))
        return logged(run)
    finally:
        rig.close()


def slcan_faults(repeats, n_lines):
    out = {"garbage": [], "write": [], "outage": [], "unplug": [], "conflict": []}
    for _ in range(repeats):
        out["garbage"].append(slcan_garbage(n_lines))
        out["write"].append(slcan_write_errors())
        out["outage"].append(slcan_outage())
        out["unplug"].append(slcan_unplugged())
        out["conflict"].append(slcan_node_id_conflict())
    return out


def span(rows, key, scale=1.0, fmt="{:.0f}"):
    v = [r[key] * scale for r in rows]
    return (fmt.format(min(v)) + "-" + fmt.format(max(v))) if min(v) != max(v) \
        else fmt.format(v[0])


TIMEOUT = 0.3            # [s] the runner's command_timeout in the command-timeout runs


def command_timeout_faults(repeats, rtf, deadline=True):
    """Delays [s] from a command's arrival at the runner to all-zero at the simulated ESCs.
    ``deadline`` False: the setpoints carry no wall deadline (the timeout applied only at the
    runner's sink updates, as before the sink kept it): the baseline."""
    import threading

    import marine_sim.runtime.runner as runner_mod
    from marine_sim.runtime.runner import Runner, RunnerConfig

    real = runner_mod.setpoints_for_commands
    if not deadline:
        runner_mod.setpoints_for_commands = lambda *a, **kw: real(*a, **{**kw, "expires": None})
    out = []
    try:
        for _ in range(repeats):
            hw, sink, sim, _rec, keep, _sp = dronecan_rig(stale=2.0)
            runner = Runner(load_vehicle(hw.vehicle_path), RunnerConfig(
                rate=100.0, integration_step=0.01, command_timeout=TIMEOUT,
                real_time_factor=rtf, events={"sink": 2}), sink)
            th = threading.Thread(target=runner.run, daemon=True)
            try:
                sink.arm(True)
                th.start()
                while runner.k < 10:
                    time.sleep(0.001)
                runner.submit_thrusters([10.0] * 8)
                arrived = float(runner.inputs.thrusters.wall.max())
                values = lambda: [sim.last_values.get(i, 0) for i in range(8)]  # noqa: E731
                end = arrived + 3.0
                while not all(v != 0 for v in values()) and time.monotonic() < arrived + TIMEOUT:
                    time.sleep(0.0005)
                if not all(v != 0 for v in values()):
                    out.append(float("nan"))   # the runner's first update came after the deadline
                    continue
                while not all(v == 0 for v in values()) and time.monotonic() < end:
                    time.sleep(0.0005)
                out.append(time.monotonic() - arrived)
            finally:
                runner.stop()
                th.join(5.0)
                sink.close()
                sim.stop()
                keep[0].stop()
                keep[1].shutdown()
    finally:
        runner_mod.setpoints_for_commands = real
    return out


def motor_test_stall(repeats, stall=1.0):
    """(detected, seconds from the stall's start to motor_test_lost) per repeat: ArduSub (the
    peer) frozen ``stall`` s mid motor test, link_timeout LINK."""
    vehicle = load_vehicle("bluerov2_heavy")
    out = []
    for _ in range(repeats):
        peer, sink, sp = mavlink_rig(vehicle, "motor_test")
        try:
            drive(sink, sp, 0.5)
            t0 = time.monotonic()
            peer.stall(stall)
            while not sink.motor_test_lost and time.monotonic() < t0 + stall + 3:
                sink.write(sp, 0.0)
                time.sleep(1.0 / RATE)
            out.append((bool(sink.motor_test_lost) and not sink.armed,
                        time.monotonic() - t0))
        finally:
            sink.close()
            peer.stop()
    return out


def ms(values):
    v = np.array(values, float) * 1e3
    return f"max {np.nanmax(v):6.1f} ms (median {np.nanmedian(v):6.1f})"


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--quick", action="store_true", help="the slcan faults only, 2 repeats, "
                                                         "2,000 garbage lines")
    a = p.parse_args(argv)
    print(machine_line())
    n_lines = 2000 if a.quick else 20_000
    s = slcan_faults(2 if a.quick else a.repeats, n_lines)
    g, w, o, u, c = (s[k] for k in ("garbage", "write", "outage", "unplug", "conflict"))
    period = 1e3 / RATE
    print(f"slcan faults ({len(g)} repeats; DroneCAN ESC peer over a pty pair, {RATE:.0f} Hz, "
          f"link_timeout 500 ms x the machine's load factor = {o[0]['link'] * 1e3:.0f} ms)")
    print(f"slcan garbage, {n_lines:,} lines    link losses {span(g, 'losses')} (promise 0); "
          f"longest command gap {span(g, 'gap', 1e3)} ms (promise {2 * period:.0f} ms; "
          f"without garbage, same run: {span(g, 'base', 1e3)} ms); "
          f"commands all the setpoints: {all(r['driven'] for r in g)}; frames counted = on the "
          f"line: {all(r['counted'] == r['sent'] for r in g)}; WARN lines {span(g, 'warns')} "
          "(promise 0)")
    print(f"slcan sends failing 300 ms         WARN lines {span(w, 'warns')} (promise 1); link "
          f"losses {span(w, 'losses')} (1); 'up again' {span(w, 'ups')} x, after a frame went "
          f"out: {all(r['up_after'] for r in w)}; silence {span(w, 'gap', 1e3)} ms (promise "
          f"300 + {2 * period:.0f} ms)")
    print(f"slcan ESCs silent 3 link_timeouts  link losses {span(o, 'losses')} (promise 1); WARN "
          f"lines {span(o, 'warns')} (promise 1)")
    print(f"slcan adapter unplugged            link lost after {span(u, 'lost', 1e3)} ms "
          f"(promise one period, {period:.0f} ms); closing neutral frames out: "
          f"{', '.join(sorted({r['close'] for r in u}))} (reported, exit 1 in thruster-test)")
    print(f"slcan NodeStatus with our node id  ERROR lines {span(c, 'errors')} (promise 1) "
          f"after {span(c, 'after', 1e3)} ms (promise 1000 ms: its NodeStatus period)")
    if a.quick:
        return
    print(f"backend faults, {a.repeats} repeats; bounds from the hardware file: stale_timeout "
          f"{STALE * 1e3:.0f} ms, link_timeout {LINK * 1e3:.0f} ms, period {1e3 / RATE:.0f} ms")
    d = dronecan_faults(a.repeats)
    print(f"DroneCAN stale -> neutral at the ESCs   {ms(d['stale'])}   bound {STALE * 1e3:.0f} ms"
          " + one period")
    print(f"DroneCAN last ESC status -> neutral     {ms(d['link'])}   bound {LINK * 1e3:.0f} ms")
    print(f"DroneCAN write error: longest silence   {ms(d['write_gap'])}   period "
          f"{1e3 / RATE:.0f} ms")
    print(f"DroneCAN close() -> last (neutral) frame {ms(d['close'])}")
    m = mavlink_faults(a.repeats)
    print(f"MAVLink stale -> all outputs 1500 us    {ms(m['stale'])}   bound {STALE * 1e3:.0f} ms"
          " + one period")
    print(f"MAVLink heartbeats stop -> outputs 1500 {ms(m['link'])}   bound {LINK * 1e3:.0f} ms"
          " + one heartbeat period (200 ms)")
    print(f"MAVLink close: DISARM acknowledged and the autopilot disarmed in "
          f"{sum(m['disarm_ack'])} of {len(m['disarm_ack'])}")
    for rtf in (0.84, 0.1):
        new = command_timeout_faults(a.repeats, rtf)
        old = command_timeout_faults(a.repeats, rtf, deadline=False)
        print(f"command timeout {TIMEOUT * 1e3:.0f} ms at rtf {rtf:4.2f} -> ESCs at zero "
              f"{ms(new)}   bound {(TIMEOUT + 1 / RATE) * 1e3:.0f} ms (timeout + one period);"
              f" deadline only at the runner's updates: {ms(old)}")
    st = motor_test_stall(a.repeats)
    print(f"ArduSub frozen 1 s mid motor test: lost test detected and arm dropped in "
          f"{sum(d for d, _t in st)} of {len(st)}, {ms([t for _d, t in st])} after the freeze "
          f"began   bound link_timeout {LINK * 1e3:.0f} ms + one period")


if __name__ == "__main__":
    main()
