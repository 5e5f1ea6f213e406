"""The real `simulator` node (subprocess) with backend:=mavlink drives a pymavlink ArduSub peer
on 127.0.0.1 through RC_CHANNELS_OVERRIDE: neutral while disarmed, the commanded pulses once
armed through the `arm` service, neutral and a failing diagnostic when the autopilot's
heartbeat stops."""
from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("pymavlink")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

from peers.mavlink_peer import ArduSubPeer, ardusub_rig_file as rig  # noqa: E402
from support.ros_tools import SimProcess, wait_for  # noqa: E402
from support.timing import slack  # noqa: E402

NEUTRAL = 1500


def test_node_drives_ardusub_over_mavlink(ros, tmp_path):
    peer = ArduSubPeer().start()
    p = SimProcess("vehicle:=bluerov2_heavy", "backend:=mavlink", "command_mode:=pwm",
                   f"hardware:={rig(tmp_path, peer.port)}", "diagnostics_rate:=5.0",
                   "command_timeout:=1.0")
    diag = ros.subscribe(DiagnosticArray, "/diagnostics", best_effort=False)
    pub = ros.publisher(Float64MultiArray, "thrusters/cmd")
    cmd = [1600.0, 1400.0, 1500.0, 1500.0, 1550.0, 1500.0, 1500.0, 1500.0]

    def drive(seconds, until=lambda: False):
        """Publish cmd at 20 Hz (a controller) for ``seconds`` or until ``until()``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            pub.publish(Float64MultiArray(data=cmd))
            time.sleep(0.05)
    try:
        wait_for(lambda: len(diag) >= 1 or not p.alive(), 60, what="diagnostics")
        assert p.alive(), p.output()
        wait_for(lambda: pub.get_subscription_count() > 0, 10, what="command subscription")
        wait_for(lambda: peer.messages("HEARTBEAT"), 10, what="the node's heartbeat")
        drive(0.5)                                # disarmed: only neutral on our channels
        assert peer.servo[:8] == [NEUTRAL] * 8 and not peer.armed
        r = ros.call(SetBool, "arm", SetBool.Request(data=True))
        assert r.success and "ARMED" in r.message, r.message + p.output()
        assert peer.armed
        drive(slack(10.0), until=lambda: peer.servo[:8] == [int(c) for c in cmd])
        assert peer.servo[:8] == [int(c) for c in cmd]
        peer.heartbeat_enabled = False            # the autopilot goes silent: link lost
        t0 = time.monotonic()
        while peer.servo[0] != NEUTRAL and time.monotonic() - t0 < slack(3.0):
            pub.publish(Float64MultiArray(data=cmd))
            time.sleep(0.05)
        assert peer.servo[:8] == [NEUTRAL] * 8
        wait_for(lambda: {kv.key: kv.value for kv in diag.last().status[0].values}
                 ["backend_ok"] == "false", 5, what="backend_ok false in /diagnostics")
    finally:
        ros.unsubscribe_all()
        assert p.stop() == 0, p.output()
        peer.stop()


def test_node_sends_cmd_wrench_through_ardusubs_mixer(ros, tmp_path):
    """output manual_control: cmd_wrench is allocated for the simulated hull as always, and
    the sticks are solved so that ArduSub's own gain and mixer (the peer follows the firmware)
    put out the allocation's pulses: 30 N of surge gives the horizontals at least 0.9 of the
    bollard allocation's pulses (not the ~1/4 of a stick scaling that ignored the pilot gain);
    neutral sticks once the command is stale."""
    from marine_sim.runtime.setpoints import setpoints_for_commands
    from marine_sim.actuators.allocation import allocate
    from marine_sim.vehicle.file import load_vehicle

    act = load_vehicle("bluerov2_heavy").actuators
    surge = 30.0
    bollard = setpoints_for_commands(act, allocate(act, (surge, 0, 0, 0, 0, 0)).thrust,
                                     "thrust").pwm - NEUTRAL
    peer = ArduSubPeer().start()
    p = SimProcess("vehicle:=bluerov2_heavy", "backend:=mavlink",
                   f"hardware:={rig(tmp_path, peer.port, 'manual_control')}",
                   "command_timeout:=0.5")
    pub = ros.publisher(WrenchStamped, "cmd_wrench")

    def sticks():
        got = peer.messages("MANUAL_CONTROL")
        return (lambda m: (m.x, m.y, m.z, m.r))(got[-1][1]) if got else None

    def horizontals_follow():
        out = np.array(peer.servo[:4], float) - NEUTRAL
        return bool(np.all(np.sign(out) == np.sign(bollard[:4]))
                    and np.all(np.abs(out) >= 0.9 * np.abs(bollard[:4])))

    def drive(seconds, until=lambda: False):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            m = WrenchStamped()
            m.header.frame_id = "base_link"
            m.wrench.force.x = surge
            pub.publish(m)
            time.sleep(0.05)
    try:
        wait_for(lambda: pub.get_subscription_count() > 0 or not p.alive(), 60,
                 what="cmd_wrench subscription")
        assert p.alive(), p.output()
        wait_for(lambda: sticks() is not None, 10, what="MANUAL_CONTROL from the node")
        drive(0.5)
        assert sticks() == (0, 0, 500, 0) and not peer.armed       # disarmed: neutral sticks
        r = ros.call(SetBool, "arm", SetBool.Request(data=True))
        assert r.success, r.message + p.output()
        drive(slack(10.0), until=horizontals_follow)
        assert horizontals_follow(), (peer.servo[:8], bollard)
        assert all(abs(v - NEUTRAL) <= 30 for v in peer.servo[4:8]), peer.servo
        wait_for(lambda: sticks() == (0, 0, 500, 0), 5, what="neutral sticks once stale")
    finally:
        ros.unsubscribe_all()
        assert p.stop() == 0, p.output()
        peer.stop()
