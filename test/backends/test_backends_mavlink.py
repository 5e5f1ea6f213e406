"""MAVLink output sink against a real pymavlink ArduSub peer over UDP on 127.0.0.1.

Expected values come from the protocol (ArduSub neutral 1500 us, the mirror of a reversed
thruster about it, DO_MOTOR_TEST parameter meanings, ArduSub's MANUAL_CONTROL -> RC law), not
from the code under test. The machine is shared: the sink's timeouts stretch with its load
(:func:`timeouts`), each latency bound carries the lateness measured beside it
(``LatenessProbe.allowance(SLACK)``), and what the peer must have received is waited for
(:func:`stream_until`), never assumed after a fixed time.
"""
from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav2

from peers.mavlink_peer import ArduSubPeer, ardusub_rig_file  # noqa: E402
from support.timing import LatenessProbe, slack, time_factor_now, wait_until  # noqa: E402

from marine_sim.runtime.sink import Setpoints  # noqa: E402
from marine_sim.backends.hardware import (HardwareConfig, MavlinkLink, ThrusterChannel,  # noqa: E402
                                          parse_hardware)
from marine_sim.backends.mavlink_sink import MavlinkSink  # noqa: E402
from marine_sim.backends.shaping import limit_fractions, wire_fractions  # noqa: E402
from marine_sim.errors import MarineSimError  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402

RATE, STALE, LINK = 50.0, 0.2, 0.4       # [Hz, s, s] on a quiet machine (see timeouts())
SLACK = 0.08
PWM = np.array([1600.0, 1400.0, 1700.0, 1520.0, 1550.0, 1450.0, 1800.0, 1200.0])
COMMANDED_TCP = [1600.0, 1400.0, 1650.0, 1350.0, 1550.0, 1450.0, 1700.0, 1300.0]
REVERSED = {3}                                     # thruster t3 (channel 3) is wired reversed


def expected_wire(pwm):
    return [3000.0 - p if k + 1 in REVERSED else p for k, p in enumerate(pwm)]


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("bluerov2_heavy")


@pytest.fixture
def peer():
    p = ArduSubPeer().start()
    yield p
    p.stop()


def make_sink(peer, vehicle, output, **link):
    # manual_control: a motor's direction is ArduSub's MOT_n_DIRECTION, not ours to mirror
    channels = tuple(ThrusterChannel(f"t{k}", k, reversed=k in REVERSED
                                     and output != "manual_control") for k in range(1, 9))
    hw = HardwareConfig("test-rig.yaml", "bluerov2_heavy", "mavlink", RATE, *timeouts(),
                        channels,
                        mavlink=MavlinkLink(f"udpout:127.0.0.1:{peer.port}", output=output,
                                            heartbeat_rate=link.pop("heartbeat_rate", 5.0), **link))
    sink = MavlinkSink(hw, vehicle)
    sink.open()
    assert wait_for(lambda: sink.health()["link"] == "up", slack(2.0)), sink.health()
    return sink


def timeouts():
    """(stale, link timeout) [s]: STALE and LINK stretched by the machine's load now, because
    the peer's heartbeats and the test's writes run on this machine too (1 when quiet)."""
    f = time_factor_now()
    return STALE * f, LINK * f


def setpoints(pwm=PWM):
    z = np.zeros(8)
    return Setpoints(z, z, z, z, np.asarray(pwm, float), (np.asarray(pwm) - 1500) / 400, z, armed=True)


def wait_for(cond, timeout):
    return wait_until(cond, timeout, step=0.005)


def stream(sink, seconds, sp=None):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        sink.write(sp or setpoints(), 0.0)
        time.sleep(1.0 / RATE)


def stream_until(sink, cond, timeout=2.0, sp=None) -> bool:
    """Write ``sp`` at RATE until ``cond()`` holds (True) or ``slack(timeout)`` s have passed
    (False): the peer's thread may be behind on a loaded machine, so a test waits for what
    must arrive, then asserts it with the values it got."""
    end = time.monotonic() + slack(timeout)
    while not cond():
        if time.monotonic() >= end:
            return False
        sink.write(sp or setpoints(), 0.0)
        time.sleep(1.0 / RATE)
    return True


def wire_pulses(peer, output, since):
    """[(t, {channel: pulse})] the peer received after ``since``."""
    if output == "motor_test":            # param1: ArduSub's 0-based motor = servo - 1
        return [(t, {int(m.param1) + 1: m.param3}) for t, m in peer.messages("COMMAND_LONG", since)
                if m.command == 209]
    return [(t, {ch: getattr(m, f"chan{ch}_raw") for ch in range(1, 9)})
            for t, m in peer.messages("RC_CHANNELS_OVERRIDE", since)]


def all_neutral(frames):
    return all(v == 1500 for _t, f in frames for v in f.values())


# ---------------------------------------------------------------- configuration
def rig(mavlink=None, thrusters=None, **top):
    raw = {"vehicle": "bluerov2_heavy", "backend": "mavlink",
           "mavlink": {"connection": "udpout:127.0.0.1:1", **(mavlink or {})},
           "thrusters": thrusters or [{"name": "t1", "servo": 1}], **top}
    return parse_hardware(raw, "rig.yaml")


def test_the_mavlink_section_is_parsed_once_with_the_hardware_file():
    hw = rig({"connection": "tcp:127.0.0.1:5760", "system_id": 254, "component_id": 191,
              "output": "rc_override", "heartbeat_rate": 2})
    link = hw.mavlink
    assert (link.connection, link.system_id, link.output, link.heartbeat_rate) == \
        ("tcp:127.0.0.1:5760", 254, "rc_override", 2.0)
    assert link.target_system == 1 and link.baud == 115200 and link.frame == "vectored_6dof"
    assert hw.thrusters[0].index == 1


@pytest.mark.parametrize("mavlink, key", [
    ({"connection": ""}, "mavlink.connection"),
    ({"system_id": 0}, "mavlink.system_id"),
    ({"target_component": 256}, "mavlink.target_component"),
    ({"output": "servo"}, "mavlink.output"),
    ({"heartbeat_rate": 0}, "mavlink.heartbeat_rate"),
    ({"sysid": 3}, "mavlink.sysid"),
    ({"frame": "hexa"}, "mavlink.frame"),
])
def test_the_mavlink_section_names_file_and_key(mavlink, key):
    with pytest.raises(MarineSimError, match=f"^rig.yaml: {key.replace('.', '[.]')}"):
        rig(mavlink)


@pytest.mark.parametrize("thrusters, output, match", [
    ([{"name": "t9", "servo": 9}], "motor_test", "thrusters.0..name: no thruster `t9`"),
    ([{"name": "t1", "servo": 1}, {"name": "t2", "servo": 1}], "motor_test",
     "thrusters.1..servo: servo 1 already used"),
    ([{"name": "t1", "servo": 17}], "motor_test", "thrusters.0..servo: must be in 1..16"),
    ([{"name": "t1", "servo": 19}], "rc_override", "thrusters.0..servo: must be in 1..18"),
    ([{"name": "t1", "index": 1}], "motor_test", "thrusters.0..index: a MAVLink thruster is "
                                                 "numbered by `servo: N`"),
])
def test_rejects_bad_channel_maps(thrusters, output, match):
    with pytest.raises(MarineSimError, match=match):
        rig({"output": output}, thrusters)


def test_motor_test_needs_a_refresh_inside_ardusubs_500_ms_gap():
    with pytest.raises(MarineSimError, match="rig.yaml: command_rate: .* >= 4 Hz"):
        rig(command_rate=2.0)


def test_pulses_are_shaped_in_fractions_of_full_scale(vehicle):
    """The one shaping rule: the ESC output u of the setpoint (the vehicle's ESC map, here
    1100-1900 us around 1500: u = (pwm - 1500) / 400), mirrored when reversed, max_magnitude
    and max_slew in full scale, then the pulse of u through the same map."""
    esc = vehicle.actuators.thrusters[0].esc
    pulses = lambda f: [esc.pulse(x) for x in f]  # noqa: E731
    chans = [ThrusterChannel("t", 1, command="pwm"), ThrusterChannel("t", 1, command="pwm",
                                                                      reversed=True)]
    z = np.zeros(2)
    sp = Setpoints(z, z, z, z, np.array([1620.0, 1620.0]), np.array([0.3, 0.3]), z, armed=True)
    assert pulses(wire_fractions(sp, chans, [0, 1])) == pytest.approx([1620.0, 1380.0])
    f = limit_fractions(np.array([0.75, 0.75]), np.zeros(2), np.array([0.5, 1.0]),
                        np.array([math.inf, 2.0]), 0.02)
    assert pulses(f) == pytest.approx([1700.0, 1516.0])   # 2 full scales/s x 20 ms
    assert pulses([1.5, -2.0]) == [1900.0, 1100.0]       # never outside the ESC's window


# ---------------------------------------------------------------- on the wire
def test_heartbeat_carries_our_ids(peer, vehicle):
    sink = make_sink(peer, vehicle, "rc_override", system_id=217, component_id=191,
                     heartbeat_rate=10.0)
    try:
        assert wait_for(lambda: len(peer.messages("HEARTBEAT")) >= 3, 2.0)
        for _t, hb in peer.messages("HEARTBEAT"):
            assert (hb.get_srcSystem(), hb.get_srcComponent(), hb.type) == (217, 191, 6)
    finally:
        sink.close()


@pytest.mark.parametrize("output", ["motor_test", "rc_override"])
def test_nothing_but_neutral_before_arm(peer, vehicle, output):
    sink = make_sink(peer, vehicle, output)
    try:
        if output == "rc_override":                             # neutral is actively held
            assert stream_until(sink, lambda: len(wire_pulses(peer, output, -1)) >= 10), \
                f"ten neutral overrides: {sink.health()}"
        else:
            stream(sink, 0.3)
        assert all_neutral(wire_pulses(peer, output, -1))
        assert peer.servo[:8] == [1500] * 8 and not peer.armed
    finally:
        sink.close()


@pytest.mark.parametrize("output", ["motor_test", "rc_override"])
def test_arm_then_setpoints_reach_the_outputs(peer, vehicle, output):
    sink = make_sink(peer, vehicle, output)
    try:
        sink.arm(True)
        assert sink.armed and peer.armed and sink.health()["ack.400"] == "MAV_RESULT_ACCEPTED"
        t0 = time.monotonic()
        want = expected_wire(PWM)

        def arrived():
            last = {}
            for _t, f in wire_pulses(peer, output, t0):
                last.update(f)
            return [last.get(ch) for ch in range(1, 9)] == want and peer.servo[:8] == want
        with LatenessProbe() as probe:      # the read-back's age is late by as much
            assert stream_until(sink, arrived), \
                f"the setpoints at the outputs: {sink.health()}"
            assert wait_for(lambda: all(out == sent for sent, out, _a
                                        in sink.servo_outputs().values()), slack(5.0))
            rep = sink.servo_outputs()
        if output == "motor_test":
            mt = [m for _t, m in peer.messages("COMMAND_LONG", t0) if m.command == 209]
            assert {(m.param2, m.param4, m.param5, m.param6) for m in mt} == {(1, 0.5, 0, 2)}
            assert sink.health().get("motor_test_denied", "0") == "0"
        assert [rep[f"t{k}"][1] for k in range(1, 9)] == want
        # SERVO_OUTPUT_RAW is asked for at 10 Hz: no older than one period, and how late
        assert all(age < 0.1 + probe.allowance(0.1) for _s, _o, age in rep.values()), rep
    finally:
        sink.close()


def test_the_servo_read_back_is_requested_when_the_link_comes_up(peer, vehicle):
    """SET_MESSAGE_INTERVAL (COMMAND_LONG 511) for SERVO_OUTPUT_RAW (36) at 10 Hz, once per
    link-up, so the read-back does not depend on what the autopilot streams unasked."""
    sink = make_sink(peer, vehicle, "rc_override")
    try:
        assert wait_for(lambda: [m for _t, m in peer.messages("COMMAND_LONG")
                                 if m.command == 511], 2.0)
        (req,) = [m for _t, m in peer.messages("COMMAND_LONG") if m.command == 511]
        assert (req.param1, req.param2) == (36, 100_000)
        assert (req.target_system, req.target_component) == (1, 1)
        assert sink.health()["stream_requests"] == "1"
    finally:
        sink.close()


@pytest.mark.parametrize("output", ["motor_test", "rc_override"])
def test_stale_setpoints_go_neutral(peer, vehicle, output):
    sink = make_sink(peer, vehicle, output)
    try:
        sink.arm(True)
        assert stream_until(sink, lambda: peer.servo[:8] == expected_wire(PWM)), \
            f"driven: {sink.health()}"
        with LatenessProbe() as probe:
            sink.write(setpoints(), 0.0)
            t_last = time.monotonic()

            def live(f):
                return not all(v == 1500 for v in f.values())

            def held():                                 # neutral frames after the last live
                frames = wire_pulses(peer, output, t_last)
                last = max((t for t, f in frames if live(f)), default=t_last)
                return len([t for t, f in frames if t > last]) >= 5
            assert wait_for(held, sink.hw.stale_timeout + slack(2.0)), "neutral held"
        frames = wire_pulses(peer, output, t_last)
        last_live = max((t for t, f in frames if live(f)), default=t_last)
        assert last_live - t_last <= sink.hw.stale_timeout + 1.0 / RATE + \
            probe.allowance(SLACK), (last_live - t_last, probe.worst)
        assert peer.servo[:8] == [1500] * 8 and sink.armed       # stale is not a disarm
    finally:
        sink.close()


def test_link_loss_neutral_then_disarmed_until_rearmed(peer, vehicle):
    sink = make_sink(peer, vehicle, "rc_override")
    try:
        sink.arm(True)
        stream(sink, 0.2)
        link = sink.hw.link_timeout
        with LatenessProbe() as probe:
            peer.heartbeat_enabled = False
            t_off = time.monotonic()
            assert wait_for(lambda: sink.health()["link"] == "lost", link + slack(0.5))
            t_lost = time.monotonic()
        assert t_lost - t_off <= link + 1.0 / RATE + probe.allowance(SLACK), \
            (t_lost - t_off, probe.worst)
        h = sink.health()
        assert h["ok"] == "false" and h["armed"] == "false" and h["disarm_reason"] == "link lost"
        stream(sink, 0.3)                                            # fresh setpoints keep coming
        assert all_neutral(wire_pulses(peer, "rc_override", t_lost))
        peer.heartbeat_enabled = True
        assert wait_for(lambda: sink.health()["link"] == "up", 10.0)  # reopened with back-off
        t_back = time.monotonic()
        stream(sink, 0.3)
        assert sink.health()["ok"] == "true" and not sink.armed
        assert all_neutral(wire_pulses(peer, "rc_override", t_back))
        sink.arm(True)
        assert stream_until(sink, lambda: peer.servo[:8] == expected_wire(PWM)), \
            f"driven again: {sink.health()}"
        assert int(sink.health()["link_losses"]) == 1
    finally:
        sink.close()


@pytest.mark.parametrize("output", ["motor_test", "rc_override"])
def test_close_puts_neutral_and_disarms(peer, vehicle, output):
    sink = make_sink(peer, vehicle, output)
    sink.arm(True)
    stream(sink, 0.2)
    t0 = time.monotonic()
    sink.close()
    sink.close()                                                     # idempotent
    assert wait_for(lambda: not peer.armed, 5.0)
    last = {}
    for _t, f in wire_pulses(peer, output, t0):
        last.update(f)
    assert last and set(last.values()) == {1500}
    assert any(m.command == 400 and m.param1 == 0 for _t, m in peer.messages("COMMAND_LONG", t0))
    assert peer.servo[:8] == [1500] * 8


def test_exception_in_send_path_neutral_counted_thread_alive(peer, vehicle):
    sink = make_sink(peer, vehicle, "rc_override")
    try:
        sink.arm(True)
        stream(sink, 0.2)
        conn = sink._conn                  # fault injection at the pymavlink connection
        real_send, failures = conn.mav.send, [1]     # a write error drops this connection

        def failing_send(msg, *a, **k):
            if failures[0] > 0:
                failures[0] -= 1
                raise RuntimeError("injected send failure")
            return real_send(msg, *a, **k)
        conn.mav.send = failing_send
        assert stream_until(sink, lambda: failures[0] == 0 and not sink.armed), \
            f"the failure: {sink.health()}"
        h = sink.health()
        assert failures[0] == 0 and int(h["tx_errors"]) >= 1 and "injected" in h["last_error"]
        assert sink.alive and not sink.armed and h["disarm_reason"] == "link lost"
        t1 = time.monotonic()
        assert stream_until(sink, lambda: len(wire_pulses(peer, "rc_override", t1)) >= 5), \
            f"five frames after it: {sink.health()}"
        frames = wire_pulses(peer, "rc_override", t1)
        assert all_neutral(frames) and peer.servo[:8] == [1500] * 8
    finally:
        sink.close()


def test_arm_refused_is_reported(peer, vehicle):
    peer.refuse_arm = True
    sink = make_sink(peer, vehicle, "motor_test")
    try:
        sink.arm(True)
        h = sink.health()
        assert not sink.armed and h["ok"] == "false" and h["arm_failure"] == "MAV_RESULT_DENIED"
        stream(sink, 0.2)
        assert not wire_pulses(peer, "motor_test", -1) and peer.servo[:8] == [1500] * 8
    finally:
        sink.close()


def test_autopilot_disarm_drops_our_arm(peer, vehicle):
    """ArduSub ends a motor test and disarms after a 500 ms refresh gap; the sink follows."""
    sink = make_sink(peer, vehicle, "motor_test")
    try:
        sink.arm(True)
        stream(sink, 0.1)
        peer.failsafe_disarm()
        assert wait_for(lambda: not sink.armed, 5.0)
        assert sink.health()["disarm_reason"] == "autopilot reports disarmed"
    finally:
        sink.close()


def sticks_since(peer, t0=-math.inf):
    """(x, y, z, r) of each MANUAL_CONTROL the peer received since monotonic t0."""
    return [(m.x, m.y, m.z, m.r) for _t, m in peer.messages("MANUAL_CONTROL", t0)]


def allocated_setpoints(vehicle, wrench, dof_mask="XYZN"):
    """The setpoints the runner sends for ``wrench`` [N, N m, FRD]: the allocation's thrusts
    through the backward chain (ESC pulses of the T200 model). The default mask asks only for
    the DOF MANUAL_CONTROL has (X, Y, Z, N; ArduSub keeps roll and pitch at trim)."""
    from marine_sim.runtime.setpoints import setpoints_for_commands
    from marine_sim.actuators.allocation import allocate

    act = vehicle.actuators
    return setpoints_for_commands(act, allocate(act, wrench, dof_mask=dof_mask).thrust, "thrust")


# wrenches whose allocation ArduSub's mixer can follow: X, Y, Z (MANUAL_CONTROL has no roll or
# pitch axis; for a yaw moment the allocation also uses the verticals' propeller reaction
# torque, which the mixer's yaw cannot: that shortfall is reported, see below)
WRENCHES = [(20, 0, 0, 0, 0, 0), (0, -15, 0, 0, 0, 0), (0, 0, 25, 0, 0, 0),
            (15, 0, -20, 0, 0, 0)]


@pytest.mark.parametrize("params", [{}, {"JS_GAIN_DEFAULT": 0.8, "JS_THR_GAIN": 0.7,
                                         "ACRO_YAW_P": 4.5}])
@pytest.mark.parametrize("wrench", WRENCHES)
def test_manual_control_gives_the_pulses_the_allocation_asks_for(vehicle, params, wrench):
    """Through ArduSub's own pilot gain and mixer (the peer follows the firmware), each motor's
    pulse is within 10 % (+2 us of stick rounding) of the allocation's ESC pulse: the real
    vehicle gets the thrust the simulated hull gets. Before, 20 N of surge came out as +-26 us
    where the allocation asks for +-110 us (JS_GAIN_DEFAULT 0.5 ignored)."""
    peer = ArduSubPeer(params=params).start()
    sink = make_sink(peer, vehicle, "manual_control")
    try:
        sp = allocated_setpoints(vehicle, wrench)
        assert wait_for(lambda: sink.chain is not None, 3.0), sink.health()
        sink.arm(True)
        assert sink.armed, sink.health()
        want = np.array(sp.pwm) - 1500
        real = np.abs(sp.thrust) > 0.1          # below: inside the T200's dead zone either way

        def followed():
            got = np.array(peer.servo[:8], float) - 1500
            return np.all(np.abs(got - want)[real] <= 0.1 * np.abs(want)[real] + 2.0) and \
                np.all(np.abs(got[~real]) <= 25.0)
        stream(sink, 0.2, sp)
        stream_until(sink, followed, sp=sp)
        got = np.array(peer.servo[:8], float) - 1500
        assert np.all(np.abs(got - want)[real] <= 0.1 * np.abs(want)[real] + 2.0), (got, want)
        assert np.all(np.abs(got[~real]) <= 25.0), (got, want)
        # the sink's own forward model of the chain predicts what the autopilot put out
        assert float(sink.health()["mixer_error_us"]) == pytest.approx(
            np.max(np.abs(got - want)), abs=2.5)
        assert sink.health()["pilot_gain"] == f"{params.get('JS_GAIN_DEFAULT', 0.5):g}"
    finally:
        sink.close()
        peer.stop()


def test_manual_control_refuses_to_arm_before_the_gains_are_read(vehicle):
    """An autopilot that does not answer for JS_THR_GAIN: arming is refused, sticks neutral."""
    peer = ArduSubPeer().start()
    peer.unanswered.add("JS_THR_GAIN")
    sink = make_sink(peer, vehicle, "manual_control")
    try:
        time.sleep(0.3)
        sink.arm(True)
        h = sink.health()
        assert not sink.armed and "JS_THR_GAIN" in h["arm_failure"] and h["ok"] == "false"
        stream(sink, 0.2, allocated_setpoints(vehicle, WRENCHES[0]))
        assert set(sticks_since(peer)) == {(0, 0, 500, 0)} and not peer.armed
    finally:
        sink.close()
        peer.stop()


@pytest.mark.parametrize("wrench", [(0, 0, 0, 6, 0, 0), (0, 0, 0, 0, 0, 4)])
def test_manual_control_says_what_the_mixer_cannot_produce(peer, vehicle, wrench):
    """A roll moment has no MANUAL_CONTROL axis; a yaw moment the allocation spreads over the
    verticals' reaction torque: the shortfall is in health()."""
    sink = make_sink(peer, vehicle, "manual_control")
    try:
        assert wait_for(lambda: sink.chain is not None, 3.0)
        sink.arm(True)
        stream_until(sink, lambda: int(sink.health().get("mixer_shortfalls", 0)) >= 1,
                     sp=allocated_setpoints(vehicle, wrench, dof_mask=None))
        h = sink.health()
        assert float(h["mixer_error_us"]) > 20 and int(h["mixer_shortfalls"]) >= 1, h
    finally:
        sink.close()


def test_manual_control_sticks_are_neutral_while_disarmed(peer, vehicle):
    sink = make_sink(peer, vehicle, "manual_control")
    try:
        sp = allocated_setpoints(vehicle, WRENCHES[0])
        stream_until(sink, lambda: len(sticks_since(peer)) >= 5, sp=sp)
        assert len(sticks_since(peer)) >= 5 and set(sticks_since(peer)) == {(0, 0, 500, 0)}
        assert wait_for(lambda: sink.chain is not None, slack(3.0))
        sink.arm(True)
        stream_until(sink, lambda: sticks_since(peer)[-1] != (0, 0, 500, 0), sp=sp)
        assert sticks_since(peer)[-1] != (0, 0, 500, 0)
        with LatenessProbe() as probe:   # a stick built before the disarm arrives this late
            sink.arm(False)
            t0 = time.monotonic()
            stream(sink, 0.3, sp)
        settle = 1.0 / RATE + probe.allowance(SLACK)
        stream_until(sink, lambda: len(sticks_since(peer, t0 + settle)) >= 3, sp=sp)
        assert set(sticks_since(peer, t0 + settle)) == {(0, 0, 500, 0)} and not peer.armed
    finally:
        sink.close()


def test_motor_test_feeds_the_pilot_input_failsafe(vehicle):
    """Real ArduSub disarms FS_PILOT_TIMEOUT (3 s) after the last MANUAL_CONTROL: a 4 s motor
    test keeps it fed with neutral sticks and is not cut off."""
    peer = ArduSubPeer(pilot_failsafe=True).start()
    sink = make_sink(peer, vehicle, "motor_test")
    try:
        sink.arm(True)
        stream(sink, 4.0)
        assert sink.armed and peer.armed and peer.failsafe_disarms == 0
        assert peer.servo[:8] == expected_wire(PWM)
        assert "on: disarms 3 s" in sink.health()["pilot_input_failsafe"]
    finally:
        sink.close()
        peer.stop()


def test_close_waits_for_the_disarm_ack_on_tcp(vehicle):
    """SITL's GCS port is TCP: the DISARM is acknowledged before the socket closes (it was lost
    in 3 of 9 closes when the socket was dropped with input unread), 5 closes in a row."""
    for _ in range(5):
        peer = ArduSubPeer(transport="tcp").start()
        channels = tuple(ThrusterChannel(f"t{k}", k) for k in range(1, 9))
        hw = HardwareConfig("rig.yaml", "bluerov2_heavy", "mavlink", RATE, *timeouts(),
                            channels, mavlink=MavlinkLink(f"tcp:127.0.0.1:{peer.port}",
                                                          output="motor_test"))
        sink = MavlinkSink(hw, vehicle)
        sink.open()
        try:
            assert wait_for(lambda: sink.health()["link"] == "up", slack(3.0))
            sink.arm(True)
            stream(sink, 0.2)
            sink.close()
            assert sink.disarm_ack == "MAV_RESULT_ACCEPTED"
            assert not peer.armed and not peer.arming_armed       # not the stuck state
        finally:
            sink.close()
            peer.stop()


def test_tcp_link_reopens_after_the_autopilot_restarts(vehicle):
    """SITL's GCS port is TCP: the sink reconnects with back-off and stays disarmed."""
    first = ArduSubPeer(transport="tcp").start()
    port = first.port
    channels = tuple(ThrusterChannel(f"t{k}", k) for k in range(1, 9))
    hw = HardwareConfig("rig.yaml", "bluerov2_heavy", "mavlink", RATE, *timeouts(), channels,
                        mavlink=MavlinkLink(f"tcp:127.0.0.1:{port}", output="rc_override",
                                            heartbeat_rate=5.0))
    sink = MavlinkSink(hw, vehicle)
    sink.open()
    second = None
    try:
        assert wait_for(lambda: sink.health()["link"] == "up", slack(3.0))
        sink.arm(True)
        assert stream_until(sink, lambda: first.servo[:8] == COMMANDED_TCP,
                            sp=setpoints(COMMANDED_TCP)), f"driven: {sink.health()}"
        first.stop()                                   # the autopilot goes away
        assert wait_for(lambda: sink.health()["link"] == "lost",
                        hw.link_timeout + slack(0.5))
        assert not sink.armed
        second = ArduSubPeer(transport="tcp", port=port).start()
        assert wait_for(lambda: sink.health()["link"] == "up", 10.0)
        assert int(sink.health()["opens"]) >= 2
        stream(sink, 0.3, setpoints(COMMANDED_TCP))
        frames = wire_pulses(second, "rc_override", -1)
        assert frames and all_neutral(frames)             # disarmed until re-armed
    finally:
        sink.close()
        if second is not None:
            second.stop()


@pytest.mark.parametrize("output", ["motor_test", "rc_override"])
def test_thruster_test_spins_one_thruster_through_ardusub(peer, tmp_path, capsys, output):
    """`marine-sim thruster-test` on a MAVLink file: waits for the heartbeat, arms, puts the
    one pulse on its output (SERVO2 for t2: motor test param1 1, ArduSub's 0-based index),
    checks the read-back and ends with neutral and an acknowledged DISARM."""
    from marine_sim.cli.main import main

    path = ardusub_rig_file(tmp_path, peer.port, output)
    t0 = time.monotonic()
    assert main(["thruster-test", str(path), "--thruster", "t2", "--pwm", "1650",
                 "--duration", "0.6", "--arm"]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "read-back: t2 sent 1650 us, autopilot reports 1650 us" in out, out
    assert "DISARM MAV_RESULT_ACCEPTED" in out
    frames = wire_pulses(peer, output, t0)
    assert any(f.get(2) == 1650 for _t, f in frames)
    assert all(v == 1500 for _t, f in frames for ch, v in f.items() if ch != 2)
    if output == "motor_test":
        assert {int(m.param1) for _t, m in peer.messages("COMMAND_LONG", t0)
                if m.command == 209} == {0, 1, 2, 3, 4, 5, 6, 7}
    assert wait_for(lambda: peer.servo[:8] == [1500] * 8 and not peer.armed, 5.0), peer.servo


class MisbehavingPeer(ArduSubPeer):
    """An autopilot whose outputs are not what was asked: ``shift`` moves each motor test
    to the next output (as a 1-based sink on a 0-based ArduSub did); ``refuse`` fails every
    motor test; ``stay_disarmed`` ACKs the ARM without arming (the stuck state)."""

    def __init__(self, mode, **kw):
        super().__init__(**kw)
        self.mode = mode

    def _command(self, msg, now):
        if msg.command == mav2.MAV_CMD_COMPONENT_ARM_DISARM and msg.param1 == 1 \
                and self.mode == "stay_disarmed":
            self.arming_armed = True
            return mav2.MAV_RESULT_ACCEPTED
        if msg.command == mav2.MAV_CMD_DO_MOTOR_TEST and self.mode == "refuse":
            return mav2.MAV_RESULT_FAILED
        if msg.command == mav2.MAV_CMD_DO_MOTOR_TEST and self.mode == "shift":
            msg.param1 += 1
        return super()._command(msg, now)


@pytest.mark.parametrize("mode, says", [
    ("shift", r"thruster-test FAILED.*SERVO2 \(t2\) reports 1500 us, sent 1650 us"),
    ("refuse", "thruster-test FAILED.*refused"),
    ("stay_disarmed", "arming failed.*HEARTBEAT does not say armed"),
])
def test_thruster_test_fails_when_the_autopilot_did_not_do_it(tmp_path, capsys, mode, says):
    """It printed "link up (armed)" and exited 0 while its own read-back disagreed, every motor
    test was refused, or the autopilot was not armed: now exit 1 saying which."""
    from marine_sim.cli.main import main

    peer = MisbehavingPeer(mode).start()
    try:
        path = ardusub_rig_file(tmp_path, peer.port, "motor_test")
        assert main(["thruster-test", str(path), "--thruster", "t2", "--pwm", "1650",
                     "--duration", "0.5", "--arm"]) != 0
        err = capsys.readouterr().err
        assert re.search(says, err) and ("FAILED" in err or "arming failed" in err), err
    finally:
        peer.stop()


def test_thruster_test_without_an_autopilot_is_a_clear_error(tmp_path, capsys):
    from marine_sim.cli.main import main

    import socket
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:   # a port nobody answers on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        lines = ["vehicle: bluerov2_heavy", "backend: mavlink", "mavlink:",
                 f"  connection: udpout:127.0.0.1:{port}", "  output: rc_override",
                 "thrusters:", "  - {name: t1, servo: 1, command: pwm}"]
        path = tmp_path / "rig.yaml"
        path.write_text("\n".join(lines) + "\n")
        assert main(["thruster-test", str(path), "--thruster", "t1", "--pwm", "1600",
                     "--duration", "0.5", "--arm"]) == 2
    err = capsys.readouterr().err
    assert "no answer" in err and "nothing was armed" in err and "link lost" in err


def test_thruster_test_over_a_stalled_ardusub_stops_and_says_it_is_stuck(tmp_path, capsys):
    """ArduSub frozen (as SIGSTOP freezes SITL) for longer than the link timeout in the middle
    of a motor test: on resume its motor test has timed out and its motors are disarmed behind
    its arming state. thruster-test stops at once, exits 1 and says plainly that nothing spins
    and the autopilot must be rebooted; it never reports the read-back of a spinning test. A
    later ARM is acknowledged, but the sink sees the HEARTBEAT stay disarmed and refuses."""
    import threading

    from marine_sim.backends.hardware import load_hardware
    from marine_sim.cli.main import main

    peer = ArduSubPeer().start()
    try:
        path = ardusub_rig_file(tmp_path, peer.port, "motor_test")     # link timeout 0.6 s
        spinning = threading.Event()

        def stall_when_spinning():
            if wait_for(lambda: peer.servo[1] == 1650, 10.0):
                spinning.set()
                peer.stall(1.5)
        threading.Thread(target=stall_when_spinning, daemon=True).start()
        assert main(["thruster-test", str(path), "--thruster", "t2", "--pwm", "1650",
                     "--duration", "6", "--arm"]) == 1
        captured = capsys.readouterr()
        assert spinning.is_set()
        assert "thruster-test FAILED: motor test ended behind our back" in captured.err
        assert "nothing spins now" in captured.err and "Reboot it" in captured.err
        assert ("stopped: no longer armed" in captured.out or "link lost" in captured.out) \
            and "read-back" not in captured.out
        assert wait_for(lambda: peer.arming_armed and not peer.motors_armed, 2.0)  # stuck
        sink = MavlinkSink(load_hardware(path), load_vehicle("bluerov2_heavy"))
        sink.open()
        try:
            assert wait_for(lambda: sink.health()["link"] == "up", 2.0)
            sink.arm(True)
            assert not sink.armed and "stuck after a motor-test timeout" in \
                sink.health()["arm_failure"]
        finally:
            sink.close()
    finally:
        peer.stop()


def test_thruster_test_chooses_the_connection_of_a_bare_sitl(capsys):
    """The shipped motor-test file listens on udpin:...:14550; a bare ArduSub SITL serves its
    MAVLink on TCP 5760. --connection picks that (here the peer's TCP port) and the test runs."""
    from marine_sim.cli.main import main

    peer = ArduSubPeer(transport="tcp").start()
    try:
        assert main(["thruster-test", "bluerov2_heavy_ardusub", "--thruster", "t1", "--pwm",
                     "1600", "--duration", "0.5", "--arm",
                     "--connection", f"tcp:127.0.0.1:{peer.port}"]) == 0, capsys.readouterr().err
        out = capsys.readouterr().out
        assert f"on tcp:127.0.0.1:{peer.port}" in out
        assert "read-back: t1 sent 1600 us, autopilot reports 1600 us" in out
    finally:
        peer.stop()


def test_connection_option_is_for_mavlink_files_only(capsys):
    from marine_sim.cli.main import main

    assert main(["thruster-test", "bluerov2_heavy_dronecan", "--thruster", "t1", "--pwm",
                 "1600", "--arm", "--connection", "tcp:127.0.0.1:5760"]) != 0
    assert "--connection applies to backend mavlink only" in capsys.readouterr().err
