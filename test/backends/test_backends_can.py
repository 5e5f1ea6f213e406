"""CAN backends on python-can's in-process ``virtual`` bus: the sink, a simulated ESC peer and
a recorder share one channel. Commands are decoded independently (dronecan's own
Transfer.from_frames for DroneCAN, struct for VESC) and compared with the backward chain and
the protocol scales as the protocols define them (RawCommand and SET_DUTY carry the ESC's
duty, motor voltage / supply, at the DSDL's int14 full scale and x 1e5; SET_RPM = rpm x pole
pairs, SET_CURRENT = A x 1e3)."""
from __future__ import annotations

import dataclasses
import math
import struct
import textwrap
import threading
import time
import uuid

import can
import numpy as np
import pytest

dronecan = pytest.importorskip("dronecan")
from dronecan import transport  # noqa: E402

from marine_sim.runtime.setpoints import setpoints_for_commands  # noqa: E402
from marine_sim.backends import make_sink  # noqa: E402
from marine_sim.backends.esc_sim import esc_sim_for_hardware  # noqa: E402
from marine_sim.backends.hardware import load_hardware  # noqa: E402
from marine_sim.backends.output_schedule import FRESH_MIN_GAP, REFRESH_AFTER_FRESH  # noqa: E402
from marine_sim.errors import HardwareFileError  # noqa: E402
from marine_sim.vehicle.file import config_dir, load_vehicle  # noqa: E402
from support.timing import LatenessProbe, slack, time_factor_now, wait_until  # noqa: E402

RAW_COMMAND_DTID = 1030
SLACK = 0.015        # [s] scheduling slack on a quiet 2-core machine (support.timing.slack)

VESC_YAML = """\
vehicle: bluerov2_heavy
backend: can
command_rate: 50
stale_timeout: 0.25
link_timeout: 0.3
can: {interface: virtual, channel: x, protocol: vesc}
thrusters:
"""


class Recorder(can.Listener):
    """Every frame on the channel with its monotonic arrival time."""

    def __init__(self):
        self.frames: list[tuple[float, can.Message]] = []
        self.lock = threading.Lock()

    def on_message_received(self, msg):
        with self.lock:
            self.frames.append((time.monotonic(), msg))

    def on_error(self, exc):
        raise AssertionError(f"recorder failed: {exc}")

    def snapshot(self):
        with self.lock:
            return list(self.frames)


def raw_commands(frames, node_id):
    """(time of the last frame, cmd list) for every complete RawCommand transfer of node_id."""
    out, pending = [], []
    for t, m in frames:
        if (m.arbitration_id >> 8) & 0xFFFF != RAW_COMMAND_DTID or m.arbitration_id & 0x7F \
                != node_id:
            continue
        tail = m.data[-1]
        if tail & 0x80:
            pending = []
        pending.append(transport.Frame(m.arbitration_id, m.data))
        if tail & 0x40:
            tr = transport.Transfer()
            tr.from_frames(pending)
            out.append((t, [int(v) for v in tr.payload.cmd]))
    return out


def vesc_commands(frames, controllers):
    """(time, [value per controller]) per cycle: one SET_* frame per controller, in order. A
    window that opens mid-cycle drops that first, partial cycle (its earlier frames fell before
    the window); a later partial cycle is kept, its missing controllers None."""
    out, cycle, first = [], {}, True
    for t, m in frames:
        command, controller = m.arbitration_id >> 8, m.arbitration_id & 0xFF
        if not m.is_extended_id or m.is_remote_frame or len(m.data) != 4:
            continue
        if command not in (0, 1, 3) or controller not in controllers:
            continue
        cycle[controller] = (command, struct.unpack(">i", bytes(m.data))[0])
        if controller == controllers[-1]:
            if not (first and len(cycle) < len(controllers)):
                out.append((t, [cycle.get(c, (None, None))[1] for c in controllers]))
            cycle, first = {}, False
    return out


class Rig:
    """Sink + simulated ESCs + recorder on one fresh virtual channel."""

    def __init__(self, hw):
        channel = f"test-{uuid.uuid4().hex}"
        # the simulated ESCs and the writing test thread share this process: on a loaded
        # machine their frames come late, so the timeouts stretch with the load (1 on a quiet
        # machine) and every bound below is read back from self.hw
        f = time_factor_now()
        self.hw = dataclasses.replace(hw, can=dataclasses.replace(
            hw.can, interface="virtual", channel=channel), link_timeout=hw.link_timeout * f,
            stale_timeout=hw.stale_timeout * f)
        self.vehicle = load_vehicle(self.hw.vehicle_path)
        self.act = self.vehicle.actuators
        self.sim_bus = can.Bus(interface="virtual", channel=channel)
        self.rec_bus = can.Bus(interface="virtual", channel=channel)
        self.recorder = Recorder()
        self.notifier = can.Notifier(self.rec_bus, [self.recorder], timeout=0.01)
        self.sim = esc_sim_for_hardware(self.hw, self.sim_bus, max_rpm=3900.0).start()
        self.sink = make_sink(self.hw, self.vehicle)
        self.sink.open(strict=True)
        self.ids = [ch.index for ch in self.hw.thrusters]

    def commands(self, since=-math.inf):
        frames = [(t, m) for t, m in self.recorder.snapshot() if t >= since]
        if self.hw.can.protocol == "dronecan":
            return raw_commands(frames, self.hw.can.node_id)
        return vesc_commands(frames, self.ids)

    def wire_of(self, cmd):
        """The configured channels' values out of one decoded command."""
        if self.hw.can.protocol == "dronecan":
            return [cmd[i] for i in self.ids]
        return cmd

    def write_for(self, sp, seconds):
        """Write ``sp`` every 1/command_rate for ``seconds``; the times of the writes."""
        end, times = time.monotonic() + seconds, []
        while time.monotonic() < end:
            times.append(time.monotonic())
            self.sink.write(sp, 0.0)
            time.sleep(1.0 / self.hw.command_rate)
        return times

    def drive_until(self, sp, cond, timeout, what=""):
        """Write ``sp`` at the command rate until ``cond()`` holds; fails after ``timeout`` s
        on a quiet machine (stretched by the load): a loaded machine takes longer, not fails."""
        end = time.monotonic() + slack(timeout)
        while not cond():
            assert time.monotonic() < end, f"{what}: {self.sink.health()}"
            self.sink.write(sp, 0.0)
            time.sleep(1.0 / self.hw.command_rate)

    def wait_commands(self, cond, since=-math.inf, timeout=1.0, what=""):
        """The decoded commands since ``since`` once ``cond(commands)`` holds (at most
        ``slack(timeout)`` s; the recorder's thread may run late on a loaded machine)."""
        assert wait_until(lambda: cond(self.commands(since)), slack(timeout)), \
            f"{what}: {self.commands(since)[-3:]}"
        return self.commands(since)

    def silence(self) -> float:
        """The ESCs fall silent; returns once their last Status is on the bus, with when it
        went out [monotonic s]."""
        steps = self.sim.steps
        self.sim.replying = False
        assert wait_until(lambda: self.sim.steps >= steps + 2, slack(2.0)), "ESCs silent"
        return self.sim.last_status

    def wait_link(self, timeout=2.0):
        wait_until(lambda: self.sink.health()["link"] == "up", slack(timeout))
        assert self.sink.health()["link"] == "up", self.sink.health()

    def close(self):
        self.sink.close()
        self.sim.stop()
        self.notifier.stop()
        for bus in (self.sim_bus, self.rec_bus):
            bus.shutdown()


def vesc_hw(tmp_path, command="duty", extra=""):
    lines = [f"  - {{name: t{i + 1}, index: {10 + i}, command: {command}{extra}}}"
             for i in range(8)]
    path = tmp_path / "vesc8.yaml"
    path.write_text(VESC_YAML + "\n".join(lines) + "\n")
    return load_hardware(path)


def dronecan_hw(reversed_t3=True):
    hw = load_hardware("bluerov2_heavy_dronecan")
    chans = tuple(dataclasses.replace(ch, reversed=(ch.name == "t3" and reversed_t3))
                  for ch in hw.thrusters)
    return dataclasses.replace(hw, thrusters=chans, link_timeout=0.3)


@pytest.fixture(params=["dronecan", "vesc"])
def rig(request, tmp_path):
    hw = dronecan_hw() if request.param == "dronecan" else vesc_hw(tmp_path)
    r = Rig(hw)
    yield r
    r.close()


THRUSTS = [-20.0, -10.0, -4.0, 0.0, 4.0, 10.0, 15.0, 20.0]


# full scale from the protocols' own definitions, not from marine_sim: RawCommand.cmd's int14
# range in dronecan's DSDL, SET_DUTY's duty x 100000 in the VESC firmware (comm_can.c
# comm_can_set_duty)
RAW_FULL_SCALE = dronecan.uavcan.equipment.esc.RawCommand.fields[0].type.value_type \
    .value_range[1]
VESC_DUTY_SCALE = 100_000


def expected_wire(rig, sp):
    """What an ESC must be told: its duty is the motor voltage over its supply (the vehicle
    file's ESC), in the protocol's full scale, sign flipped where reversed."""
    out = []
    for ch in rig.hw.thrusters:
        i = rig.act.thruster_names.index(ch.name)
        duty = sp.voltage[i] / rig.act.thrusters[i].esc.supply_voltage
        sign = -1 if ch.reversed else 1
        scale = RAW_FULL_SCALE if rig.hw.can.protocol == "dronecan" else VESC_DUTY_SCALE
        out.append(round(sign * duty * scale))
    return out


# ---------------------------------------------------------------------------- tests
def test_encoded_values_match_the_backward_chain(rig):
    sp = setpoints_for_commands(rig.act, THRUSTS, "thrust")
    rig.sink.arm(True)
    rig.wait_link()
    want = expected_wire(rig, sp)
    assert any(v != 0 for v in want)
    t0 = time.monotonic()       # decode only what came since (the recorder grows)
    rig.drive_until(sp, lambda: any(rig.wire_of(c) == want for _t, c in rig.commands(t0)), 0.3,
                    "the setpoints on the bus")
    rig.write_for(sp, 0.1)
    assert rig.wire_of(rig.commands()[-1][1]) == want        # and they stay there


def test_dronecan_frame_id_and_array_index():
    r = Rig(dronecan_hw(reversed_t3=False))
    try:
        r.sink.arm(True)
        r.wait_link()
        sp = setpoints_for_commands(r.act, THRUSTS, "thrust")
        t0 = time.monotonic()       # decode only what came since (the recorder grows)
        r.drive_until(sp, lambda: any(c[0] != 0 for _t, c in r.commands(t0)), 0.2,
                      "a driven RawCommand")
        frames = [m for _t, m in r.recorder.snapshot()
                  if (m.arbitration_id >> 8) & 0xFFFF == RAW_COMMAND_DTID]
        m = frames[-1]
        assert m.is_extended_id and not m.arbitration_id & 0x80       # message frame
        assert m.arbitration_id & 0x7F == r.hw.can.node_id
        _t, cmd = r.commands()[-1]
        assert len(cmd) == 8                                           # indices 0..7
        assert cmd[0] < 0 < cmd[7] and cmd[3] == 0                     # index = position
    finally:
        r.close()


def assert_one_command_per_period(rig, cmds, probe):
    """Refreshes on their absolute schedule: never two periods' worth in one (no catching up
    in a burst), no gap longer than a period and the wake and the arrival late by what a
    thread of this machine was measured to be; and where no wake was a period late (none
    re-based the schedule), one per period over the span, within 10 % or the lateness of
    its two ends. A sink at half or twice the rate fails unless the machine was measured
    that slow."""
    times = [t for t, _c in cmds]
    span, period = times[-1] - times[0], 1.0 / rig.hw.command_rate
    late = probe.allowance(SLACK)
    assert (len(times) - 1) * period <= span + late + period, (len(times), span, probe.worst)
    assert max(np.diff(times)) <= period + 2 * late, (max(np.diff(times)), probe.worst)
    if probe.worst < period:
        allowed = max(0.1 * span, 2 * late)
        assert abs((len(times) - 1) * period - span) <= allowed, (len(times), span, probe.worst)


def test_one_command_per_setpoint_written_at_the_command_rate(rig):
    """Fed a new setpoint every 1/command_rate, the sink sends each at once, in order, and
    refreshes only where the next one is 1.5 periods late (a refresh is sent at least that
    long after the write it repeats, and before the next write's command arrives: counted
    from the test's own times, so a loaded machine changes the count allowed, not the
    rule). Every setpoint reaches the wire where no thread of the machine was measured to
    wake half a period late (a later one may replace one the sink had not yet sent)."""
    rig.sink.arm(True)
    rig.wait_link()
    sps = [setpoints_for_commands(rig.act, [2.0 + 0.3 * k] * 8, "thrust") for k in range(50)]
    wanted = [tuple(expected_wire(rig, sp)) for sp in sps]
    assert len(set(wanted)) == len(wanted)
    t0 = time.monotonic()       # decode only what came since (the recorder grows)
    rig.drive_until(sps[0], lambda: any(tuple(rig.wire_of(c)) == wanted[0]
                                        for _t, c in rig.commands(t0)), 0.3, "the first setpoint")
    period = 1.0 / rig.hw.command_rate
    writes = []
    with LatenessProbe() as probe:
        for sp in sps[1:]:
            writes.append(time.monotonic())
            rig.sink.write(sp, 0.0)
            time.sleep(period)
        rig.wait_commands(lambda cs: any(tuple(rig.wire_of(c)) == wanted[-1] for _t, c in cs),
                          since=writes[-1], what="the last setpoint")
    cmds = [(t, wanted.index(tuple(rig.wire_of(c)))) for t, c in rig.commands(since=writes[0])]
    ks = [k for _t, k in cmds if k >= 1]              # a written one, nothing else ...
    assert ks == sorted(ks) and ks[-1] == len(sps) - 1, ks          # ... in order
    first = {k: t for t, k in reversed(cmds)}           # the first arrival of each
    for k in sorted(set(ks))[:-1]:
        nxt = min(j for j in first if j > k)
        refreshes = ks.count(k) - 1
        allowed = math.ceil(max(0.0, first[nxt] - writes[k - 1] - REFRESH_AFTER_FRESH *
                                period) / period)
        assert refreshes <= allowed, (k, refreshes, allowed)
    if probe.worst < FRESH_MIN_GAP * period:
        assert sorted(set(ks)) == list(range(1, len(sps))), (sorted(set(ks)), probe.worst)


def test_neutral_refreshed_at_the_command_rate_without_new_setpoints(rig):
    rig.sink.arm(True)
    rig.wait_link()
    rig.sink.write(setpoints_for_commands(rig.act, [5.0] * 8, "thrust"), 0.0)
    assert wait_until(lambda: rig.sink.health()["neutral_reason"] == "stale",
                      rig.hw.stale_timeout + slack(1.0)), rig.sink.health()
    with LatenessProbe() as probe:
        t0 = time.monotonic() + 1.0 / rig.hw.command_rate    # after the cycle that saw it
        time.sleep(0.6 + 1.0 / rig.hw.command_rate)
        cmds = rig.wait_commands(lambda c: len(c) >= 2, since=t0, what="refreshes")
    assert all(v == 0 for _t, c in cmds for v in rig.wire_of(c))     # neutral, refreshed
    assert_one_command_per_period(rig, cmds, probe)


def test_nothing_but_neutral_before_arm(rig):
    sp = setpoints_for_commands(rig.act, THRUSTS, "thrust")
    rig.wait_link()
    rig.drive_until(sp, lambda: len(rig.commands()) >= 10, 0.4, "ten commands")
    before = rig.commands()
    assert all(v == 0 for _t, c in before for v in rig.wire_of(c))
    assert rig.sink.health()["neutral_reason"] == "disarmed"
    rig.sink.arm(True)
    t_arm = time.monotonic()
    rig.drive_until(sp, lambda: any(v != 0 for _t, c in rig.commands(since=t_arm)
                                    for v in rig.wire_of(c)), 0.2, "driven once armed")
    with LatenessProbe() as probe:
        rig.sink.arm(False)
        t_disarm = time.monotonic()
        # five refreshes after the disarm's cycle (a period, late by what the machine measures)
        rig.wait_commands(lambda c: len(c) >= 6, since=t_disarm, what="refreshes after disarm")
    settle = 1.0 / rig.hw.command_rate + probe.allowance(SLACK)
    after = rig.wait_commands(lambda c: len(c) >= 5, since=t_disarm + settle,
                              what="refreshes after disarm")
    assert all(v == 0 for _t, c in after for v in rig.wire_of(c))


def test_neutral_within_stale_timeout_plus_one_period(rig):
    rig.sink.arm(True)
    rig.wait_link()
    rig.write_for(setpoints_for_commands(rig.act, THRUSTS, "thrust"), 0.3)
    with LatenessProbe() as probe:
        t_last = rig.sink._latest_t
        neutral = lambda c: all(v == 0 for v in rig.wire_of(c))      # noqa: E731
        rig.wait_commands(lambda cs: any(neutral(c) for _t, c in cs), since=t_last,
                          timeout=rig.hw.stale_timeout + 1.0, what="neutral")
        time.sleep(0.1)
    cmds = rig.commands(since=t_last)
    first_neutral = next(t for t, c in cmds if neutral(c))
    assert first_neutral - t_last <= rig.hw.stale_timeout + 1 / rig.hw.command_rate + \
        probe.allowance(SLACK), (first_neutral - t_last, probe.worst)
    assert first_neutral - t_last >= rig.hw.stale_timeout - slack(SLACK)
    assert all(v == 0 for t, c in cmds if t >= first_neutral for v in rig.wire_of(c))
    assert rig.sink.health()["neutral_reason"] == "stale"


def test_link_loss_gives_neutral_and_recovers(rig):
    sp = setpoints_for_commands(rig.act, THRUSTS, "thrust")
    rig.sink.arm(True)
    rig.wait_link()
    rig.write_for(sp, 0.2)
    with LatenessProbe() as probe:
        t_lost = rig.silence()
        rig.drive_until(sp, lambda: rig.sink.health()["link"] in ("lost", "reconnecting"),
                        rig.hw.link_timeout + 0.2, "link lost")
        health = rig.sink.health()
        assert health["ok"] == "false" and int(health["link_losses"]) >= 1, health
        rig.write_for(sp, 0.2)
    late = rig.wait_commands(lambda c: len(c) >= 2, since=t_lost + rig.hw.link_timeout + 1 /
                             rig.hw.command_rate + probe.allowance(SLACK), what="after the loss")
    assert all(v == 0 for _t, c in late for v in rig.wire_of(c))
    rig.sim.replying = True               # the ESCs come back: reopened, driving again
    t_back = time.monotonic()
    rig.drive_until(sp, lambda: rig.sink.health()["link"] == "up" and any(
        v != 0 for _t, c in rig.commands(since=t_back) for v in rig.wire_of(c)), 1.0,
        "driving again")
    assert int(rig.sink.health()["opens"]) >= 2


def ours(rig, m) -> bool:
    """A frame the sink sent (its DroneCAN node id; a VESC SET_DUTY/CURRENT/RPM)."""
    if rig.hw.can.protocol == "dronecan":
        return (m.arbitration_id & 0x7F) == rig.hw.can.node_id
    return (m.arbitration_id >> 8) in (0, 1, 3)


def test_link_loss_neutral_is_on_time(rig):
    """Measured from the ESCs' last status frame on the wire: neutral within link_timeout (the
    output thread wakes at the deadline; it was 0.70 s for 0.5 s, with 31 frames of thrust after
    the last status)."""
    sp = setpoints_for_commands(rig.act, THRUSTS, "thrust")
    rig.sink.arm(True)
    rig.wait_link()
    rig.write_for(sp, 0.3)
    neutral = lambda c: all(v == 0 for v in rig.wire_of(c))      # noqa: E731
    with LatenessProbe() as probe:
        rig.sim.replying = False
        t_off = time.monotonic()
        rig.drive_until(sp, lambda: any(neutral(c) for _t, c in rig.commands(since=t_off)),
                        rig.hw.link_timeout + 0.3, "neutral after the loss")
        rig.write_for(sp, 0.1)
    frames = rig.recorder.snapshot()
    last_status = max(t for t, m in frames if not ours(rig, m))
    after = rig.commands(since=last_status)
    live = [t for t, c in after if any(v != 0 for v in rig.wire_of(c))]
    first_neutral = min(t for t, c in after if neutral(c))
    # a loaded machine's sink may read that status late (its receive thread behind the
    # recorder's): the deadline runs from when the sink heard it, whichever is later
    heard = max(last_status, rig.sink._last_heard())
    assert first_neutral - heard <= rig.hw.link_timeout + 0.005 + probe.allowance(SLACK), \
        (first_neutral - last_status, heard - last_status, probe.worst)
    assert all(t < first_neutral for t in live)
    # frames of thrust after the last status: what the (possibly late) deadline allows
    allowed = (heard - last_status + rig.hw.link_timeout + probe.allowance(SLACK)) \
        * rig.hw.command_rate + 2
    assert len(live) <= allowed, (len(live), allowed)


def test_a_write_error_sends_neutral_reopens_at_once_and_warns_once(rig, caplog):
    """A send that fails (a stuck adapter): counted, one WARN, neutral tried on the same bus,
    the bus reopened at once (not after python-can slcan's 2 s settling wait) and driving
    again; the wire was silent for 2.1-2.4 s, three times right after a non-neutral frame."""
    sp = setpoints_for_commands(rig.act, THRUSTS, "thrust")
    rig.sink.arm(True)
    rig.wait_link()
    rig.write_for(sp, 0.2)
    bus = rig.sink._bus                    # fault injection at the python-can bus
    real_send, failures = bus.send, [1]

    def failing_send(msg, timeout=None):
        if failures[0] > 0 and not all(b == 0 for b in msg.data[:-1]):
            failures[0] -= 1
            raise can.CanOperationError("injected write timeout")
        return real_send(msg, timeout=timeout)
    bus.send = failing_send
    t_fault = time.monotonic()
    want = expected_wire(rig, sp)
    with caplog.at_level("WARNING", logger="marine_sim.backends"), LatenessProbe() as probe:
        rig.drive_until(sp, lambda: failures[0] == 0 and rig.sink.health()["link"] == "up"
                        and any(rig.wire_of(c) == want for _t, c in rig.commands(
                            since=time.monotonic() - 0.1)), 1.0, "driving after the fault")
        rig.write_for(sp, 0.2)
    h = rig.sink.health()
    assert failures[0] == 0 and h["tx_errors"] == "1" and "injected" in h["last_error"]
    assert h["neutral_after_tx_error"] == "1" and int(h["opens"]) == 2
    assert sum("injected" in r.getMessage() for r in caplog.records) == 1
    cmds = rig.commands(since=t_fault)
    gaps = np.diff([t for t, _c in cmds])
    # no 2 s of silence: a few periods, late by what the machine was measured to be
    assert gaps.max() < 0.3 + probe.allowance(SLACK), (gaps.max(), probe.worst)
    assert any(all(v == 0 for v in rig.wire_of(c)) for _t, c in cmds)
    assert h["link"] == "up" and any(v != 0 for v in rig.wire_of(cmds[-1][1]))


def test_slcan_reopens_without_the_settling_wait(monkeypatch):
    """The first open of a serial adapter keeps python-can's wait (an Arduino-style adapter
    resets on open); a reopen after a write error does not."""
    from marine_sim.backends import can_sink

    seen = []
    monkeypatch.setattr(can_sink.can, "Bus", lambda **kw: seen.append(kw))
    monkeypatch.setattr(can_sink, "tolerant_slcan_bus", lambda: lambda **kw: seen.append(kw))
    link = dronecan_hw().can
    can_sink.open_bus(dataclasses.replace(link, interface="slcan"), reopen=False)
    can_sink.open_bus(dataclasses.replace(link, interface="slcan"), reopen=True)
    can_sink.open_bus(dataclasses.replace(link, interface="socketcan"), reopen=True)
    assert "sleep_after_open" not in seen[0] and seen[1]["sleep_after_open"] == 0.0
    assert "sleep_after_open" not in seen[2]


def status_frames(rig, esc_id, rpm, current, voltage, temperature):
    """One ESC status as the ESC sends it, built without marine_sim: dronecan's esc.Status
    through its Transfer, or VESC STATUS 1/4/5 by the firmware's layout (comm_can.c)."""
    if rig.hw.can.protocol == "dronecan":
        st = dronecan.uavcan.equipment.esc.Status(
            error_count=0, voltage=voltage, current=current, temperature=temperature,
            rpm=int(rpm), power_rating_pct=0, esc_index=esc_id)
        tr = transport.Transfer(transfer_id=7, source_node_id=21, payload=st,
                                transfer_priority=16)
        return [can.Message(arbitration_id=f.message_id, data=bytes(f.bytes),
                            is_extended_id=True) for f in tr.to_frames()]
    pole_pairs = rig.hw.thrusters[0].pole_pairs
    return [can.Message(arbitration_id=(packet << 8) | esc_id, data=data, is_extended_id=True)
            for packet, data in (
                (9, struct.pack(">ihh", int(rpm * pole_pairs), int(current * 10), 0)),
                (16, struct.pack(">hhhh", int((temperature - 273.15) * 10), 0, 0, 0)),
                (27, struct.pack(">ih", 0, int(voltage * 10)) + bytes(2)))]


def test_implausible_reports_are_withheld_and_counted(rig):
    """A status on the bus with 99 A, 99 V, 999 K on a 30 A / 16 V T200 is no measurement:
    withheld (NaN, not the last plausible value beside a fresh age), counted per field, the
    thruster named under ``implausible``; a plausible status after it is taken."""
    rig.silence()
    ch = rig.hw.thrusters[0]
    i = rig.sink.slots[0]
    bus = can.Bus(interface="virtual", channel=rig.hw.can.channel)
    try:
        for m in status_frames(rig, ch.index, 600.0, 99.0, 99.0, 999.0):
            bus.send(m)
        # a VESC status is three frames, each taken on its own: wait for the last of them
        fields = ("implausible_current", "implausible_voltage", "implausible_temperature")

        def counted():
            h = rig.sink.health()
            return all(h.get(k) == "1" for k in fields)
        assert wait_until(counted, slack(1.0), 0.005), rig.sink.health()
        r, h = rig.sink.read(), rig.sink.health()
        assert r.speed[i] == pytest.approx(600.0 / 60.0)
        assert math.isnan(r.current[i]) and math.isnan(r.voltage[i]) and \
            math.isnan(r.temperature[i])
        assert h["implausible_current"] == h["implausible_voltage"] == "1"
        assert h["implausible"] == ch.name and h["ok"] == "false"
        for m in status_frames(rig, ch.index, 600.0, 12.0, 15.8, 310.0):
            bus.send(m)

        def measured():
            r = rig.sink.read()
            return all(math.isfinite(v[i]) for v in (r.current, r.voltage, r.temperature))
        assert wait_until(measured, slack(1.0), 0.005), rig.sink.health()
        r = rig.sink.read()
        assert (r.current[i], r.voltage[i], r.temperature[i]) == pytest.approx(
            (12.0, 15.8, 310.0), abs=0.13)          # float16 on DroneCAN
        assert rig.sink.health()["implausible"] == ""
    finally:
        bus.shutdown()


def test_a_corrupt_vesc_speed_report_never_reaches_the_hull(tmp_path):
    """A VESC STATUS frame has no CRC: random ERPM bits read as ~5e6 rev/s. The sink's one
    check withholds it (counted once, as implausible_speed); the runner, reading the sink,
    feeds the hull only the plausible report of the other thruster."""
    from marine_sim.runtime.runner import Runner, RunnerConfig

    hw = vesc_hw(tmp_path)
    channel = f"corrupt-{uuid.uuid4().hex}"
    hw = dataclasses.replace(hw, can=dataclasses.replace(hw.can, channel=channel),
                             link_timeout=60.0)
    vehicle = load_vehicle(hw.vehicle_path)
    sink = make_sink(hw, vehicle)
    # built first: its kernels may compile for a minute on a loaded machine
    r = Runner(vehicle, RunnerConfig(rate=100.0, integration_step=0.01, duration=0.1,
                                     real_time_factor=0.0, events={"odometry": 1, "sink": 1}),
               sink=sink)
    r.measured_max_age = math.inf          # the frames are sent once, below
    sink.open(strict=True)
    bus = can.Bus(interface="virtual", channel=channel)
    try:
        for controller, erpm in ((10, 2**31 - 1), (11, 7 * 600)):    # 7 pole pairs
            bus.send(can.Message(arbitration_id=(9 << 8) | controller, is_extended_id=True,
                                 data=struct.pack(">ihh", erpm, 0, 0)))
        end = time.monotonic() + slack(1.0)
        while not math.isfinite(sink.read().speed[1]) or \
                sink.health().get("implausible_speed") != "1":
            assert time.monotonic() < end, sink.health()
            time.sleep(0.005)
        r.run()
        st = r.sim.state
        assert np.all(np.isfinite(st.nu)) and st.propeller_speed[1] == pytest.approx(10.0)
        assert math.isnan(r.speed_gap[0]) and math.isfinite(r.speed_gap[1])
        assert sink.health()["implausible_speed"] == "1"            # counted once, there
    finally:
        bus.shutdown()
        sink.close()


def test_close_sends_neutral_last(rig):
    rig.sink.arm(True)
    rig.wait_link()
    sp = setpoints_for_commands(rig.act, THRUSTS, "thrust")
    t0 = time.monotonic()       # decode only what came since (the recorder grows)
    rig.drive_until(sp, lambda: any(v != 0 for _t, c in rig.commands(t0) for v in rig.wire_of(c)),
                    0.2, "driven")
    rig.sink.close()
    # the recorder's thread may take its time: wait for the last five to be neutral
    cmds = rig.wait_commands(lambda cs: len(cs) >= 5 and all(
        v == 0 for _t, c in cs[-5:] for v in rig.wire_of(c)), what="neutral last")
    assert any(v != 0 for _t, c in cmds for v in rig.wire_of(c))
    assert rig.sink.health()["link"] == "closed" and not rig.sink.alive
    rig.sink.close()                      # idempotent


def test_exception_in_encoding_gives_neutral_and_thread_survives(rig):
    sp = setpoints_for_commands(rig.act, THRUSTS, "thrust")
    rig.sink.arm(True)
    rig.wait_link()
    rig.write_for(sp, 0.2)
    real_encode = rig.sink.codec.encode

    def broken(wire):
        raise RuntimeError("injected encoder fault")
    with LatenessProbe() as probe:
        rig.sink.codec.encode = broken
        t_fault = time.monotonic()
        rig.drive_until(sp, lambda: int(rig.sink.health().get("exceptions", 0)) >= 3, 0.2,
                        "three cycles with the fault")
        rig.write_for(sp, 0.1)
    h = rig.sink.health()
    assert "injected" in h["last_error"]
    assert rig.sink.alive
    during = rig.wait_commands(lambda c: len(c) >= 1, since=t_fault + 1 / rig.hw.command_rate +
                               probe.allowance(SLACK), what="neutral during the fault")
    assert all(v == 0 for _t, c in during for v in rig.wire_of(c))
    rig.sink.codec.encode = real_encode
    t_fixed = time.monotonic()
    want = expected_wire(rig, sp)
    rig.drive_until(sp, lambda: any(rig.wire_of(c) == want
                                    for _t, c in rig.commands(since=t_fixed)), 0.2, "driving")


def test_measured_speed_comes_back_with_ages(rig):
    sp = setpoints_for_commands(rig.act, THRUSTS, "thrust")
    rig.sink.arm(True)
    rig.wait_link()
    # the simulated ESC runs at fraction x 3900 rpm; reversed: the sink flips it back
    speeds = {}
    for k, ch in enumerate(rig.hw.thrusters):
        fraction = expected_wire(rig, sp)[k] / (RAW_FULL_SCALE if rig.hw.can.protocol ==
                                                "dronecan" else VESC_DUTY_SCALE)
        speeds[rig.act.thruster_names.index(ch.name)] = \
            (-1 if ch.reversed else 1) * fraction * 3900 / 60
    with LatenessProbe() as probe:
        # 12 time constants of the simulated motor on a quiet machine (1.2 s); on a loaded
        # one the command reaches it later, so until every speed has come back
        rig.write_for(sp, 1.2)
        rig.drive_until(sp, lambda: all(abs(rig.sink.read().speed[i] - n) <= 0.05
                                        for i, n in speeds.items()), 1.0, "the speeds")
        r = rig.sink.read()
    for i in speeds:
        assert r.speed[i] == pytest.approx(speeds[i], abs=0.05)
        # the status period (0.02 s) and its way through two threads: 0.1 s on a quiet
        # machine, or as late as a thread of this one was measured to wake
        assert 0 <= r.age[i] < probe.allowance(0.1), (r.age[i], probe.worst)
        assert r.voltage[i] == pytest.approx(16.0, abs=0.1)
        # DroneCAN carries float16: its step at 300 K is 0.25 K
        assert r.temperature[i] == pytest.approx(273.15 + 30, abs=0.13)
        assert math.isfinite(r.current[i])


def test_vesc_protocol_constants():
    from marine_sim.backends.vesc_codec import SET_CURRENT, command_message
    m = command_message(SET_CURRENT, 23, 51000)   # comm_can.md: 51 A on VESC id 23
    assert m.arbitration_id == 0x0117 and bytes(m.data) == bytes.fromhex("0000C738")


@pytest.mark.parametrize("command", ["rpm", "current"])
def test_vesc_rpm_and_current_scales(tmp_path, command):
    extra = ", full_scale: 30.0" if command == "current" else ", pole_pairs: 5"
    r = Rig(vesc_hw(tmp_path, command, extra))
    try:
        sp = setpoints_for_commands(r.act, THRUSTS, "thrust")
        r.sink.arm(True)
        r.wait_link()
        t0 = time.monotonic()       # decode only what came since (the recorder grows)
        r.drive_until(sp, lambda: sum(any(v != 0 for v in c) for _t, c in r.commands(t0)) >= 10,
                      0.2, "ten driven cycles")
        got = r.commands()[-1][1]
        if command == "rpm":
            # ERPM = mechanical rpm x pole pairs; the setpoint speed is in rev/s
            want = [round(n * 60 * 5) for n in sp.speed]
        else:
            want = [round(i_a * 1000) for i_a in sp.current]
        assert got == pytest.approx(want, abs=1)
        driven = [t for t, c in r.commands() if any(v != 0 for v in c)]
        ids = {m.arbitration_id >> 8 for t, m in r.recorder.snapshot()
               if driven[0] <= t <= driven[-1] and m.arbitration_id >> 8 in (0, 1, 3)}
        assert ids == {3 if command == "rpm" else 1}          # SET_RPM / SET_CURRENT
    finally:
        r.close()


def test_vesc_neutral_is_set_current_zero(tmp_path):
    r = Rig(vesc_hw(tmp_path, "duty"))
    try:
        r.wait_link()
        r.wait_commands(lambda c: len(c) >= 5, what="five command cycles")
        frames = [m for _t, m in r.recorder.snapshot() if m.arbitration_id & 0xFF in r.ids
                  and m.arbitration_id >> 8 in (0, 1, 3)]          # commands, not status
        assert frames and all(m.arbitration_id >> 8 == 1 and bytes(m.data) == bytes(4)
                              for m in frames)
    finally:
        r.close()


def test_max_magnitude_and_slew_on_the_wire(tmp_path):
    r = Rig(vesc_hw(tmp_path, "duty", ", max_magnitude: 0.2, max_slew: 1.0"))
    try:
        sp = setpoints_for_commands(r.act, [40.0] * 8, "thrust")   # duty well above 0.2
        assert np.all(sp.duty > 0.3)
        r.sink.arm(True)
        r.wait_link()
        t0 = time.monotonic()
        with LatenessProbe() as probe:
            r.drive_until(sp, lambda: any(c[0] == 20000 for _t, c in r.commands(since=t0)),
                          0.5, "max_magnitude reached")               # 0.2 x 1e5
            r.write_for(sp, 0.1)
        cmds = r.commands(since=t0)
        values = [c[0] for _t, c in cmds]
        times = [t for t, _c in cmds]
        assert max(values) == 20000
        # 1.0 full scale per second = 1e5 counts/s: a cycle moves at most a period's worth
        # (its wake late by what the machine measures); 0 to 0.2 takes 0.2 s, judged on
        # arrival times (either end late by as much)
        late = probe.allowance(SLACK)
        assert np.all(np.diff(values) >= 0)
        assert values[0] <= 1e5 * (1 / r.hw.command_rate + late)
        assert np.all(np.diff(values) <= 1e5 * (1 / r.hw.command_rate + late)), \
            (np.diff(values).max(), probe.worst)
        assert times[values.index(20000)] - times[0] >= 0.2 - 2 * late
    finally:
        r.close()


# ---------------------------------------------------------------------------- loader
def test_loader_rejects_unknown_key_with_closest_name(tmp_path):
    p = tmp_path / "hw.yaml"
    p.write_text(textwrap.dedent("""\
        vehicle: bluerov2_heavy
        backend: can
        comand_rate: 50
        can: {interface: virtual, channel: x}
        thrusters: [{name: t1, index: 0}]
        """))
    with pytest.raises(HardwareFileError, match=r"hw.yaml: comand_rate: unknown key \(did you "
                                               r"mean `command_rate`\?\)"):
        load_hardware(p)


@pytest.mark.parametrize("thrusters, key, message", [
    ("[{name: t9, index: 0}]", r"thrusters\[0\]\.name", "no thruster `t9`"),
    ("[{name: t1, index: 0}, {name: t2, index: 0}]", r"thrusters\[1\]\.index",
     "already used"),
    ("[{name: t1, index: 0, comand: raw}]", r"thrusters\[0\]\.comand", "did you mean"),
    ("[{name: t1, index: 0, command: duty}]", r"thrusters\[0\]\.command", "one of raw"),
    ("[{name: t1, index: 20}]", r"thrusters\[0\]\.index", "0..19"),
])
def test_loader_thruster_errors(tmp_path, thrusters, key, message):
    p = tmp_path / "hw.yaml"
    p.write_text("vehicle: bluerov2_heavy\nbackend: can\ncan: {interface: virtual, channel: "
                 f"x}}\nthrusters: {thrusters}\n")
    with pytest.raises(HardwareFileError, match=rf"hw.yaml: {key}: .*{message}"):
        load_hardware(p)


def test_shipped_hardware_files_load():
    dc = load_hardware("bluerov2_heavy_dronecan")
    assert [ch.index for ch in dc.thrusters] == list(range(8))
    assert {ch.command for ch in dc.thrusters} == {"raw"}
    vesc = load_hardware("vesc_bench")
    assert vesc.can.protocol == "vesc" and vesc.thrusters[0].command in ("duty", "rpm",
                                                                         "current")
    assert load_hardware("bluerov2_heavy_ardusub").mavlink.output == "motor_test"
    assert load_hardware("bluerov2_heavy_ardusub_manual").mavlink.output == "manual_control"
    shipped = sorted(p.stem for p in (config_dir() / "hardware").glob("*.yaml"))
    assert shipped == ["bluerov2_heavy_ardusub", "bluerov2_heavy_ardusub_manual",
                       "bluerov2_heavy_dronecan", "vesc_bench"]


def test_our_dronecan_node_status_at_1_hz_says_healthy_once_the_escs_answer():
    """uavcan.protocol.NodeStatus (341) from our node id, decoded with the real DSDL: uptime
    counts up, health OK (0) while the link is up, WARNING (1) once the ESCs fall silent."""
    from marine_sim.backends.dronecan_codec import decode_transfer

    def node_status(since=-math.inf):
        return [(t, decode_transfer([m]).payload) for t, m in rig.recorder.snapshot()
                if t >= since and (m.arbitration_id >> 8) & 0xFFFF == 341
                and m.arbitration_id & 0x7F == rig.hw.can.node_id]

    rig = Rig(dronecan_hw())
    try:
        rig.wait_link()
        t_up = time.monotonic()
        end = t_up + slack(5.0)          # three at 1 Hz: the third at 2 s on a quiet machine
        with LatenessProbe() as probe:   # the recorder's stamps are late by as much
            while len(node_status(t_up)) < 3:
                assert time.monotonic() < end, node_status(t_up)
                time.sleep(0.05)
        status = node_status(t_up)
        assert all(p.health == 0 for _t, p in status)
        # one period after the last (never early); late by at most the scheduling slack
        gaps = np.diff([t for t, _p in node_status()])
        assert np.all(gaps > 1.0 - probe.allowance(0.2)) and \
            np.all(gaps < 1.0 + slack(1.0)), (gaps, probe.worst)
        uptime = [p.uptime_sec for _t, p in node_status()]
        assert uptime == sorted(uptime) and uptime[-1] >= 2
        rig.sim.replying = False                   # the ESCs fall silent
        t_lost = time.monotonic() + rig.hw.link_timeout
        end = time.monotonic() + slack(10.0)
        while not any(p.health == 1 for _t, p in node_status(t_lost)):
            assert time.monotonic() < end, node_status(t_lost)
            time.sleep(0.05)
    finally:
        rig.close()


def test_a_bus_that_cannot_open_is_a_clear_error_or_retried_with_back_off(tmp_path):
    """A serial CAN adapter that is not there: strict open raises with the port's name; a
    non-strict sink keeps running, sends nothing, counts the failures and backs off."""
    missing = str(tmp_path / "ttyACM9")
    hw = dronecan_hw()
    hw = dataclasses.replace(hw, can=dataclasses.replace(hw.can, interface="slcan",
                                                         channel=missing))
    vehicle = load_vehicle(hw.vehicle_path)
    sink = make_sink(hw, vehicle)
    with pytest.raises(can.CanInitializationError, match="ttyACM9"):
        sink.open(strict=True)
    sink = make_sink(hw, vehicle)
    t0 = time.monotonic()
    sink.open()
    try:
        sink.arm(True)
        # back-off from 0.1 s, doubling up to 2 s: attempts at 0, 0.1, 0.3, 0.7, 1.5, 3.1 s,
        # not one per 20 ms cycle; a loaded machine makes them later, never sooner
        schedule = [0.0, 0.1, 0.3, 0.7, 1.5, 3.1, 5.1]
        assert wait_until(lambda: int(sink.health()["open_errors"]) >= 4, 0.7 + slack(2.0)), \
            sink.health()
        h, elapsed = sink.health(), time.monotonic() - t0
        assert elapsed >= 0.7 - 0.01
        assert int(h["open_errors"]) <= sum(t <= elapsed for t in schedule), (h, elapsed)
        assert h["link"] == "no link" and h["ok"] == "false" and sink.alive
        assert "ttyACM9" in h["last_error"]
        assert "tx_frames" not in h or h["tx_frames"] == "0"
    finally:
        sink.close()


def test_raw_command_frames_are_the_bytes_dronecan_packs():
    """The codec's own RawCommand packing gives, frame for frame, what dronecan's DSDL value
    objects and Transfer.to_frames give: random commands, the int14 extremes, every array
    length (one frame without CRC up to 4 values) and every transfer id."""
    import random

    from dronecan.dsdl import common

    from marine_sim.backends.dronecan_codec import (RAW_COMMAND, RAW_COMMAND_PRIORITY,
                                                    encode_message, raw_command_payload,
                                                    transfer_frames)

    rng = random.Random(5)
    payload = bytes(rng.randrange(256) for _ in range(30))
    import binascii
    assert binascii.crc_hqx(payload, RAW_COMMAND.base_crc) == \
        common.crc16_from_bytes(payload, initial=RAW_COMMAND.base_crc)
    for n in range(1, 21):
        for tid in range(0, 40, 3):
            cmd = [rng.choice([-8191, 8191, 0, -1, 1, rng.randint(-8191, 8191)])
                   for _ in range(n)]
            want = encode_message(RAW_COMMAND(cmd=cmd), 100, tid, RAW_COMMAND_PRIORITY)
            got = transfer_frames(want[0].arbitration_id, raw_command_payload(cmd), tid,
                                  RAW_COMMAND.base_crc)
            assert [(m.arbitration_id, bytes(m.data), m.is_extended_id) for m in got] == \
                [(m.arbitration_id, bytes(m.data), m.is_extended_id) for m in want], (n, tid, cmd)


def test_status_decode_is_dronecans_field_for_field_and_refuses_what_it_refuses():
    """decode_status_frames against dronecan's Transfer.from_frames + DSDL unpacking: real
    Status transfers, arbitrary payload bits under a valid CRC (every float16 pattern class,
    negative rpm), and broken CRC, transfer ids, start/end flags and toggles."""
    import random

    from marine_sim.backends.can_codec import EscStatus
    from marine_sim.backends.dronecan_codec import (STATUS, decode_status_frames,
                                                    decode_transfer, status_messages,
                                                    transfer_frames)

    rng = random.Random(11)

    def same(a, b):
        return (math.isnan(a) and math.isnan(b)) or a == b

    checked = refused = 0
    for k in range(600):
        if k % 3 == 0:
            st = EscStatus(esc_id=rng.randrange(32), source=0, rpm=rng.uniform(-9e4, 9e4),
                           current=rng.uniform(-50, 50), voltage=rng.uniform(0, 60),
                           temperature=rng.uniform(250, 400), error_count=rng.randrange(2**32))
            frames = status_messages(st, rng.randrange(1, 128), rng.randrange(32))
        else:
            payload = bytes(rng.randrange(256) for _ in range(14))
            frames = transfer_frames(frames_id(rng), payload, rng.randrange(32), STATUS.base_crc)
        frames = [can.Message(arbitration_id=m.arbitration_id, data=bytearray(m.data),
                              is_extended_id=True) for m in frames]
        if k % 5 == 4:                                     # break one tail or CRC bit
            m = rng.choice(frames)
            m.data[rng.choice([-1, -1, 0])] ^= 1 << rng.randrange(8)
        try:
            want = decode_transfer(frames).payload
        except Exception:  # noqa: BLE001 - dronecan refuses: so must we
            with pytest.raises(Exception):
                decode_status_frames(frames)
            refused += 1
            continue
        got = decode_status_frames(frames)
        for name in ("error_count", "voltage", "current", "temperature", "rpm",
                     "power_rating_pct", "esc_index"):
            assert same(float(got[name]), float(getattr(want, name))), (k, name)
        checked += 1
    assert checked > 300 and refused > 30


def frames_id(rng):
    """A Status message's CAN id from a random source node (priority 8, type id 1034)."""
    from marine_sim.backends.dronecan_codec import STATUS
    return (8 << 24) | (STATUS.default_dtid << 8) | rng.randrange(1, 128)


def test_status_frames_of_the_simulated_esc_are_the_bytes_dronecan_packs():
    """status_messages packs, frame for frame, what dronecan's STATUS value object and
    Transfer give: in-range values, saturation beyond each field's range, negative rpm."""
    import random

    from marine_sim.backends.can_codec import EscStatus
    from marine_sim.backends.dronecan_codec import (RAW_COMMAND_PRIORITY, STATUS, ZERO_CELSIUS,
                                                    _finite, encode_message, status_messages)

    rng = random.Random(12)
    for k in range(300):
        big = k % 4 == 0
        st = EscStatus(esc_id=rng.randrange(40 if big else 32), source=0,
                       rpm=rng.uniform(-3e5, 3e5) if big else rng.uniform(-9e4, 9e4),
                       current=rng.uniform(-1e5, 1e5) if big else rng.uniform(-50, 50),
                       voltage=rng.uniform(0, 1e5) if big else rng.uniform(0, 60),
                       temperature=rng.choice([math.nan, rng.uniform(250, 400)]),
                       error_count=rng.choice([math.inf, rng.randrange(2**33 if big else 2**32)]))
        node, tid = rng.randrange(1, 128), rng.randrange(32)
        pct = rng.randrange(150 if big else 101)
        p = STATUS(error_count=int(st.error_count) if math.isfinite(st.error_count) else 0,
                   voltage=_finite(st.voltage), current=_finite(st.current),
                   temperature=_finite(st.temperature, ZERO_CELSIUS + 25.0),
                   rpm=int(round(_finite(st.rpm))), power_rating_pct=pct, esc_index=st.esc_id)
        want = encode_message(p, node, tid, RAW_COMMAND_PRIORITY + 1)
        got = status_messages(st, node, tid, pct)
        assert [(m.arbitration_id, bytes(m.data)) for m in got] == \
            [(m.arbitration_id, bytes(m.data)) for m in want], (k, st)


def test_raw_command_decode_is_dronecans():
    """decode_raw_command (the simulated ESC's) against dronecan's Transfer.from_frames and
    DSDL unpacking: every length, arbitrary payload bytes, broken tail and CRC bits."""
    import random

    from marine_sim.backends.dronecan_codec import (RAW_COMMAND, RAW_COMMAND_PRIORITY,
                                                    decode_raw_command, decode_transfer,
                                                    encode_message, transfer_frames)

    rng = random.Random(13)
    checked = refused = 0
    for k in range(600):
        if k % 2:
            cmd = [rng.randint(-8191, 8191) for _ in range(rng.randint(1, 20))]
            frames = encode_message(RAW_COMMAND(cmd=cmd), rng.randrange(1, 128),
                                    rng.randrange(32), RAW_COMMAND_PRIORITY)
        else:
            cid = (7 << 24) | (RAW_COMMAND.default_dtid << 8) | rng.randrange(1, 128)
            payload = bytes(rng.randrange(256) for _ in range(rng.randint(1, 36)))
            frames = transfer_frames(cid, payload, rng.randrange(32), RAW_COMMAND.base_crc)
        frames = [can.Message(arbitration_id=m.arbitration_id, data=bytearray(m.data),
                              is_extended_id=True) for m in frames]
        if k % 5 == 4:
            m = rng.choice(frames)
            m.data[rng.choice([-1, -1, 0])] ^= 1 << rng.randrange(8)
        try:
            tr = decode_transfer(frames)
            want = (int(tr.source_node_id), [int(v) for v in tr.payload.cmd])
        except Exception:  # noqa: BLE001 - dronecan refuses: so must we
            with pytest.raises(Exception):
                decode_raw_command(frames)
            refused += 1
            continue
        assert decode_raw_command(frames) == want, k
        checked += 1
    assert checked > 300 and refused > 30
