"""The ArduSub test peer against the recordings of the real ArduSub 4.1 SITL binary
(test/data/traces/, described in its README): the same stimuli (ARM, MANUAL_CONTROL sticks, motor tests by
0-based index, the refresh stopped, DISARM) must give what the binary gave: the pulses of
each phase, the ACK results, the "Motor test timed out!" text and the stuck DISARM after a
motor-test timeout."""
from __future__ import annotations

import gzip
import json
import time
from pathlib import Path

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

from peers.mavlink_peer import ArduSubPeer  # noqa: E402
from support.timing import slack, wait_until  # noqa: E402

# the real binaries' recordings (test/data/traces/README.md)
TRACES = Path(__file__).resolve().parents[1] / "data" / "traces"


def trace(name):
    path = TRACES / name
    if not path.is_file():
        pytest.skip(f"no trace {path}")
    with gzip.open(path, "rt") as f:
        return [json.loads(line) for line in f]


class Gcs:
    """sysid 255 / compid 190 on the peer's UDP port, as the traces' pymavlink GCS."""

    def __init__(self, peer):
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{peer.port}",
                                               source_system=255, source_component=190)
        self.peer = peer

    def command(self, command, *params):
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, command, 0, *p)
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            msg = self.conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.1)
            if msg is not None and msg.command == command:
                return msg.result
        raise AssertionError(f"no COMMAND_ACK for {command}")

    def sticks(self, x, y, z, r, seconds=0.3):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.conn.mav.manual_control_send(1, x, y, z, r, 0)
            time.sleep(0.05)

    def close(self):
        self.conn.close()


@pytest.fixture
def peer_gcs():
    peer = ArduSubPeer().start()
    gcs = Gcs(peer)
    gcs.conn.mav.heartbeat_send(6, 8, 0, 0, 4)
    yield peer, gcs
    gcs.close()
    peer.stop()


def phase_pulses(records):
    """{stick values: SERVO1..8 of the last servo packet before the next stick change}."""
    out, current = {}, None
    for r in records:
        if r.get("event", "").startswith("manual_control "):
            current = tuple(int(v) for v in r["event"].split()[1].split(","))
        elif "pwm" in r and current is not None:
            out[current] = r["pwm"][:8]
    return out


def test_manual_control_pulses_match_the_real_ardusub(peer_gcs):
    peer, gcs = peer_gcs
    recorded = phase_pulses(trace("ardusub_boot_arm_manual.jsonl.gz"))
    assert len(recorded) >= 5
    gcs.sticks(0, 0, 500, 0)
    assert gcs.command(400, 1, 21196) == 0
    for sticks, pulses in recorded.items():
        gcs.sticks(*sticks)
        wait_until(lambda: peer.servo[:8] == pulses, slack(1.0))   # its thread may be behind
        assert peer.servo[:8] == pulses, sticks
    assert gcs.command(400, 0, 21196) == 0 and peer.servo[:8] == [1500] * 8


def test_motor_test_indices_acks_and_stuck_disarm_match_the_real_ardusub(peer_gcs):
    peer, gcs = peer_gcs
    records = trace("ardusub_motor_test.jsonl.gz")
    sent = [r for r in records if r.get("event") == "motor_test sent"]
    acks = [r["COMMAND_ACK"] for r in records if r.get("COMMAND_ACK", {}).get("command") == 209]
    assert len(sent) == len(acks) == 32
    servo = [r["SERVO_OUTPUT_RAW"]["servo1_8"] for r in records if "SERVO_OUTPUT_RAW" in r]
    gcs.sticks(0, 0, 500, 0, seconds=0.1)
    assert gcs.command(400, 1, 21196) == 0
    by_index = {}
    for r, ack in zip(sent, acks):
        index = int(r["param1"])
        result = gcs.command(209, index, 1, 1600, 1, 0, 2)
        assert result == ack["result"], (index, result, ack)
        by_index[index] = list(peer.servo[:8])
        time.sleep(0.02)
    # a test writes only its own output; earlier ones hold (the binary's read-back)
    assert by_index[0] == [1600] + [1500] * 7
    assert by_index[1] == [1600, 1600] + [1500] * 6
    assert by_index[7] == [1600, 1600] + [1500] * 5 + [1600] == by_index[8]
    assert [1600, 1600, 1500, 1500, 1500, 1500, 1500, 1600] in servo
    # refresh stopped: the 500 ms timeout; its text, then a while more to see it said once
    texts, end = [], time.monotonic() + 0.5 + slack(1.0)
    while time.monotonic() < end:
        msg = gcs.conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.05)
        if msg is not None:
            texts.append(msg.text)
            end = min(end, time.monotonic() + 0.3)
    wait_until(lambda: peer.servo[:8] == [1500] * 8 and not peer.armed, slack(1.0))
    assert peer.servo[:8] == [1500] * 8 and not peer.armed
    stopped = next(r["t_wall"] for r in records if r.get("event") == "motor_test refresh stopped")
    said = [r["text"] for r in records if r.get("event") == "statustext" and r["t_wall"] > stopped]
    assert said[:1] == ["Motor test timed out!"] == texts        # what the binary says, once
    assert servo[-1] == [1500] * 8
    disarm = [r for r in records if r.get("COMMAND_ACK", {}).get("command") == 400]
    assert disarm[-1]["COMMAND_ACK"]["result"] == mav2.MAV_RESULT_FAILED
    assert gcs.command(400, 0, 21196) == mav2.MAV_RESULT_FAILED        # the stuck state
