"""The MAVLink sink against a real ArduSub SITL binary (once per binary that
MARINE_SIM_ARDUSUB_SITL / MARINE_SIM_ARDUSUB47_SITL point at, skipped without;
docs/sitl-builds.md says how to build one; `make sitl-test` runs these in a private network
namespace; the ``ardusub`` fixture is conftest.py's).

ArduSub runs with a trivial JSON physics (the vehicle never moves: these tests look at what
the autopilot puts out), its GCS port TCP 5760 is the sink's link, and SERVO_OUTPUT_RAW is the
read-back: a motor test spins exactly the output asked, the closing DISARM lands (ArduSub is
not left in its stuck state: a second session arms), and manual_control's sticks make the
real mixer put out the allocation's pulses."""
from __future__ import annotations

import json
import socket
import struct
import threading
import time

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from support.timing import slack, wait_until  # noqa: E402

from marine_sim.runtime.setpoints import setpoints_for_commands  # noqa: E402
from marine_sim.actuators.allocation import allocate  # noqa: E402
from marine_sim.backends.hardware import parse_hardware  # noqa: E402
from marine_sim.backends.mavlink_sink import MavlinkSink  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402


class StillPhysics(threading.Thread):
    """SITL's JSON physics peer on UDP 127.0.0.1:9002: one reply per servo packet, the
    vehicle at rest 0.5 m down (time advancing 1/frame_rate a frame)."""

    def __init__(self):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 9002))
        self.sock.settimeout(0.2)
        self.stop = threading.Event()
        self.frames = 0

    def run(self):
        t = 0.0
        while not self.stop.is_set():
            try:
                data, addr = self.sock.recvfrom(1024)
            except socket.timeout:
                continue
            if len(data) != 40 or struct.unpack("<H", data[:2])[0] != 18458:
                continue
            rate = struct.unpack("<HHI", data[:8])[1]
            t += 1.0 / max(rate, 1)
            self.frames += 1
            reply = {"timestamp": t, "imu": {"gyro": [0, 0, 0], "accel_body": [0, 0, -9.80665]},
                     "position": [0, 0, 0.5], "attitude": [0, 0, 0], "velocity": [0, 0, 0]}
            self.sock.sendto(("\n" + json.dumps(reply, separators=(",", ":")) + "\n").encode(),
                             addr)

    def close(self):
        self.stop.set()
        self.join(timeout=2)
        self.sock.close()


@pytest.fixture
def still_ardusub(ardusub, tmp_path):
    """A fresh ArduSub SITL (fresh eeprom in tmp_path) with the still physics; the SITL
    process is killed by conftest's registry on every path, the physics here."""
    physics = StillPhysics()
    physics.start()
    try:
        ardusub(tmp_path)
        yield physics
    finally:
        physics.close()


LINK_TIMEOUT = 3.0     # [s wall] the sink's, on a quiet machine


def link_timeout() -> float:
    """The sink's link timeout [s wall]: LINK_TIMEOUT stretched by the load now. ArduSub sends
    HEARTBEAT at 1 Hz of its own time, and its time runs slower than the wall clock on a
    loaded machine (lockstep with the still physics, a thread of this process: at load 16-18
    ArduSub's HEARTBEATs came more than 3 s apart and the sink, rightly for a real vehicle,
    called the link lost, dropped its arm and put out neutral)."""
    return slack(LINK_TIMEOUT)


def sink_for(output, timeout=None):
    hw = parse_hardware({
        "vehicle": "bluerov2_heavy", "backend": "mavlink", "command_rate": 10,
        "stale_timeout": 0.5, "link_timeout": timeout or link_timeout(),
        "mavlink": {"connection": "tcp:127.0.0.1:5760", "output": output},
        "thrusters": [{"name": f"t{k}", "servo": k, "command": "pwm"} for k in range(1, 9)]},
        "sitl-rig.yaml")
    vehicle = load_vehicle("bluerov2_heavy")
    return MavlinkSink(hw, vehicle), vehicle


def arm_when_ready(sink, physics=None, timeout=60.0):
    """Arm once ArduSub has booted: 5 s of its time (it refuses motor tests, silently, in its
    first 2 s, and its outputs read 1000 us through the boot) and its link up."""
    end = time.monotonic() + timeout
    while physics is not None and physics.frames < 5 * 1200 and time.monotonic() < end:
        time.sleep(0.1)
    while time.monotonic() < end:
        if sink.health()["link"] == "up":
            sink.arm(True)
            if sink.armed:
                return
        time.sleep(1.0)
    raise AssertionError(f"ArduSub did not arm: {sink.health()}")


def one_thruster(vehicle, name, pulse):
    act = vehicle.actuators
    cmd = [1500.0] * act.n_thrusters
    cmd[act.thruster_names.index(name)] = pulse
    return setpoints_for_commands(act, cmd, "pwm")


def hold(sink, sp, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        sink.write(sp, 0.0)
        time.sleep(0.05)


def test_motor_test_spins_exactly_the_asked_output_and_the_disarm_lands(still_ardusub):
    sink, vehicle = sink_for("motor_test")
    sink.open()
    try:
        arm_when_ready(sink, still_ardusub)
        for name, servo in (("t1", 1), ("t3", 3), ("t8", 8)):
            sp = one_thruster(vehicle, name, 1600.0)
            hold(sink, sp, 0.3)
            want = [1600 if k == servo else 1500 for k in range(1, 9)]
            assert wait_until(lambda: list(sink.servo_reading()[0][:8]) == want, slack(3.0),
                              step=0.05), (name, sink.servo_reading(), {k: v for k, v in sink.health().items() if not k.startswith(('param', 'servo.'))})
            hold(sink, sp, 0.5)
            assert list(sink.servo_reading()[0][:8]) == want
        h = sink.health()
        assert h.get("motor_test_denied", "0") == "0" and h["ack.209"] == "MAV_RESULT_ACCEPTED"
    finally:
        sink.close()
    assert sink.disarm_ack == "MAV_RESULT_ACCEPTED"
    # not stuck: a new session arms the motors (HEARTBEAT armed), then disarms cleanly
    time.sleep(1.0)
    again, _v = sink_for("rc_override")
    again.open()
    try:
        arm_when_ready(again, timeout=slack(20.0))
        assert wait_until(lambda: again.health()["autopilot_armed"] == "true", slack(5.0)), \
            again.health()
    finally:
        again.close()
    assert again.disarm_ack == "MAV_RESULT_ACCEPTED"


def test_manual_control_puts_out_the_allocations_pulses(still_ardusub):
    """MANUAL mode, JS_GAIN_DEFAULT and JS_THR_GAIN as the autopilot has them: 20 N of surge
    and 25 N of heave come out within 10 % (+2 us) of the allocation's ESC pulses."""
    sink, vehicle = sink_for("manual_control")
    act = vehicle.actuators
    sink.open()
    try:
        assert wait_until(lambda: sink.chain is not None, 60.0), sink.health()
        arm_when_ready(sink, still_ardusub)
        for wrench in ((20, 0, 0, 0, 0, 0), (0, 0, 25, 0, 0, 0), (15, 0, -20, 0, 0, 0)):
            thrust = allocate(act, wrench, dof_mask="XYZN").thrust
            sp = setpoints_for_commands(act, thrust, "thrust")
            want = sp.pwm - 1500
            real = np.abs(thrust) > 0.1

            def close_enough():
                got = sink.servo_reading()[0][:8] - 1500
                return bool(np.all(np.abs(got - want)[real]
                                   <= 0.1 * np.abs(want)[real] + 2.0))
            hold(sink, sp, 0.5)
            ok = False
            end = time.monotonic() + slack(3.0)
            while not ok and time.monotonic() < end:
                hold(sink, sp, 0.1)
                ok = close_enough()
            assert ok, (wrench, sink.servo_reading()[0][:8], sp.pwm)
        assert sink.health()["pilot_gain"] == "0.5"
    finally:
        sink.close()
    assert sink.disarm_ack == "MAV_RESULT_ACCEPTED"


def test_an_ardusub_stalled_mid_motor_test_is_said_stuck_and_nothing_spins(ardusub, tmp_path):
    """ArduSub frozen (SIGSTOP) 1 s longer than the sink's link timeout, while a motor test
    spins SERVO2: the sink loses the link and stops its tests, so on resume ArduSub times the
    test out and disarms its motors behind its arming state. The sink says so
    (motor_test_lost), stays disarmed and nothing spins; a new ARM is held only if ArduSub's
    HEARTBEAT then says armed."""
    import os
    import signal

    physics = StillPhysics()
    physics.start()
    try:
        proc = ardusub(tmp_path)
        timeout = link_timeout()
        sink, vehicle = sink_for("motor_test", timeout)
        sink.open()
        try:
            arm_when_ready(sink, physics)
            sp = one_thruster(vehicle, "t2", 1600.0)
            hold(sink, sp, 0.5)
            assert wait_until(lambda: sink.servo_reading()[0][1] == 1600, slack(3.0),
                              step=0.05)
            os.killpg(proc.pid, signal.SIGSTOP)
            try:
                hold(sink, sp, timeout + 1.0)
            finally:
                os.killpg(proc.pid, signal.SIGCONT)
            end = time.monotonic() + slack(20.0)
            while time.monotonic() < end and not (sink.health()["link"] == "up"
                                                   and sink.motor_test_lost):
                hold(sink, sp, 0.2)
            h = sink.health()
            print(f"\nstalled ArduSub: {h['motor_test_lost'][:120]}...; disarm_reason "
                  f"{h['disarm_reason']}, autopilot armed {h['autopilot_armed']}")
            assert "Reboot it" in h["motor_test_lost"] and not sink.armed
            assert wait_until(lambda: list(sink.servo_reading()[0][:8]) == [1500] * 8,
                              slack(5.0)), (sink.servo_reading(), sink.health())
            # a new ARM: in one run ArduSub ACKed it and its HEARTBEAT stayed disarmed (the
            # sink refused: "stuck ... reboot it"), in another its HEARTBEAT said armed; what
            # the sink holds is what the HEARTBEAT says, either way
            sink.arm(True)
            h = sink.health()
            print(f"re-arm: armed {sink.armed}, arm_failure {h['arm_failure']!r}")
            assert sink.armed == (h["autopilot_armed"] == "true") or "stuck" in h["arm_failure"]
        finally:
            sink.close()
    finally:
        physics.close()


def test_thruster_test_reaches_a_bare_sitl_with_connection(still_ardusub, capsys):
    """The shipped motor-test file (udpin:...:14550) with --connection tcp:127.0.0.1:5760."""
    from marine_sim.cli.main import main

    deadline = time.monotonic() + 60
    while still_ardusub.frames < 5 * 1200 and time.monotonic() < deadline:
        time.sleep(0.1)                # ArduSub refuses motor tests in its first seconds
    assert main(["thruster-test", "bluerov2_heavy_ardusub", "--thruster", "t3", "--pwm",
                 "1600", "--duration", "1", "--arm",
                 "--connection", "tcp:127.0.0.1:5760"]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "read-back: t3 sent 1600 us, autopilot reports 1600 us" in out, out
