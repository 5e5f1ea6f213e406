"""Simulator node modes over DDS: NED frames + namespace, /clock at real_time_factor 0 with a
use_sim_time subscriber, lockstep, refused parameters (startup and runtime), allocator node."""
import math
import subprocess
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from support.ros_tools import (SIMULATOR, SimProcess, publish_until, terminate,  # noqa: E402
                               wait_for)

G = 9.81


def t_of(m):
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


def runner_speed(vehicle="uris", rate=500.0, seconds=2.0) -> float:
    """Sim seconds per wall second of the ROS-free runner of the node's vehicle and physics
    rate, unpaced, run here and now: what this machine can do for that physics at present."""
    from marine_sim.runtime.runner import Runner, RunnerConfig
    from marine_sim.vehicle.file import load_vehicle

    r = Runner(load_vehicle(vehicle), RunnerConfig(rate=rate, integration_step=1.0 / rate,
                                                   duration=seconds, real_time_factor=0.0))
    r.run()                               # its kernels compiled once (numba's cache)
    r = Runner(load_vehicle(vehicle), RunnerConfig(rate=rate, integration_step=1.0 / rate,
                                                   duration=seconds, real_time_factor=0.0))
    t0 = time.perf_counter()
    r.run()
    return seconds / (time.perf_counter() - t0)


def test_ned_namespace_and_fast_clock(ros):
    # no bias random walk: at real_time_factor 0 the sim time at which the samples are taken
    # depends on wall-clock scheduling, and the bias grows as sqrt(t)
    # frame_prefix left at auto: the namespace gives 'uris/' (two namespaced simulators never
    # publish the same odom -> base_link on /tf)
    p = SimProcess("frame_convention:=ned", "real_time_factor:=0.0", "seed:=3",
                   "imu.accel_random_walk:=0.0", ns="/uris")
    try:
        odom = ros.subscribe(Odometry, "/uris/odom")
        imu = ros.subscribe(Imu, "/uris/imu/data")
        clock = ros.subscribe(Clock, "/clock")
        diag = ros.subscribe(DiagnosticArray, "/diagnostics")
        wait_for(lambda: len(imu) >= 50 and len(clock) >= 50 and len(diag) >= 3
                 or not p.alive(), 30, what="namespaced messages")
        assert p.alive(), p.output()
        o = odom.last()
        assert (o.header.frame_id, o.child_frame_id) == ("uris/odom_ned", "uris/base_link_frd")
        assert imu.last().header.frame_id == "uris/imu_link_frd"
        acc = np.array([[m.linear_acceleration.x, m.linear_acceleration.y,
                         m.linear_acceleration.z] for m in imu.msgs()[-50:]])
        assert np.allclose(acc.mean(axis=0), [0, 0, -G], atol=0.05)  # FRD: -g on z (down)
        q = o.pose.pose.orientation        # level, heading north: identity in NED/FRD
        assert math.isclose(abs(q.w), 1.0, abs_tol=1e-6)
        # /clock strictly increasing; unpaced, sim time runs faster than the wall clock
        # (which a paced node never does): over twice as fast, or, where this machine now
        # runs even the bare physics slowly, a twentieth of the ROS-free runner measured
        # beside it (the node's own figure: sim seconds per wall second since its start; the
        # test's receive times would measure the test's executor; speed itself: bench_ros.py)
        c = [m.clock.sec + m.clock.nanosec * 1e-9 for m in clock.msgs()]
        assert np.all(np.diff(c) > 0)
        status = {kv.key: kv.value for kv in diag.last().status[0].values}
        achieved = float(status["real_time_factor_achieved"])
        assert status["real_time_factor_target"] == "0"
        baseline = runner_speed()
        assert achieved > min(2.0, baseline / 20.0), (achieved, baseline)
        # a use_sim_time node's clock follows /clock
        import rclpy
        from rclpy.parameter import Parameter
        n = rclpy.create_node("sim_time_user", context=ros.context,
                              parameter_overrides=[Parameter("use_sim_time", value=True)])
        ros.executor.add_node(n)
        try:
            wait_for(lambda: n.get_clock().now().nanoseconds > 0, 10, what="sim time")
            t_node = n.get_clock().now().nanoseconds * 1e-9
            latest = clock.last().clock
            assert abs(t_node - (latest.sec + latest.nanosec * 1e-9)) < 5.0
            assert t_node < time.time() - 1e6      # sim time, not the wall clock
        finally:
            ros.executor.remove_node(n)
            n.destroy_node()
    finally:
        ros.unsubscribe_all()
        assert p.stop() == 0, p.output()


def test_lockstep_waits_for_commands(ros):
    p = SimProcess("real_time_factor:=0.0", "lockstep:=true", "lockstep_rate:=50.0",
                   "lockstep_timeout:=10.0", "seed:=4")
    try:
        odom = ros.subscribe(Odometry, "odom")
        pub = ros.publisher(Float64MultiArray, "thrusters/cmd")
        wait_for(lambda: len(odom) >= 2 or not p.alive(), 30, what="repeated t = 0 odometry")
        assert p.alive(), p.output()
        assert t_of(odom.last()) == 0.0      # time waits for the controller before it starts
        wait_for(lambda: pub.get_subscription_count() > 0, 10, what="command subscription")
        # first command: lock in; again until heard (DDS may drop a new writer's first data)
        publish_until(lambda: pub.publish(Float64MultiArray(data=[0.0, 0.0, 0.0, 0.0])),
                      lambda: t_of(odom.last()) >= 0.02 - 1e-9, what="period 1 released")
        seen = [t_of(odom.last()), time.monotonic()]

        def settled():      # no odometry of a later time for 0.3 s (a repeat's period)
            t = t_of(odom.last())
            if t != seen[0]:
                seen[:] = [t, time.monotonic()]
            return time.monotonic() - seen[1] >= 0.3
        wait_for(settled, 10, what="the periods the repeats released")
        t_locked = t_of(odom.last())
        time.sleep(1.0)     # waiting (10 s timeout): sim time must not advance
        assert t_of(odom.last()) == t_locked
        for i in range(5):  # each command releases one 20 ms control period
            pub.publish(Float64MultiArray(data=[1.0, 1.0, 0.0, 0.0]))
            wait_for(lambda: t_of(odom.last()) >= t_locked + 0.02 * (i + 1) - 1e-9, 5,
                     what=f"period {i + 1}")
        assert t_of(odom.last()) <= t_locked + 0.02 * 6 + 1e-9
    finally:
        ros.unsubscribe_all()
        assert p.stop() == 0, p.output()


@pytest.mark.parametrize("params, expected", [
    (["rate:=-5.0", "frame_convention:=nwu", "command_mode:=amps", "current:=[0.0, 1.0]"],
     ["`rate` must be in [1, 20000]", "`frame_convention` must be one of enu, ned; got 'nwu'",
      "`command_mode` must be one of thrust, rpm, voltage, pwm",
      "`current` must be a list of 3 numbers"]),
    (["imu.rate:=33.0", "integration_step:=0.01"],
     ["`imu.rate` = 33 Hz must be the physics `rate` (500 Hz) divided by a whole number",
      "`integration_step` = 0.01 s must be <= 1/rate = 0.002 s"]),
    (["vehicle:=no_such_boat"], ["`vehicle` = 'no_such_boat'", "unknown vehicle"]),
])
def test_invalid_parameters_refused_with_message(ros_domain_id, params, expected):
    args = [str(SIMULATOR), "--ros-args"] + sum((["-p", x] for x in params), [])
    r = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    for e in expected:
        assert e in r.stderr, (e, r.stderr)
    assert "refusing to start" in r.stderr


def test_runtime_parameter_change_validated(ros):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, SetParameters

    p = SimProcess("real_time_factor:=1.0")
    try:
        def setp(name, value):
            req = SetParameters.Request(parameters=[Parameter(
                name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                double_value=value))])
            return ros.call(SetParameters, "/simulator/set_parameters", req, 20).results[0]
        r = setp("real_time_factor", -2.0)
        assert not r.successful and "real_time_factor" in r.reason
        r = setp("rate", 100.0)
        assert not r.successful          # read-only after start
        assert setp("real_time_factor", 4.0).successful
        (rate, rtf) = ros.call(DescribeParameters, "/simulator/describe_parameters",
                               DescribeParameters.Request(names=["rate", "real_time_factor"]),
                               20).descriptors
        assert rate.read_only and not rtf.read_only      # the range and flag from the table
        assert (rate.floating_point_range[0].from_value,
                rate.floating_point_range[0].to_value) == (1.0, 20000.0)
        assert p.alive()
    finally:
        assert p.stop() == 0, p.output()


def test_allocator_node_maps_wrench_to_thrusters(ros):
    import os
    env = dict(os.environ)
    proc = subprocess.Popen([str(SIMULATOR.parent / "allocator")], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        cmds = ros.subscribe(Float64MultiArray, "thrusters/cmd", best_effort=False)
        pub = ros.publisher(WrenchStamped, "cmd_wrench")
        msg = WrenchStamped()
        msg.wrench.force.x = 6.0      # surge 6 N -> 3 N on each horizontal URIS thruster
        msg.wrench.force.z = 10.0     # 10 N up (FLU) -> +5 N on each vertical (direction -z)

        def got():
            pub.publish(msg)
            return len(cmds) > 0
        wait_for(got, 30, period=0.1, what="thrusters/cmd from the allocator")
        assert np.allclose(cmds.last().data, [3.0, 3.0, 5.0, 5.0], atol=1e-6)
    finally:
        ros.unsubscribe_all()
        assert terminate(proc) == 0            # SIGTERM: a clean exit
