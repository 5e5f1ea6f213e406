"""The simulator node over real DDS: started as a subprocess via the `simulator` console script,
observed from a test node (random ROS_DOMAIN_ID per run, see conftest.py).

One simulator process serves the tests of this module in file order (start-up costs seconds);
each test checks one behaviour.  Expected values come from physics/units (rho g depth, g, the
frame definitions), not from the node's code.
"""
import math
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import FluidPressure, Imu, JointState  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from support.ros_tools import SimProcess, wait_for  # noqa: E402
from support.timing import slack, time_factor_now, wait_until  # noqa: E402

G, RHO, P_ATM = 9.81, 1025.0, 101325.0


def t_of(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def diag_values(msg):
    return {kv.key: kv.value for kv in msg.status[0].values}


@pytest.fixture(scope="module")
def sim(ros, tmp_path_factory):
    rec = tmp_path_factory.mktemp("rec") / "run.mcap"
    p = SimProcess("vehicle:=uris", "rate:=500.0", "real_time_factor:=1.0", "seed:=7",
                   "diagnostics_rate:=10.0", "command_timeout:=0.5", f"record:={rec}")
    subs = {
        "odom": ros.subscribe(Odometry, "odom"),
        "imu": ros.subscribe(Imu, "imu/data"),
        "pressure": ros.subscribe(FluidPressure, "pressure"),
        "depth": ros.subscribe(PoseWithCovarianceStamped, "depth"),
        "thrusters": ros.subscribe(JointState, "thrusters/state"),
        "diag": ros.subscribe(DiagnosticArray, "/diagnostics"),
        "clock": ros.subscribe(Clock, "/clock"),
    }
    try:                               # stopped on every path, a failed start included
        wait_for(lambda: len(subs["depth"]) >= 3 or not p.alive(), 30,
                 what="first depth messages")
        assert p.alive(), p.output()
        yield p, subs, rec
    finally:
        ros.unsubscribe_all()
        rc = p.stop()
    assert rc == 0, p.output()


def test_topic_types(ros, sim):
    expected = {"/odom": "nav_msgs/msg/Odometry", "/imu/data": "sensor_msgs/msg/Imu",
                "/pressure": "sensor_msgs/msg/FluidPressure",
                "/depth": "geometry_msgs/msg/PoseWithCovarianceStamped",
                "/thrusters/state": "sensor_msgs/msg/JointState",
                "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
                "/clock": "rosgraph_msgs/msg/Clock",
                "/cmd_wrench": "geometry_msgs/msg/WrenchStamped",
                "/thrusters/cmd": "std_msgs/msg/Float64MultiArray"}

    def graph():            # discovery of every endpoint takes its time on a loaded machine
        types = dict(ros.node.get_topic_names_and_types())
        return types if expected.keys() <= types.keys() else None
    types = wait_for(graph, 30, what="every topic in the graph")
    for topic, typ in expected.items():
        assert typ in types.get(topic, []), (topic, types.get(topic))

    def served():
        services = dict(ros.node.get_service_names_and_types())
        return services if {"/reset", "/pause"} <= services.keys() else None
    services = wait_for(served, 30, what="the services")
    assert "std_srvs/srv/Trigger" in services["/reset"]
    assert "std_srvs/srv/SetBool" in services["/pause"]


def test_the_node_creates_exactly_the_topics_of_the_reference_table(ros, sim):
    """docs/reference.md's topic tables (marine_sim.ros.topics) are what the node creates:
    URIS has no fins and no navigation sensors; /clock is on; one command topic per thruster."""
    from marine_sim.ros.topics import SIMULATOR_INPUTS, SIMULATOR_TF, SIMULATOR_TICK
    from marine_sim.vehicle.file import load_vehicle

    def full(name):
        return name if name.startswith("/") else "/" + name

    def of(types_by_node):
        return {(n, t) for n, ts in types_by_node for t in ts
                if n not in ("/rosout", "/parameter_events")}

    thrusters = load_vehicle("uris").actuators.thruster_names
    pubs = {(full(t.name), t.type.replace("/", "/msg/"))
            for t in SIMULATOR_TICK + SIMULATOR_TF if t.when in ("", "clock")}
    subs = {(full(t.name.format(name=n)), t.type.replace("/", "/msg/"))
            for t in SIMULATOR_INPUTS if t.when != "fins"
            for n in (thrusters if "{name}" in t.name else [""])}
    def publishers():
        return of(ros.node.get_publisher_names_and_types_by_node("simulator", "/"))

    def subscribers():
        return of(ros.node.get_subscriber_names_and_types_by_node("simulator", "/"))

    def simulators():
        return ros.node.get_node_names_and_namespaces().count(("simulator", "/"))

    # The graph lookup by node name takes the first node of that name. A simulator an earlier
    # test stopped stays in the graph until its DDS lease (20 s) runs out when its goodbye was
    # lost on a loaded machine, and is found with none of its topics: wait that out.
    wait_until(lambda: simulators() == 1 and publishers() == pubs and subscribers() == subs,
               slack(30.0))
    assert simulators() == 1, ros.node.get_node_names_and_namespaces()
    assert publishers() == pubs, ("missing", sorted(pubs - publishers()),
                                  "extra", sorted(publishers() - pubs))
    assert subscribers() == subs, ("missing", sorted(subs - subscribers()),
                                   "extra", sorted(subscribers() - subs))


def test_rates_stamps_and_frames(sim):
    _, subs, _ = sim
    for c in subs.values():
        c.clear()
    wait_for(lambda: len(subs["depth"]) >= 26, 20, what="2.5 s of depth messages")
    for key, rate in (("imu", 100.0), ("odom", 50.0), ("depth", 10.0), ("pressure", 10.0)):
        msgs = subs[key].msgs()
        stamps = np.array([t_of(m) for m in msgs])
        assert np.all(np.diff(stamps) > 0), f"{key} stamps not strictly increasing"
        # on sim time the period is exact (integer number of physics steps)
        periods = np.diff(stamps) * rate
        assert np.allclose(periods, np.round(periods), atol=1e-6) and round(periods.min()) == 1, key
        # the rate in sim time: messages per sim second from the stamps; none beyond the rate
        # (the periods above), nearly all arrive (a sample lost by the test's own busy
        # subscriber is the test's slowness: the allowance stretches with the measured factor)
        span = stamps[-1] - stamps[0]
        assert (len(stamps) - 1) / span <= rate * (1 + 1e-9), key
        assert len(stamps) >= 0.8 / time_factor_now() * (span * rate + 1), key
    # real_time_factor 1 on the wall clock: the pacer never runs ahead of real time, on any
    # machine (how closely a machine keeps up is its speed: bench/bench_ros.py). The node's own
    # measure (sim seconds per wall second since its start) is at most 1, plus one step in the
    # run so far; and by the test's clock, a message's sim time is at most the wall time since
    # the process was started
    p, _, _ = sim
    achieved = float(diag_values(subs["diag"].last())["real_time_factor_achieved"])
    assert achieved <= 1.005, achieved
    for key in ("clock", "odom"):
        with subs[key].lock:
            received, msg = subs[key].items[-1]
        t_sim = t_of(msg) if key != "clock" else msg.clock.sec + msg.clock.nanosec * 1e-9
        assert t_sim <= received - p.started + 0.002, (key, t_sim, received - p.started)
    odom = subs["odom"].last()
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base_link")
    assert subs["imu"].last().header.frame_id == "imu_link"
    assert subs["depth"].last().header.frame_id == "odom"
    clocks = [c.clock.sec + c.clock.nanosec * 1e-9 for c in subs["clock"].msgs()]
    assert np.all(np.diff(clocks) > 0)
    assert np.allclose(np.diff(clocks) * 100, np.round(np.diff(clocks) * 100), atol=1e-6)


def test_imu_at_rest_reads_plus_g_up(sim):
    _, subs, _ = sim
    msgs = subs["imu"].msgs()[-100:]
    acc = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z]
                    for m in msgs])
    # URIS is neutrally buoyant and starts at rest, level: specific force = +g on FLU z, within
    # 4 sigma of the mean of N samples: white noise (default density 0.004 m/s^2/sqrt(Hz) at
    # 100 Hz) / sqrt(N) and the bias random walk (default 0.006 m/s^3/sqrt(Hz)), whose std
    # grows as sqrt(t) in sim time (a loaded machine reaches this test at a later sim time)
    t = t_of(msgs[-1])
    sigma = math.hypot(0.004 / math.sqrt(0.01) / math.sqrt(len(msgs)), 0.006 * math.sqrt(t))
    assert np.allclose(acc.mean(axis=0), [0, 0, G], atol=4 * sigma), (acc.mean(axis=0), t)
    imu = subs["imu"].last()
    sigma2 = (0.004 / math.sqrt(0.01)) ** 2            # default density, 100 Hz
    assert math.isclose(imu.linear_acceleration_covariance[0], sigma2, rel_tol=1e-6)
    assert math.isclose(imu.linear_acceleration_covariance[8], sigma2, rel_tol=1e-6)
    q = imu.orientation   # level, heading north: FLU in ENU is a +90 deg yaw
    assert math.isclose(abs(q.w), math.cos(math.pi / 4), abs_tol=0.02)
    assert math.isclose(abs(q.z), math.sin(math.pi / 4), abs_tol=0.02)


def _publish_for(subs, duration, publish, period=0.02):
    """Call ``publish()`` every ``period`` [s wall] until the odometry's sim time advanced by
    ``duration`` [s]: the vehicle gets the same command in sim time on a machine of any
    speed (a wall-clock duration gave a loaded machine a shorter manoeuvre)."""
    t0 = t_of(subs["odom"].last())
    # 4x real time of the wall clock allowed on a quiet machine, stretched by the load
    end = time.monotonic() + slack(4 * duration + 2.0)
    while t_of(subs["odom"].last()) < t0 + duration:
        assert time.monotonic() < end, f"sim time did not advance {duration} s"
        publish()
        time.sleep(period)


def _publish_wrench(ros, subs, pub, fz, duration, frame_id=""):
    wait_for(lambda: pub.get_subscription_count() > 0, 20, what="cmd_wrench subscription")
    msg = WrenchStamped()
    msg.header.frame_id = frame_id
    msg.wrench.force.z = fz
    _publish_for(subs, duration, lambda: pub.publish(msg))


def test_dive_depth_sign_and_pressure(ros, sim):
    _, subs, _ = sim
    pub = ros.publisher(WrenchStamped, "cmd_wrench")
    # 30 N downwards = -z in FLU, through the allocator to URIS's two vertical thrusters;
    # terminal heave speed 30 / 16.5 = 1.8 m/s, ~1.9 m in 2.5 s (tau = 35.2 / 16.5 = 2.1 s)
    _publish_wrench(ros, subs, pub, -30.0, 2.5)
    odom = subs["odom"].last()
    assert odom.pose.pose.position.z < -1.0, odom.pose.pose.position   # ENU: below = negative
    assert odom.twist.twist.linear.z < -0.5                              # sinking, body FLU
    subs["depth"].clear()
    subs["pressure"].clear()
    subs["odom"].clear()
    wait_for(lambda: len(subs["depth"]) >= 2 and len(subs["pressure"]) >= 2, 5,
             what="depth after the dive")
    d, p = subs["depth"].last(), subs["pressure"].last()
    odoms = {round(t_of(m), 3): m for m in subs["odom"].msgs()}
    wait_for(lambda: any(round(t_of(m), 3) == round(t_of(p), 3) for m in subs["odom"].msgs()),
             5, what="odometry at the pressure stamp")
    odoms = {round(t_of(m), 3): m for m in subs["odom"].msgs()}
    depth_true = -odoms[round(t_of(p), 3)].pose.pose.position.z
    assert d.pose.pose.position.z < -1.0                                # ENU z = -depth
    tol = 4 * math.sqrt(p.variance)
    assert abs(p.fluid_pressure - (P_ATM + RHO * G * depth_true)) < tol + 1.0
    assert math.isclose(d.pose.covariance[14], p.variance / (RHO * G) ** 2, rel_tol=1e-6)


def _wait_at_rest(subs):
    """Until an earlier test's command has timed out (sim time, diagnostics) and its thrust
    decayed."""
    def at_rest():
        v = diag_values(subs["diag"].last())
        return all(v[f"command_age_{s}"] == "never" or float(v[f"command_age_{s}"]) > 0.6
                   for s in ("thrusters", "wrench")) \
            and np.allclose(subs["thrusters"].last().effort, 0, atol=0.05)
    wait_for(at_rest, 5, what="the previous command to time out")


def _live_then_timed_out(msgs, source, timeout=0.5):
    """The thruster commands of the diagnostics ``msgs`` from the first one where ``source``'s
    command is younger than ``timeout`` [s sim]: (those while it is, those once it is
    older), leaving out the steps either side of each boundary (commands are applied at a step
    boundary: a command taken while the physics stepped, or between the step and its
    diagnostics, is a step or less old and not applied yet)."""
    live, old = [], []
    for m in msgs:
        v = diag_values(m)
        age = v[f"command_age_{source}"]
        if age == "never":
            continue
        cmds = [float(x) for x in v["thruster_commands"].split()]
        if 0.01 < float(age) < timeout - 0.01:
            live.append(cmds)
        elif float(age) > timeout + 0.01 and live:
            old.append(cmds)
    return live, old


def test_command_timeout_decays_to_zero(ros, sim):
    _, subs, _ = sim
    pub = ros.publisher(WrenchStamped, "cmd_wrench")
    _wait_at_rest(subs)
    subs["diag"].clear()
    subs["thrusters"].clear()
    _publish_wrench(ros, subs, pub, -10.0, 0.3)
    # 10 N down (FLU -z) = FRD Z +10 N: the two vertical thrusters (direction -z) push -5 N each
    # while the command is younger than the timeout (0.5 s sim time), neutral once it is older:
    # read from every diagnostics message (10 Hz sim time), not the one a busy test happens
    # to see last
    wait_for(lambda: _live_then_timed_out(subs["diag"].msgs(), "wrench")[1], 5,
             what="diagnostics after the command timed out")
    live, old = _live_then_timed_out(subs["diag"].msgs(), "wrench")
    assert all(np.allclose(c, [0, 0, -5, -5], atol=1e-6) for c in live), live
    assert all(c == [0.0] * 4 for c in old), old
    wait_for(lambda: any(np.allclose(m.effort, [0, 0, -5, -5], atol=0.05)
                         for m in subs["thrusters"].msgs()), 5,
             what="thrust to follow the command")
    m = wait_for(lambda: (m := subs["diag"].last()) and "idle" in m.status[0].message and m, 5,
                 what="the idle status")
    # idle after a timeout is no fault: OK, and the message says why the actuators are neutral
    assert m.status[0].level == b"\x00" and "timed out" in m.status[0].message
    wait_for(lambda: np.allclose(subs["thrusters"].last().effort, 0, atol=0.05), 5,
             what="thrust to decay to zero")


def _settled(collector, quiet):
    """True once ``collector`` got nothing new for ``quiet`` [s wall]: in-flight messages of a
    busy machine have landed."""
    n = len(collector)
    time.sleep(quiet)
    return len(collector) == n


def test_pause_freezes_sim_time_and_resume(ros, sim):
    _, subs, _ = sim
    r = ros.call(SetBool, "pause", SetBool.Request(data=True))
    assert r.success and "paused" in r.message
    t_paused = float(r.message.split("sim time ")[1].split()[0])
    wait_for(lambda: _settled(subs["odom"], slack(0.2)), 10, what="odometry to stop")
    frozen = t_of(subs["odom"].last())
    # the step under way when the pause came may finish: no later than one odometry period
    assert frozen <= t_paused + 0.02 + 1e-3, (frozen, t_paused)   # the reply: 3 decimals
    n = len(subs["odom"])
    time.sleep(slack(0.5))   # paused for a while: nothing new, sim time frozen
    assert len(subs["odom"]) == n and t_of(subs["odom"].last()) == frozen
    r = ros.call(SetBool, "pause", SetBool.Request(data=False))
    assert r.success and "running" in r.message
    wait_for(lambda: t_of(subs["odom"].last()) > frozen + 0.1, 5, what="time to resume")


def test_reset_returns_to_initial_state_with_monotonic_time(ros, sim):
    _, subs, _ = sim
    assert subs["odom"].last().pose.pose.position.z < -1.0      # still deep from the dive
    before = t_of(subs["odom"].last())
    subs["odom"].clear()
    r = ros.call(Trigger, "reset", Trigger.Request())
    assert r.success, r.message
    # messages published before the reset may still be in flight on a busy machine: what
    # came after it is stamped later than the sim time the reply gives
    t_reset = float(r.message.split("sim time ")[1].split()[0])
    after = lambda: [m for m in subs["odom"].msgs() if t_of(m) > t_reset]  # noqa: E731
    wait_for(lambda: len(after()) >= 3, 5, what="odometry after reset")
    o = after()[-1]
    # the start pose: URIS (W = B, height 0.35 m, z_b = -0.03 m) starts 1 m below the depth
    # where its hull is just fully submerged, 0.35/2 + 0.03 + 1 = 1.205 m (ENU z = -1.205)
    assert abs(o.pose.pose.position.z + 1.205) < 1e-3 and abs(o.twist.twist.linear.z) < 1e-3
    assert t_of(subs["odom"].msgs()[0]) > before                   # sim time did not jump back


def test_bad_input_rejected_node_survives(ros, sim):
    proc, subs, _ = sim
    wpub = ros.publisher(WrenchStamped, "cmd_wrench")
    tpub = ros.publisher(Float64MultiArray, "thrusters/cmd")
    one = ros.publisher(Float64, "thrusters/t1_port/cmd")
    bogus = ros.publisher(Float64, "thrusters/bogus/cmd")
    good = WrenchStamped()
    good.wrench.force.x = 5.0        # surge: 2.5 N on each of the two horizontal thrusters
    bad_wrench = []
    for value, frame, axis in ((math.nan, "", "x"), (math.inf, "", "x"), (5e7, "", "y"),
                               (1.0, "map", "x")):
        m = WrenchStamped()
        m.header.frame_id = frame
        setattr(m.wrench.force, axis, value)     # y: FLU port, -y in the simulator's FRD
        bad_wrench.append(m)
    wait_for(lambda: min(wpub.get_subscription_count(), tpub.get_subscription_count(),
                         one.get_subscription_count()) > 0, 20,
             what="the node subscribed to the command topics")
    subs["diag"].clear()

    def barrage():                          # a valid command interleaved with bad ones
        wpub.publish(good)
        for m in bad_wrench:
            wpub.publish(m)
        tpub.publish(Float64MultiArray(data=[1.0, 2.0]))                  # wrong length
        tpub.publish(Float64MultiArray(data=[1.0, math.nan, 0.0, 0.0]))   # NaN
        tpub.publish(Float64MultiArray(data=[500.0, 0.0, 0.0, 0.0]))      # beyond 20.6 N
        one.publish(Float64(data=math.inf))
        bogus.publish(Float64(data=1.0))                                  # unknown thruster
        assert proc.alive()
    t_barrage = time.monotonic()
    _publish_for(subs, 1.2, barrage, period=0.03)
    # every diagnostics message while the valid command was live shows it, none a bad one
    wait_for(lambda: _live_then_timed_out(subs["diag"].msgs(), "wrench")[0], 5,
             what="diagnostics with the valid command")
    live, _ = _live_then_timed_out(subs["diag"].msgs(), "wrench")
    assert all(np.allclose(c, [2.5, 2.5, 0, 0], atol=1e-6) for c in live), live
    warnings = [
        "/cmd_wrench: rejected message (non-finite value",
        # what the user sent (FLU y = +5e7), not its FRD conversion (-5e7)
        "/cmd_wrench: rejected message (component beyond +-1e+06 N / N m in [0.0, "
        "50000000.0, 0.0, 0.0, 0.0, 0.0])",
        "unsupported wrench frame_id 'map'",
        "/thrusters/cmd: rejected message (expected 4 values",
        "/thrusters/cmd: rejected message (non-finite value",
        "/thrusters/cmd: rejected message (t1_port = 500 N outside",
        "/thrusters/t1_port/cmd: rejected message (non-finite",
        "no thruster named `bogus` on vehicle `uris`",
        "keeping the previous valid command until it times out"]
    # a loaded node may still be working through the queue: wait for each warning
    out = wait_for(lambda: all(w in proc.output() for w in warnings) and proc.output(), 10,
                   what="every warning: " + " | ".join(w for w in warnings
                                                       if w not in proc.output()))
    # throttled: 40 bad wrenches of each kind were sent (more where a loaded node's sim time
    # ran slow), one warning printed per WARN_PERIOD of wall time they took
    from marine_sim.ros.subscriptions import WARN_PERIOD

    periods = math.ceil((time.monotonic() - t_barrage) / WARN_PERIOD)
    assert 1 <= out.count("/cmd_wrench: rejected message (non-finite") <= 1 + periods, periods
    assert proc.alive()


def test_a_thrust_command_over_the_limit_is_clamped_and_counted(ros, sim):
    """[21, 21, 0, 0] N is a little over URIS's 20.6 N forward limit (its propeller at the
    file's 20 rev/s): each horizontal thruster gives its limit, the vehicle surges, and the
    clamps are counted per thruster; nothing is rejected."""
    from marine_sim.actuators import inverse
    from marine_sim.vehicle.file import load_vehicle

    proc, subs, _ = sim
    act = load_vehicle("uris").actuators
    limit = inverse.force_for_speed(act, 0, act.thrusters[0].limits.speed[0], 0.0)
    pub = ros.publisher(Float64MultiArray, "thrusters/cmd")
    wait_for(lambda: pub.get_subscription_count() > 0, 20, what="thrusters/cmd subscription")
    _wait_at_rest(subs)
    before = diag_values(subs["diag"].last())
    u0 = subs["odom"].last().twist.twist.linear.x
    subs["diag"].clear()
    _publish_for(subs, 1.5, lambda: pub.publish(Float64MultiArray(data=[21.0, 21.0, 0.0, 0.0])),
                 period=0.05)
    d = wait_for(lambda: (v := diag_values(subs["diag"].last()))
                 and int(v["clamped_commands_t2_starboard"]) > 0 and v, 5,
                 what="clamped commands counted")
    # every diagnostics message while the command was live: the limit on both
    live, _ = _live_then_timed_out(subs["diag"].msgs(), "thrusters")
    assert live and limit < 21.0
    assert all(c[:2] == pytest.approx([limit, limit], abs=1e-3) for c in live), (limit, live)
    assert int(d["clamped_commands_t1_port"]) > int(before["clamped_commands_t1_port"])
    assert int(d["clamped_commands_t3_fore"]) == int(before["clamped_commands_t3_fore"])
    assert subs["odom"].last().twist.twist.linear.x > u0 + 0.05    # it surges
    # none of them refused (the earlier test's refusals name `t1_port = 500 N`)
    assert "t1_port = 21 N" not in proc.output()


def test_recording_is_a_ros2_mcap(sim):
    proc, _, rec = sim
    rc = proc.stop()
    assert rc == 0, proc.output()
    from mcap.reader import make_reader

    from marine_sim.ros.recorder import read_messages
    with open(rec, "rb") as f:
        summary = make_reader(f).get_summary()
        header = make_reader(open(rec, "rb")).get_header()
    assert header.profile == "ros2"
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    topics = {}
    for topic, schema, msg, _t in read_messages(rec):
        topics.setdefault(topic, (schema, msg))
    for t in ("/odom", "/imu/data", "/pressure", "/depth", "/clock", "/diagnostics",
              "/thrusters/state", "/cmd_wrench", "/thrusters/cmd"):
        assert t in topics, (t, sorted(topics))
    assert topics["/odom"][0] == "nav_msgs/msg/Odometry"
    assert topics["/odom"][1].header.frame_id == "odom"
    assert topics["/robot_description"][1].data.startswith("<?xml")


def test_the_recording_folder_is_a_rosbag2_bag(sim):
    """Opened by an independent reader (rosbags) as a bag: metadata.yaml beside the MCAP file,
    QoS on every connection (/tf_static and robot_description latched, sensors best effort
    as published), counts and times that agree with the messages read back."""
    rosbags = pytest.importorskip("rosbags.rosbag2")
    proc, _, rec = sim
    assert not proc.alive()              # stopped by the test before: the bag is finished
    with rosbags.Reader(rec.parent) as bag:
        conns = {c.topic: c for c in bag.connections}
        assert all(c.ext.offered_qos_profiles for c in bag.connections), \
            [c.topic for c in bag.connections if not c.ext.offered_qos_profiles]
        qos = {t: c.ext.offered_qos_profiles[0] for t, c in conns.items()}
        for t in ("/robot_description", "/tf_static"):
            if t in qos:
                assert qos[t].durability.name == "TRANSIENT_LOCAL", t
        assert "/robot_description" in conns
        assert qos["/imu/data"].reliability.name == "BEST_EFFORT"
        assert qos["/odom"].reliability.name == "RELIABLE"
        assert qos["/odom"].durability.name == "VOLATILE"
        counts, first, last = {}, None, None
        for c, t, _raw in bag.messages():
            counts[c.topic] = counts.get(c.topic, 0) + 1
            first = t if first is None else min(first, t)
            last = t if last is None else max(last, t)
        assert {t: c.msgcount for t, c in conns.items() if c.msgcount} == counts
        assert bag.message_count == sum(counts.values())
        assert first == bag.start_time == 0                 # sim time from 0, as stated
        assert bag.end_time == last + 1                     # rosbags' end: exclusive
        assert bag.ros_distro == "jazzy"
