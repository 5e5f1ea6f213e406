"""Why the node's per-tick topics have a fast path: :class:`marine_sim.ros.serialise.FastPacker`
beside rclpy's own serialisation of the same messages, in the same run.

    .venv/bin/python bench/bench_ros_serialise.py [--quick]

For each per-tick topic of the URIS (4 thrusters, no fins; /tf when tf2_msgs imports), from
one sample, us per call (median of batches):

* ``fast pack``: the FastPacker call, sample -> the message's CDR bytes (frame conversions
  included);
* ``fill``: the baseline, the same sample written into a preallocated message object with the
  same conversions (covariances set once, as a cache would);
* ``serialize``: ``rclpy.serialization.serialize_message`` of that object;
* ``publish bytes`` / ``publish msg``: a real rclpy publisher (loopback only, its own
  ROS_DOMAIN_ID, no subscriber) given the fast bytes or the object (rclpy converts it field
  by field into C and serialises it).

The bytes of the two paths are checked equal first.  Then each path per message (fast pack +
publish bytes beside fill + publish msg), the sum over one simulated second at the node's
default rates (IMU 100 Hz, odom + /tf + thrusters/state 50 Hz, pressure + depth 10 Hz, /clock
100 Hz), and what that is of one core at real_time_factor 60 (bench_ros.py's goal).
"""
from __future__ import annotations

import argparse
import os
import random
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from marine_sim.cli.bench import machine_line  # noqa: E402

DEFAULT_RATES = {"clock": 100, "odom": 50, "tf": 50, "thrusters": 50, "imu": 100,
                 "pressure": 10, "depth": 10}      # Hz, the node's defaults for the URIS


def per_call_us(fn, calls: int, batches: int) -> float:
    """Median over ``batches`` of the mean wall time of ``calls`` calls of ``fn`` [us]."""
    out = []
    for _ in range(batches):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        out.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(out)


def samples():
    from marine_sim.sensors.depth import DepthSample
    from marine_sim.sensors.imu import ImuSample
    from marine_sim.sensors.odometry import OdomSample

    rng = np.random.default_rng(1)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    odom = OdomSample(rng.normal(size=3), q, rng.normal(size=3), rng.normal(size=3),
                      np.full(6, 0.01), np.full(6, 0.02))
    imu = ImuSample(rng.normal(size=3), rng.normal(size=3), q, 1e-4, 2e-4, 3e-4)
    depth = DepthSample(1.2e5, 2.0, 3.0, 1e-4, 0.0)
    return odom, imu, depth, rng.normal(size=4) * 30, rng.normal(size=4) * 40


def baseline_fills(frames, odom, imu, depth, speed, thrust, t):
    """{topic: fill(msg)}: the message-object path's per-call work on a preallocated message
    (the same conversions as the FastPacker; fixed parts and covariances already in ``msg``)."""
    from marine_sim.ros.messages import stamp

    f = frames

    def vec(dst, v):
        dst.x, dst.y, dst.z = float(v[0]), float(v[1]), float(v[2])

    def quat(dst, q):
        dst.w, dst.x, dst.y, dst.z = float(q[0]), float(q[1]), float(q[2]), float(q[3])

    def clock(m):
        m.clock = stamp(t)

    def od(m):
        m.header.stamp = stamp(t)
        vec(m.pose.pose.position, f.world_pos_out(odom.position))
        quat(m.pose.pose.orientation, f.quat_out(odom.quaternion))
        vec(m.twist.twist.linear, f.body_vec_out(odom.linear))
        vec(m.twist.twist.angular, f.body_vec_out(odom.angular))

    def im(m):
        m.header.stamp = stamp(t)
        quat(m.orientation, f.quat_out(imu.quaternion))
        vec(m.angular_velocity, f.body_vec_out(imu.angular_velocity))
        vec(m.linear_acceleration, f.body_vec_out(imu.specific_force))

    def pressure(m):
        m.header.stamp = stamp(t)
        m.fluid_pressure, m.variance = float(depth.pressure), float(depth.pressure_variance)

    def dp(m):
        m.header.stamp = stamp(t)
        m.pose.pose.position.z = f.depth_out(depth.depth)

    def thrusters(m):
        m.header.stamp = stamp(t)
        m.velocity = [float(x) * 2 * np.pi for x in speed]
        m.effort = [float(x) for x in thrust]

    def tf(m):
        ts = m.transforms[0]
        ts.header.stamp = stamp(t)
        vec(ts.transform.translation, f.world_pos_out(odom.position))
        quat(ts.transform.rotation, f.quat_out(odom.quaternion))
    return {"clock": clock, "odom": od, "imu": im, "pressure": pressure, "depth": dp,
            "thrusters": thrusters, "tf": tf}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer calls (wider spread)")
    a = ap.parse_args()
    calls, batches = (2000, 5) if a.quick else (10000, 9)
    print(machine_line())
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"     # loopback only, no multicast
    import rclpy
    from rclpy.serialization import deserialize_message, serialize_message

    from marine_sim.frames import frame_set
    from marine_sim.ros.cdr import zero_padding
    from marine_sim.ros.serialise import FastPacker
    from marine_sim.ros.tf import available
    from marine_sim.vehicle.file import load_vehicle

    veh = load_vehicle("uris")
    frames = frame_set("enu", "uris/")
    tf = available()
    fast = FastPacker(frames, veh.actuators.thruster_names, veh.actuators.fin_names, tf=tf)
    odom, imu, depth, speed, thrust = samples()
    t = 123.456
    calls_of = {"clock": lambda: fast.pack_clock(t), "odom": lambda: fast.pack_odom(t, odom),
                "imu": lambda: fast.pack_imu(t, imu),
                "pressure": lambda: fast.pack_pressure(t, depth),
                "depth": lambda: fast.pack_depth(t, depth),
                "thrusters": lambda: fast.pack_thrusters(t, speed, thrust)}
    if tf:
        calls_of["tf"] = lambda: fast.pack_tf(t, odom.position, odom.quaternion)
    fills = baseline_fills(frames, odom, imu, depth, speed, thrust, t)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bench_ros_serialise", context=ctx)
    print(f"bench_ros_serialise: URIS, {len(calls_of)} topics, {batches} x {calls} calls each, "
          f"ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}; us per call (median)")
    print(f"{'topic':10s} {'fast pack':>9s} {'fill':>7s} {'serialize':>9s} {'publish bytes':>13s} "
          f"{'publish msg':>11s} | {'fast path':>9s} {'objects':>8s} {'ratio':>6s}")
    per_second = {"fast": 0.0, "objects": 0.0}
    try:
        for key, pack in calls_of.items():
            data = pack()
            msg = deserialize_message(data, type(fast.prototypes[key]))
            fill = fills[key]
            fill(msg)
            assert zero_padding(serialize_message(msg), msg) == data, key   # the same bytes
            pub = node.create_publisher(type(msg), f"bench/{key}", 10)
            us = {"pack": per_call_us(pack, calls, batches),
                  "fill": per_call_us(lambda: fill(msg), calls, batches),
                  "serialize": per_call_us(lambda: serialize_message(msg), calls, batches),
                  "pub_bytes": per_call_us(lambda: pub.publish(data), calls, batches),
                  "pub_msg": per_call_us(lambda: pub.publish(msg), calls, batches)}
            fast_us, obj_us = us["pack"] + us["pub_bytes"], us["fill"] + us["pub_msg"]
            print(f"{key:10s} {us['pack']:9.2f} {us['fill']:7.2f} {us['serialize']:9.2f} "
                  f"{us['pub_bytes']:13.2f} {us['pub_msg']:11.2f} | {fast_us:9.2f} "
                  f"{obj_us:8.2f} {obj_us / fast_us:5.1f}x")
            per_second["fast"] += DEFAULT_RATES[key] * fast_us
            per_second["objects"] += DEFAULT_RATES[key] * obj_us
    finally:
        node.destroy_node()
        ctx.try_shutdown()
    f, r = per_second["fast"], per_second["objects"]
    print(f"per simulated second at the default rates: fast path {f / 1e3:.2f} ms, message "
          f"objects {r / 1e3:.2f} ms ({r / f:.1f}x)")
    print(f"at real_time_factor 60: fast path {f * 60 / 1e4:.1f} % of a core, message objects "
          f"{r * 60 / 1e4:.1f} %")


if __name__ == "__main__":
    main()
