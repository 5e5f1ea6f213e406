"""The CAN sink under the faults a bench makes, over slcan on a pty pair (python-can's slcan
interface at both ends, a byte bridge as the wire) against DroneCAN ESCs that speak like real
ones (test/peers/dronecan_esc_peer.py: dronecan's DSDL and transport, no marine_sim code):
garbage on the serial line, a send that keeps failing, an ESC bus that goes silent and comes
back, a broken sensor, another node with our node id. Each test measures its bound on the
wire and asserts it (stretched by the machine's load, support.timing)."""
from __future__ import annotations

import dataclasses
import logging
import random
import time

import can
import pytest

pytest.importorskip("serial")
pytest.importorskip("dronecan")

from marine_sim.runtime.setpoints import setpoints_for_commands  # noqa: E402
from marine_sim.backends import make_sink  # noqa: E402
from marine_sim.backends.hardware import load_hardware  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402
from peers.dronecan_esc_peer import FULL_SCALE  # noqa: E402
from support.slcan_rig import THRUSTS, SlcanRig, garbage, wait_until  # noqa: E402
from support.timing import LatenessProbe, slack, time_factor_now  # noqa: E402

LOG_NAME = "marine_sim.backends"
# a frame between the sink and the peer is scheduled three times (the sink's thread, the pty
# bridge process, the peer's thread), each late by up to what the machine's lateness is
WIRE_HOPS = 3


@pytest.fixture
def rig():
    r = SlcanRig()
    yield r
    r.close()


def test_garbage_on_the_slcan_line_costs_only_itself(rig, caplog):
    """Bad slcan lines, lying DLCs, non-ASCII bytes and broken DroneCAN transfers between the
    ESCs' status frames: python-can's slcan parser raised on each bad line and the sink slept
    and reopened (17-21 link losses, gaps up to 858 ms, 7k of 20k frames accounted). Now the
    link stays up, every command at the ESCs is the setpoint, and every frame is counted once
    (rx_frames = what the peer put on the line)."""
    rng = random.Random(23)
    rig.arm_and_drive()
    lines, malformed = garbage(rng, 3000)
    t0 = time.monotonic()
    with caplog.at_level(logging.WARNING, logger=LOG_NAME), \
            LatenessProbe() as probe:   # how late a thread of this machine wakes, meanwhile
        for k in range(0, len(lines), 20):          # ~2,000 lines/s: a CAN bus carries 8,000
            rig.peer.write_raw(lines[k:k + 20])
            assert rig.sink.health()["link"] == "up", rig.sink.health()
            time.sleep(0.01)
        time.sleep(0.2)
    t1 = time.monotonic()
    h = rig.sink.health()
    assert h["link"] == "up" and h.get("link_losses", "0") == "0", h
    cmds = rig.ours(t0)
    assert rig.driven(cmds), [rig.values(c) for c in cmds if rig.values(c) != rig.want][:3]
    gaps = [b[0] - a[0] for a, b in zip(cmds, cmds[1:])]
    bound = 2.0 / rig.hw.command_rate + WIRE_HOPS * probe.allowance(0.05)
    assert cmds[-1][0] > t1 - bound and max(gaps) <= bound, (max(gaps), bound)
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING], caplog.text
    rig.silence()                                        # now count: nothing more comes
    sent = rig.peer.frames_sent + rig.peer.raw_lines
    wait_until(lambda: int(rig.sink.health()["rx_frames"]) >= sent, slack(1.0),
               "every frame at the sink")
    h = rig.sink.health()
    kinds = sum(int(h.get(f"rx_{k}", 0)) for k in ("status", "node", "partial", "unknown",
                                                    "malformed", "command", "conflict"))
    assert int(h["rx_frames"]) == sent == kinds, (h, sent)
    assert int(h["rx_malformed"]) == malformed, (h["rx_malformed"], malformed)
    assert h.get("rx_errors", "0") == "0"


def failing_sends(monkeypatch, seconds):
    """Every send on every slcan bus (reopened ones too) raises for ``seconds`` from the
    first call after arming; returns a dict with the window and the first send that went
    out after it."""
    from marine_sim.backends.can_sink import tolerant_slcan_bus

    cls = tolerant_slcan_bus()
    real = cls.send
    state = {"start": None, "end": None, "first_ok": None, "failed": 0}

    def send(self, msg, timeout=None):
        now = time.monotonic()
        if state["start"] is not None and now < state["end"]:
            state["failed"] += 1
            raise can.CanOperationError("Could not write to serial device (injected)")
        real(self, msg, timeout=timeout)
        if state["end"] is not None and now >= state["end"] and state["first_ok"] is None:
            state["first_ok"], state["first_ok_wall"] = time.monotonic(), time.time()

    def begin():
        state["start"] = time.monotonic()
        state["end"] = state["start"] + seconds
    monkeypatch.setattr(cls, "send", send)
    state["begin"] = begin
    return state


def test_persistent_write_errors_one_warn_and_up_only_after_a_frame_went_out(
        rig, monkeypatch, caplog):
    """Every send raising for 300 ms: it gave 36 x "link lost" and 36 x "link up again" (108
    WARN lines) while sends still failed. Now: one WARN, one link loss, and "link up again"
    (INFO, with the count) only after a frame actually went out; the wire is silent for the
    outage and at most a period or two after it."""
    rig.arm_and_drive()
    fail = failing_sends(monkeypatch, 0.3)
    with caplog.at_level(logging.INFO, logger=LOG_NAME):
        t0 = time.monotonic()
        fail["begin"]()
        wait_until(lambda: fail["first_ok"] is not None, slack(2.0), "a send after the fault")
        wait_until(lambda: rig.sink.health()["link"] == "up" and rig.driven(rig.ours(
            time.monotonic() - 0.1)[-1:]), slack(2.0), "driving again")
    warns = [r for r in caplog.records if r.levelno >= logging.WARNING]
    ups = [r for r in caplog.records if "up again" in r.getMessage()]
    assert len(warns) == 1 and "write error" in warns[0].getMessage(), caplog.text
    assert len(ups) == 1 and ups[0].levelno == logging.INFO, caplog.text
    assert warns[0].created < ups[0].created
    assert ups[0].created >= fail["first_ok_wall"]          # after a frame went out
    h = rig.sink.health()
    # every failed cycle's send counts; the neutral tried after it fails uncounted
    # how many cycles fell in the window is the machine's speed, not the sink's behaviour
    assert h["link_losses"] == "1" and 1 <= int(h["tx_errors"]) <= fail["failed"], h
    cmds = rig.ours(t0 - 0.2)
    gap = max(b[0] - a[0] for a, b in zip(cmds, cmds[1:]))
    assert gap <= 0.3 + 2.0 / rig.hw.command_rate + WIRE_HOPS * slack(0.05), gap


def test_one_outage_is_one_link_loss_and_one_warn(rig, caplog):
    """The ESCs silent for three link timeouts (several reopen attempts with back-off), then
    back: one link loss counted (it counted one outage twice), one WARN, neutral from
    link_timeout after the last status until the link is up again, then driving."""
    rig.arm_and_drive()
    with caplog.at_level(logging.INFO, logger=LOG_NAME), LatenessProbe() as probe:
        t_off = rig.silence()                            # the last Status went out
        time.sleep(3 * rig.hw.link_timeout)
        # neutral from a period after the link timeout (late by what the machine measures)
        # until the ESCs answer again: frames of the outage, each neutral
        since = t_off + rig.hw.link_timeout + 1.0 / rig.hw.command_rate + \
            WIRE_HOPS * probe.allowance(0.015)
        wait_until(lambda: rig.ours(since), slack(2.0), "frames during the outage")
        during = rig.ours(since)
        rig.peer.replying = True
        wait_until(lambda: rig.sink.health()["link"] == "up", slack(5.0), "link up again")
        wait_until(lambda: rig.driven(rig.ours(time.monotonic() - 0.1)[-1:]), slack(2.0),
                   "driving again")
    h = rig.sink.health()
    assert h["link_losses"] == "1" and int(h["opens"]) >= 2, h
    assert during and all(set(rig.values(c).values()) == {0} for c in during)
    warns = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warns) == 1 and "link lost" in warns[0], warns
    assert sum("up again" in r.getMessage() for r in caplog.records) == 1


def test_a_broken_sensor_is_withheld_flagged_and_the_thruster_stays_driven(rig):
    """A CRC-valid Status of 99 A, 99 V, 99999 rpm, 500 K on a 16 V T200 is no measurement:
    read() gives NaN, health() names the thruster under ``implausible`` with ok false and
    counts each field; the ESC still answers, so the link stays up and the thruster driven
    (the chosen behaviour: stopping a vehicle for a sensor fault is not safer)."""
    rig.arm_and_drive()
    rig.peer.reported = dict(current=99.0, voltage=99.0, rpm=99999, temperature=500.0)
    wait_until(lambda: int(rig.sink.health().get("implausible_temperature", 0)) >= 8,
               slack(2.0), "implausible reports")
    r, h = rig.sink.read(), rig.sink.health()
    assert all(n != n for n in (*r.speed, *r.current, *r.voltage, *r.temperature)), r
    assert h["ok"] == "false" and h["link"] == "up" and h["neutral_reason"] == "none", h
    assert set(h["implausible"].split(",")) == set(rig.act.thruster_names)
    for field in ("speed", "current", "voltage", "temperature"):
        assert int(h[f"implausible_{field}"]) >= 8
    assert rig.driven(rig.next_commands(5))         # still driven, with the sensor flagged
    rig.peer.reported = {}
    wait_until(lambda: rig.sink.health()["implausible"] == "", slack(2.0), "plausible again")
    assert rig.sink.health()["ok"] == "true"


def test_a_node_status_claiming_our_node_id_is_an_error_once(rig, caplog):
    """Another node's NodeStatus with our DroneCAN node id: one ERROR naming it, ``conflict``
    in health() and ok false (it was received and not warned)."""
    rig.up()
    with caplog.at_level(logging.WARNING, logger=LOG_NAME):
        rig.peer.extra_node_ids = [rig.hw.can.node_id]
        wait_until(lambda: rig.sink.health()["conflict"], slack(3.0), "the conflict")
        seen = int(rig.sink.health()["rx_conflict"])
        wait_until(lambda: int(rig.sink.health()["rx_conflict"]) >= seen + 2, slack(4.0),
                   "two more of its NodeStatus")
    errors = [r for r in caplog.records if r.levelno >= logging.ERROR]
    assert len(errors) == 1 and f"our node id {rig.hw.can.node_id}" in errors[0].getMessage()
    assert rig.sink.health()["ok"] == "false"


def test_two_sinks_with_one_node_id_on_one_bus_each_say_so_once(caplog):
    """Two simulators on one hardware file both transmit as node 100 (python-can's virtual
    bus: several parties on one wire): each sees the other's RawCommand from our own id and
    says so in one ERROR; a third controller with id 101 is named by both as another node
    commanding the ESCs, and names node 100 likewise. Each once, however long it goes on."""
    import uuid

    channel = f"two-{uuid.uuid4().hex}"
    hw = load_hardware("bluerov2_heavy_dronecan")
    hw = dataclasses.replace(hw, can=dataclasses.replace(hw.can, interface="virtual",
                                                         channel=channel))
    vehicle = load_vehicle(hw.vehicle_path)
    sinks = [make_sink(hw, vehicle), make_sink(hw, vehicle),
             make_sink(dataclasses.replace(hw, can=dataclasses.replace(hw.can, node_id=101)),
                       vehicle)]
    try:
        with caplog.at_level(logging.WARNING, logger=LOG_NAME):
            for s in sinks:
                s.open(strict=True)
            wait_until(lambda: [len(s.conflicts) for s in sinks] == [2, 2, 1], slack(3.0),
                       "the conflicts")

            def heard():           # frames of the other parties: RawCommand and NodeStatus
                return [int(h.get("rx_conflict", 0)) + int(h.get("rx_command", 0))
                        for h in (s.health() for s in sinks)]
            before = heard()
            wait_until(lambda: all(b >= a + 50 for a, b in zip(before, heard())), slack(4.0),
                       "about a second more of the others' frames")
        errors = [r.getMessage() for r in caplog.records if r.levelno >= logging.ERROR]
        assert len(errors) == 5, errors
        assert sum("uses our node id 100" in e for e in errors) == 2, errors
        assert sum("another node commands the ESCs" in e for e in errors) == 3, errors
        assert all(s.health()["conflict"] for s in sinks)
    finally:
        for s in sinks:
            s.close()


def test_clipped_setpoints_are_counted_per_thruster():
    """A setpoint beyond a channel's max_magnitude is clipped there: counted per thruster in
    health() (``clipped_<name>``, in /diagnostics as backend_clipped_<name>), and only there;
    the wire carries max_magnitude."""
    import uuid

    from marine_sim.backends.esc_sim import esc_sim_for_hardware

    channel = f"clip-{uuid.uuid4().hex}"
    hw = load_hardware("bluerov2_heavy_dronecan")
    chans = tuple(dataclasses.replace(ch, max_magnitude=0.3 if ch.name == "t8" else 1.0)
                  for ch in hw.thrusters)
    hw = dataclasses.replace(hw, thrusters=chans, can=dataclasses.replace(
        hw.can, interface="virtual", channel=channel), link_timeout=0.5 * time_factor_now())
    vehicle = load_vehicle(hw.vehicle_path)
    esc_bus = can.Bus(interface="virtual", channel=channel)
    esc = esc_sim_for_hardware(hw, esc_bus).start()
    sink = make_sink(hw, vehicle)
    sink.open(strict=True)
    try:
        wait_until(lambda: sink.health()["link"] == "up", slack(2.0), "link up")
        sink.arm(True)
        sp = setpoints_for_commands(vehicle.actuators, THRUSTS, "thrust")
        assert sp.voltage[7] / vehicle.actuators.thrusters[7].esc.supply_voltage > 0.3
        end = time.monotonic() + slack(1.0)         # ten cycles on a quiet machine, 0.2 s
        # counted at the sink, and the clipped value at the ESC (its thread may be behind)
        while int(sink.health().get("clipped_t8", 0)) < 5 or \
                esc.last_values.get(7) != round(0.3 * FULL_SCALE):
            assert time.monotonic() < end, (sink.health(), esc.last_values)
            sink.write(sp, 0.0)
            time.sleep(1.0 / hw.command_rate)
        h = sink.health()
        assert not [k for k in h if k.startswith("clipped_") and k != "clipped_t8"], h
    finally:
        sink.close()
        esc.stop()
        esc_bus.shutdown()
