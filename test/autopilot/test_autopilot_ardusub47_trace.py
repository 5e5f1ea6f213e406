"""The real ArduSub 4.7.0-dev JSON exchange with our link
(test/data/traces/ardusub47_boot_arm_manual.jsonl.gz, recorded by
test/sitl/record_ardusub_trace.py; test/data/traces/README.md), replayed into a fresh link in
CI without the binary: the same plant gives the same replies to the recorded servo packets
(timestamp and position, to the 9 significant digits of the wire), the packets are 4.7's
lockstep (16-channel form, 1200 Hz, one packet per frame, frame_count from 0 with no gap), the
boot's 0 us frames and the neutral 1500 us leave the Heavy undriven, and the recorded sticks put out the closed
forms of ArduSub/joystick.cpp through the vectored-6DOF mixer: forward x = +500 at JS_GAIN 0.5
-> 1500 -+ 0.4 * 0.5 * 500 on SERVO1..4, and the dive (z = 200) equal pulses above 1500 on the
four verticals, and the vehicle goes north and down."""
import numpy as np
import pytest

from marine_sim.autopilot.ardupilot_json import MAGIC_16
from support.ardupilot_trace import neutral_twin_positions, phase_displacement, read_records, \
    replay_servo_packets

TRACE = "ardusub47_boot_arm_manual.jsonl.gz"
START = (0.0, 0.0, 5.0)      # the recording's plant (record_ardusub_trace.py)
SEED = 1
GAIN = 0.5                   # JS_GAIN_DEFAULT of that tree's sub.parm defaults


@pytest.fixture(scope="module")
def replayed():
    """Every recorded packet replayed; (records, [(record, our reply now)], link)."""
    recs = read_records(TRACE)
    servo = [r for r in recs if "pwm" in r]
    link, replies = replay_servo_packets(
        ((r["magic"], r["rate"], r["fc"], r["pwm"]) for r in servo), seed=SEED, start=START)
    return recs, list(zip(servo, replies)), link


def test_the_replies_are_what_the_link_sent_the_real_binary(replayed):
    _recs, out, link = replayed
    checked = 0
    for rec, reply in out:
        if "reply" in rec:
            want = rec["reply"]
            assert reply["timestamp"] == pytest.approx(want["timestamp"], abs=1e-9)
            assert reply["position"] == pytest.approx(want["position"], rel=1e-8, abs=1e-9)
            checked += 1
    assert checked >= len(out) // 10 and link.status.bad_packets == 0


def test_the_packets_are_lockstep_16_channels_at_1200_hz(replayed):
    _recs, out, link = replayed
    fcs = [rec["fc"] for rec, _ in out]
    assert fcs == list(range(len(fcs)))                  # one packet per frame, none resent
    assert {rec["magic"] for rec, _ in out} == {MAGIC_16}
    assert {rec["rate"] for rec, _ in out} == {1200}
    assert link.status.duplicates == 0 and link.status.restarts == 0


def test_boot_frames_leave_it_undriven_and_the_sticks_give_the_closed_forms(replayed):
    recs, out, _link = replayed
    # 4.7.0-dev boots with 1500 on SERVO1..8 for a few frames, then 0 (no pulse; 4.1-dev put
    # out 1000 us) while it calibrates, then 1500 (disarmed, and armed with neutral sticks)
    zero = [k for k, (rec, _) in enumerate(out) if rec["pwm"][:8] == [0] * 8]
    assert len(zero) > 1200 and zero == list(range(zero[0], zero[-1] + 1))
    driven = next(k for k, (rec, _) in enumerate(out) if rec["pwm"][:8] not in ([0] * 8,
                                                                                   [1500] * 8))
    assert driven > zero[-1] + 1200          # over 1 s of 1500 before the sticks move it
    twin = neutral_twin_positions(seed=SEED, start=START, frames=driven,
                                  at=(driven - 1,))       # the same frames, neutral pulses
    assert np.abs(np.subtract(out[driven - 1][1]["position"], twin[driven - 1])).max() < 1e-7

    pwms, positions = [rec["pwm"] for rec, _ in out], [reply["position"] for _, reply in out]

    def phase(pwm8):
        held, moved = phase_displacement(pwms, positions, pwm8)
        assert held > 600, (pwm8, held)                  # held for over 0.5 s
        return moved
    d = 0.4 * GAIN * 500
    forward = phase([1500 - d, 1500 - d, 1500 + d, 1500 + d] + [1500] * 4)
    assert forward[0] > 0.05 and abs(forward[1]) < 0.2 * forward[0]      # north
    events = [r["event"] for r in recs if "event" in r]
    assert "manual_control 0,0,200,0" in events
    dive_pwm = [rec["pwm"][:8] for rec, _ in out
                if rec["pwm"][:4] == [1500] * 4 and min(rec["pwm"][4:8]) > 1500]
    verticals = max(set(map(tuple, dive_pwm)), key=dive_pwm.count)
    assert len(set(verticals[4:])) == 1                   # all four verticals alike
    dive = phase(list(verticals))
    assert dive[2] > 0.05 and np.abs(dive[:2]).max() < 0.2 * dive[2]      # down
