"""The simulator node with a world file: three vehicles, one /clock, every stamp on it, one TF
tree rooted at the world frame, topics and frames under each vehicle's name.

Expected frames are REP-105 closed forms written out here: vehicle `rov2` starts at N 5, E 0,
depth 2, so world -> rov2/odom is (E, N, -D) = (0, 5, -2) in ENU, and its odometry starts at 0.
"""
from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64MultiArray, String  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from support.ros_tools import SimProcess, wait_for  # noqa: E402

NAMES = ("rov1", "rov2", "auv")
START_ENU = {"rov1": (0.0, 0.0, -2.0), "rov2": (0.0, 5.0, -2.0), "auv": (5.0, 0.0, -1.0)}


def ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


@pytest.fixture(scope="module")
def world(ros):
    p = SimProcess("world:=fleet", "rate:=500.0", "real_time_factor:=1.0", "seed:=3",
                   "clock_rate:=100.0", "diagnostics_rate:=5.0")
    subs = {n: ros.subscribe(Odometry, f"/{n}/odom") for n in NAMES}
    subs["clock"] = ros.subscribe(Clock, "/clock")
    subs["diag"] = ros.subscribe(DiagnosticArray, "/diagnostics")
    subs["description"] = ros.subscribe(String, "/rov2/robot_description", latched=True)
    try:
        wait_for(lambda: all(len(subs[n]) >= 5 for n in NAMES) or not p.alive(), 60,
                 what="odometry of every vehicle")
        assert p.alive(), p.output()
        yield p, subs
    finally:
        ros.unsubscribe_all()
        rc = p.stop()
    assert rc == 0, p.output()


def test_one_clock_and_every_vehicle_stamped_on_it(ros, world):
    p, subs = world
    wait_for(lambda: len(subs["clock"]) >= 5, 20, what="/clock")
    # exactly one publisher: a simulator an earlier test module stopped may stay in the ROS
    # graph until discovery drops it, so wait for the count to settle (a second /clock
    # publisher of this world would never go away and fails the wait)
    wait_for(lambda: ros.node.count_publishers("/clock") == 1, 15,
             what="one /clock publisher (the world node)")
    clock_ns = {m.clock.sec * 1_000_000_000 + m.clock.nanosec for m in subs["clock"].msgs()}
    # odometry at 50 Hz and /clock at 100 Hz of one counter (500 Hz physics): every stamp is
    # a whole number of 2 ms steps, /clock on its 10 ms grid, odometry on its 20 ms grid,
    # and the three vehicles share their stamps (a lost best-effort sample aside)
    stamps = {n: {ns(m) for m in subs[n].msgs()} for n in NAMES}
    common = stamps["rov1"] & stamps["rov2"] & stamps["auv"]
    assert len(common) >= 3
    assert all(c % 10_000_000 == 0 for c in clock_ns)
    assert all(s % 20_000_000 == 0 for n in NAMES for s in stamps[n])
    t_clock = max(clock_ns)
    assert all(abs(max(stamps[n]) - t_clock) < 10_000_000_000 for n in NAMES)  # one timeline
    for n in NAMES:
        assert subs[n].last().header.frame_id == f"{n}/odom"
        assert subs[n].last().child_frame_id == f"{n}/base_link"


def test_one_tf_tree_rooted_at_the_world_frame(ros, world):
    tf2 = pytest.importorskip("tf2_msgs.msg")
    p, subs = world
    static = ros.subscribe(tf2.TFMessage, "/tf_static", latched=True)

    def world_edges():
        return {t.child_frame_id: t for m in static.msgs() for t in m.transforms
                if t.header.frame_id == "world"}
    wait_for(lambda: set(world_edges()) >= {f"{n}/odom" for n in NAMES}, 20,
             what="world -> <name>/odom on /tf_static")
    edges = world_edges()
    for n in NAMES:
        tr = edges[f"{n}/odom"].transform.translation
        assert (tr.x, tr.y, tr.z) == pytest.approx(START_ENU[n], abs=1e-9)
    # each vehicle's parts hang below its own base_link
    parents = {t.header.frame_id for m in static.msgs() for t in m.transforms}
    assert {"rov1/base_link", "rov2/base_link", "auv/base_link"} <= parents
    # odometry is relative to its odom frame: the vehicles start at its origin
    first = subs["rov2"].msgs()[0].pose.pose.position
    assert (first.x, first.y) == pytest.approx((0.0, 0.0), abs=0.05)


def test_topics_services_description_and_diagnostics_per_vehicle(ros, world):
    p, subs = world
    types = dict(ros.node.get_topic_names_and_types())
    for n in NAMES:
        assert f"/{n}/imu/data" in types and f"/{n}/thrusters/cmd" in types
    wait_for(lambda: len(subs["description"]) >= 1, 20, what="/rov2/robot_description")
    assert "rov2/base_link" in subs["description"].msgs()[0].data
    wait_for(lambda: {s.hardware_id for m in subs["diag"].msgs() for s in m.status}
             >= set(NAMES), 20, what="a /diagnostics status per vehicle")
    names = {s.name for m in subs["diag"].msgs() for s in m.status}
    assert {"rov1: bluerov2_heavy", "rov2: bluerov2_heavy", "auv: uris"} <= names


def test_a_command_moves_only_its_vehicle_and_reset_acts_on_the_world(ros, world):
    p, subs = world
    pub = ros.publisher(Float64MultiArray, "/rov1/thrusters/cmd")
    # rov1 forward (BlueROV2 Heavy's four horizontal thrusters, vectored: all +X for surge)
    wait_for(lambda: ros.node.count_subscribers("/rov1/thrusters/cmd") >= 1, 20,
             what="the world node's subscription")

    def x_of(n):
        return subs[n].last().pose.pose.position

    def pushed():
        pub.publish(Float64MultiArray(data=[20.0, 20.0, -20.0, -20.0, 0.0, 0.0, 0.0, 0.0]))
        a, b = x_of("rov1"), x_of("rov2")
        return abs(a.x) + abs(a.y) > 0.05 and abs(b.x) + abs(b.y) < 0.02
    wait_for(pushed, 30, period=0.05, what="rov1 moved by its command, rov2 still")
    res = ros.call(Trigger, "/reset", Trigger.Request())
    assert res.success, res.message
    res = ros.call(SetBool, "/rov2/pause", SetBool.Request(data=True))
    assert res.success and "world paused" in res.message
    res = ros.call(SetBool, "/pause", SetBool.Request(data=False))
    assert res.success


def test_a_bad_world_file_stops_the_node_with_the_entry_named(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicles:\n"
                   "  - {name: a, vehicle: uris, start: [0, 0, 1, 0]}\n"
                   "  - {name: b, vehicle: uris, start: [0, 0, 40, 0]}\n"
                   "environment: {seabed_depth: 30}\n")
    p = SimProcess(f"world:={bad}")
    rc = p.proc.wait(60)
    assert rc == 2, p.output()
    assert "vehicles[1] (b).start" in p.output() and "seabed" in p.output()
