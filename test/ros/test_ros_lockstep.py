"""Lockstep you can trust: two identical lockstep runs record bit-identical /odom.

The rule under test (marine_sim.runtime.runner): the simulator waits for the controller before time
starts; a period ends only when the controller's reply for it has arrived (every topic of
`lockstep_inputs`, or any one; cmd_wrench stamped with the period's sim time); commands are
taken in only at that release, so surplus messages never buy steps.
"""
import importlib.util
import math
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from geometry_msgs.msg import WrenchStamped  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from support.mission_run import run_mission  # noqa: E402
from support.ros_tools import SimProcess, publish_until, wait_for  # noqa: E402

RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


def odom_records(path):
    """[(log time ns, CDR bytes)] of /odom in an MCAP file."""
    with open(path, "rb") as f:
        return [(m.log_time, m.data) for _, _, m in make_reader(f).iter_messages(
            topics=["/odom"])]


def t_of(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_mission_twice_gives_bit_identical_odometry(mission, tmp_path):
    runs = []
    for r, out in (mission, (run_mission(tmp_path), tmp_path)):   # the shared run, then one more
        assert r.returncode == 0, r.stdout + r.stderr
        runs.append(odom_records(out / "mission.mcap"))
    assert len(runs[0]) > 2000
    # the controller does not answer the odometry at END (50 s), so both end exactly there
    assert runs[0][-1][0] == runs[1][-1][0] == 50_000_000_000
    assert runs[0] == runs[1]


class EightMessageController:
    """BlueROV2 Heavy depth/heading PD through 8 per-thruster Float64 topics, one message per
    thruster per odometry sample (the lockstep period)."""

    def __init__(self, node):
        from marine_sim.actuators import allocate
        from marine_sim.frames import frame_set, quaternion_to_euler
        from marine_sim.vehicle.file import load_vehicle

        self.act = load_vehicle("bluerov2_heavy").actuators
        self.allocate, self.q2e, self.fs = allocate, quaternion_to_euler, frame_set("enu")
        self.pubs = [node.create_publisher(Float64, f"thrusters/{n}/cmd", RELIABLE)
                     for n in self.act.thruster_names]
        self.replies = 0
        self.sub = node.create_subscription(Odometry, "odom", self.on_odom, RELIABLE)

    def on_odom(self, m):
        p, q = m.pose.pose.position, m.pose.pose.orientation
        tw = m.twist.twist
        z = self.fs.world_vec_in([p.x, p.y, p.z])[2]
        yaw = self.q2e(self.fs.quat_in([q.w, q.x, q.y, q.z]))[2]
        w = self.fs.body_vec_in([tw.linear.x, tw.linear.y, tw.linear.z])[2]
        r = self.fs.body_vec_in([tw.angular.x, tw.angular.y, tw.angular.z])[2]
        tau = [0.0, 0.0, 40.0 * (3.0 - z) - 30.0 * w, 0.0, 0.0,
               8.0 * math.remainder(1.0 - yaw, 2 * math.pi) - 4.0 * r]
        thrust = self.allocate(self.act, np.array(tau), mode="thrust").command
        for pub, f in zip(self.pubs, thrust):
            pub.publish(Float64(data=float(f)))
        self.replies += 1


def test_eight_per_thruster_messages_a_period_are_deterministic(ros, tmp_path):
    ctl = EightMessageController(ros.node)
    names = ",".join(f"thrusters/{n}/cmd" for n in ctl.act.thruster_names)
    odoms = []
    try:
        for i in range(2):
            rec = tmp_path / f"rov{i}.mcap"
            p = SimProcess("vehicle:=bluerov2_heavy", "real_time_factor:=0.0", "rate:=500.0",
                           "lockstep:=true", "lockstep_rate:=50.0", "lockstep_timeout:=5.0",
                           f"lockstep_inputs:={names}", "odometry.rate:=50.0", "seed:=3",
                           "duration:=8.0", f"record:={rec}")
            wait_for(lambda: not p.alive(), 120, what="the lockstep run to finish")
            assert p.stop() == 0, p.output()
            odoms.append(odom_records(rec))
    finally:
        ros.node.destroy_subscription(ctl.sub)
    assert len(odoms[0]) == 8 * 50 + 1            # t = 0 .. 8 s, one per period
    assert odoms[0] == odoms[1]
    assert ctl.replies >= 2 * 400
    # the navigation sensors and TF are in the recording too
    with open(tmp_path / "rov0.mcap", "rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    want = {"/dvl/twist", "/dvl/altitude", "/altimeter", "/gnss/fix", "/magnetometer",
            "/imu/data", "/depth", "/thrusters/state"}
    if importlib.util.find_spec("tf2_msgs") is not None:
        want |= {"/tf", "/tf_static"}
    assert want <= topics, sorted(want - topics)


def test_time_waits_for_the_controller_and_surplus_replies_buy_no_steps(ros):
    p = SimProcess("real_time_factor:=0.0", "lockstep:=true", "lockstep_rate:=50.0",
                   "lockstep_timeout:=10.0", "seed:=4", "odometry.rate:=50.0")
    try:
        odom = ros.subscribe(Odometry, "odom", best_effort=False)
        wait_for(lambda: len(odom) >= 2 or not p.alive(), 30, what="repeated t = 0 odometry")
        assert p.alive(), p.output()
        assert all(t_of(m) == 0.0 for m in odom.msgs())   # no free-running before the start
        pub = ros.node.create_publisher(WrenchStamped, "cmd_wrench", RELIABLE)
        wait_for(lambda: pub.get_subscription_count() > 0, 10, what="cmd_wrench subscription")
        for k in range(5):        # each period: the reply, a duplicate and a stale message
            t_k = t_of(odom.last())
            for stamp in (t_k, t_k, t_k - 0.02) if k else (t_k, t_k):
                m = WrenchStamped()
                m.header.stamp.sec, m.header.stamp.nanosec = int(stamp), \
                    int(round((stamp - int(stamp)) * 1e9))
                m.header.frame_id = "base_link"
                m.wrench.force.x = 5.0
                pub.publish(m)
            if k == 0:     # the first reply again until heard: a repeat buys no step (below)
                publish_until(lambda: pub.publish(m), lambda: t_of(odom.last()) >= 0.02 - 1e-9,
                              what="period 1")
            wait_for(lambda: t_of(odom.last()) >= 0.02 * (k + 1) - 1e-9, 10,
                     what=f"period {k + 1}")
        time.sleep(1.0)           # no reply for the sixth period: time must hold
        assert abs(t_of(odom.last()) - 0.1) < 1e-9
    finally:
        ros.unsubscribe_all()
        assert p.stop() == 0, p.output()
