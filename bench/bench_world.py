"""Benchmark of a world of several vehicles on one clock, each figure beside a same-run baseline.

    .venv/bin/python bench/bench_world.py [--seconds 10] [--vehicles 10] [--quick]

1. ROS-free: ``--vehicles`` BlueROV2 Heavy in one WorldRunner (1 kHz physics, every vehicle's
   default sensors, one batched kernel call per tick; goal >= 10x real time for 10), beside
   the baseline: one ROS-free Runner of the same vehicle and configuration (what the world
   costs per vehicle: world RTF x vehicles / runner RTF).
2. The simulator node with the same world (``world:=FILE``, in-process: every vehicle's
   topics, TF, diagnostics and the one /clock), beside the ROS-free world of (1).
3. One vehicle: the single-vehicle node with a consumer in another process subscribed to
   ``odom`` and ``imu/data`` (waited for by discovery), beside the ROS-free runner of the same
   parameters (bench_ros.py's pair, with the consumer added); goal node/runner >= 0.8.
"""
from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
from marine_sim.cli.bench import machine_line  # noqa: E402


def world_file(n: int, directory: str) -> str:
    lines = ["frame: world", "vehicles:"]
    for i in range(n):
        lines.append(f"  - {{name: v{i}, vehicle: bluerov2_heavy, "
                     f"start: [{3.0 * (i % 5):.1f}, {3.0 * (i // 5):.1f}, 2.0, 0.0]}}")
    path = os.path.join(directory, f"bench_world_{n}.yaml")
    Path(path).write_text("\n".join(lines) + "\n")
    return path


def world_config(seconds: float):
    """The benchmark's world: 1 kHz physics as fast as possible, /clock at 100 Hz."""
    from marine_sim.runtime.world import WorldConfig

    return WorldConfig(rate=1000.0, real_time_factor=0.0, duration=seconds, seed=1,
                       events={"clock": 10, "diagnostics": 1000})


def timed_run(runner):
    """(sim s, wall s) of ``runner.run()`` (a Runner or a WorldRunner), then closed."""
    w0 = time.perf_counter()
    runner.run()
    wall = time.perf_counter() - w0
    runner.close()
    return runner.t, wall


def ros_free_world(path: str, seconds: float):
    from marine_sim.runtime.world import WorldRunner
    from marine_sim.vehicle.world import load_world

    return timed_run(WorldRunner(load_world(path), world_config(seconds)))


def one_runner(path: str, seconds: float):
    """The world's first vehicle alone, configured as the world configures it."""
    from dataclasses import replace

    from marine_sim.runtime.runner import Runner
    from marine_sim.runtime.world import runner_config
    from marine_sim.vehicle.world import load_world

    world = load_world(path)
    entry = world.vehicles[0]
    rcfg = replace(runner_config(world, entry, world_config(seconds)), duration=seconds)
    return timed_run(Runner(entry.vehicle, rcfg))


def world_node(path: str, seconds: float):
    from bench_ros import in_process

    t, wall, _ = in_process([f"world:={path}", "rate:=1000.0", "seed:=1",
                             "real_time_factor:=0.0"], seconds)
    return t, wall


CONSUMER = """
import sys, rclpy
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu
from rclpy.qos import qos_profile_sensor_data
rclpy.init()
n = rclpy.create_node("bench_consumer")
count = [0]
n.create_subscription(Odometry, "/odom", lambda m: count.__setitem__(0, count[0] + 1), 10)
n.create_subscription(Imu, "/imu/data", lambda m: count.__setitem__(0, count[0] + 1),
                      qos_profile_sensor_data)
print("ready", flush=True)
try:
    rclpy.spin(n)
except BaseException:
    pass
"""


def node_with_consumer(seconds: float):
    """(sim s, wall s) of the in-process node (uris, 1 kHz, rtf 0) with a consumer process
    subscribed to odom and imu/data, started after discovery matched both subscriptions."""
    from bench_ros import in_process

    def subscribed(sim):
        end = time.monotonic() + 30
        while (sim.node.count_subscribers("/odom") < 1
               or sim.node.count_subscribers("/imu/data") < 1) and time.monotonic() < end:
            time.sleep(0.05)
    consumer = subprocess.Popen([sys.executable, "-c", CONSUMER], stdout=subprocess.PIPE,
                                text=True)
    try:
        consumer.stdout.readline()
        t, wall, _ = in_process(["rate:=1000.0", "seed:=1", "real_time_factor:=0.0"], seconds,
                                before_run=subscribed)
        return t, wall
    finally:
        consumer.terminate()
        consumer.wait(10)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="sim seconds per run")
    ap.add_argument("--vehicles", type=int, default=10)
    ap.add_argument("--quick", action="store_true", help="2 s runs, one pair each")
    a = ap.parse_args()
    seconds = 2.0 if a.quick else a.seconds
    print(machine_line())
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"     # loopback only
    with tempfile.TemporaryDirectory() as d:
        path = world_file(a.vehicles, d)
        ros_free_world(path, 0.2)            # warm-up (numba cache, imports)
        one_runner(path, 0.2)
        t, w = ros_free_world(path, seconds)
        t1, w1 = one_runner(path, seconds)
        rtf, rtf1 = t / w, t1 / w1
        print(f"  ROS-free world   : {a.vehicles} x bluerov2_heavy {rtf:6.1f}x real time "
              f"({t:.0f} s sim in {w:.2f} s wall; goal >= 10x); one Runner of the same "
              f"vehicle {rtf1:6.1f}x: the world steps {rtf * a.vehicles / rtf1:.2f} vehicles "
              "in the time a runner steps one (1 kHz physics, every default sensor)")
        try:
            import rclpy  # noqa: F401
        except ImportError:
            print("  (no rclpy: the node figures are not measured)")
            return
        world_node(path, 0.2)
        tn, wn = world_node(path, seconds)
        t, w = ros_free_world(path, seconds)
        print(f"  world node       : {a.vehicles} vehicles {tn / wn:6.1f}x real time ({tn:.0f} s"
              f" sim in {wn:.2f} s wall; every vehicle's topics, TF, diagnostics, one /clock);"
              f" ROS-free world {t / w:6.1f}x: node/world {(tn / wn) / (t / w):.2f}")
    from bench_ros import runner_only

    fast = ["rate:=1000.0", "seed:=1", "real_time_factor:=0.0"]
    tc, wc = node_with_consumer(seconds)
    tr, wr = runner_only(fast, seconds)
    print(f"  node + consumer  : uris {tc / wc:6.1f}x real time with odom + imu/data "
          f"subscribed in another process; ROS-free runner, same parameters {tr / wr:6.1f}x: "
          f"node/runner {(tc / wc) / (tr / wr):.2f} (goal >= 0.8)")


if __name__ == "__main__":
    main()
