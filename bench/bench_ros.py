"""Benchmark of the ROS 2 simulator node (headless, real rclpy + DDS on loopback).

    .venv/bin/python bench/bench_ros.py [--seconds 10]

1. real_time_factor 0: the real-time factor achieved with 1 kHz physics and every default
   topic (IMU 100 Hz, odom + /tf + thrusters/state 50 Hz, pressure + depth 10 Hz, /clock
   100 Hz, /diagnostics 1 Hz; goal >= 60x), beside the baseline: the ROS-free Runner built
   from the same parameters (the node's own validation, so the same sensors and rates), in
   alternating runs in this process. The node runs in-process (the real SimulatorNode class,
   executor thread + physics loop).
2. real_time_factor 1: p50/p99/max of |physics step period - 1 ms| measured by the node's loop
   (target p99 < 1 ms).
3. command -> odometry latency at real_time_factor 1 with the node as a separate process (the
   console script): wall time from publishing a cmd_wrench to receiving the first odometry whose
   velocity shows it (includes waiting for the next 50 Hz odometry sample: expect ~ 10 ms mean).
"""
from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from marine_sim.cli.bench import machine_line  # noqa: E402


def in_process(params: list[str], seconds: float, before_run=None):
    """(sim s, wall s, step-period errors [s]) of the real SimulatorNode in this process with
    ``params`` for ``seconds`` of sim time; ``before_run(sim)`` once its executor spins (e.g.
    to wait for a subscriber), not timed."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from marine_sim.ros.simulator_node import SimulatorNode

    ctx = rclpy.Context()
    params = params + [f"duration:={seconds}"]
    args = ["bench", "--ros-args"] + sum((["-p", p] for p in params), [])
    rclpy.init(args=args, context=ctx)
    sim = SimulatorNode(context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(sim.node)
    th = threading.Thread(target=lambda: _spin(ex), daemon=True)
    th.start()
    if before_run is not None:
        before_run(sim)
    w0 = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - w0
    pacer = sim.runner.pacer
    errs = pacer.errors[:min(pacer.n_errors, len(pacer.errors))].copy()
    sim.stop()
    ex.shutdown(timeout_sec=2)
    sim.close()
    ctx.try_shutdown()
    return sim.runner.t, wall, errs


def runner_only(params: list[str], seconds: float):
    """(sim s, wall s) of the ROS-free Runner configured from the same node parameters."""
    from marine_sim.ros import params as P
    from marine_sim.runtime.runner import Runner
    from marine_sim.vehicle.file import load_vehicle

    specs = P.core_specs()
    values = {s.name: s.default for s in specs}
    for p in params + [f"duration:={seconds}"]:
        name, text = p.split(":=")
        values[name] = type(values[name])(float(text)) if name in values else float(text)
    veh = load_vehicle(values["vehicle"])
    sspecs = P.sensor_specs(veh.sensor_config.values)
    values.update({s.name: values.get(s.name, s.default) for s in sspecs})
    runner = Runner(veh, P.runner_config(P.validate(values, specs + sspecs)))
    w0 = time.perf_counter()
    runner.run()
    wall = time.perf_counter() - w0
    runner.close()
    return runner.t, wall


def _spin(ex):
    try:
        ex.spin()
    except Exception:  # noqa: BLE001
        pass


def latency(trials: int = 15):
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from std_srvs.srv import Trigger

    exe = Path(sys.executable).parent / "simulator"
    proc = subprocess.Popen([str(exe), "--ros-args", "-p", "rate:=1000.0", "-p",
                             "real_time_factor:=1.0", "-p", "imu.rate:=100.0", "-p",
                             "odometry.rate:=50.0", "-p", "depth.rate:=10.0"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node("bench_latency")
    state = {"armed": False, "t0": 0.0, "lat": None}

    def on_odom(m):
        if state["armed"] and state["lat"] is None and abs(m.twist.twist.linear.x) > 1e-9:
            state["lat"] = time.perf_counter() - state["t0"]
    node.create_subscription(Odometry, "odom", on_odom, 10)
    pub = node.create_publisher(WrenchStamped, "cmd_wrench", 10)
    cli = node.create_client(Trigger, "reset")
    out = []
    try:
        end = time.monotonic() + 30
        while not cli.service_is_ready() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        for _ in range(trials):
            fut = cli.call_async(Trigger.Request())
            rclpy.spin_until_future_complete(node, fut, timeout_sec=5)
            t_end = time.monotonic() + 0.3 + random.random() * 0.02   # random phase
            while time.monotonic() < t_end:
                rclpy.spin_once(node, timeout_sec=0.01)
            msg = WrenchStamped()
            msg.wrench.force.x = 20.0
            state.update(armed=True, lat=None, t0=time.perf_counter())
            pub.publish(msg)
            t_end = time.monotonic() + 2
            while state["lat"] is None and time.monotonic() < t_end:
                rclpy.spin_once(node, timeout_sec=0.005)
            state["armed"] = False
            if state["lat"] is not None:
                out.append(state["lat"])
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        proc.terminate()
        proc.wait(10)
    return np.array(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0,
                    help="sim seconds per real_time_factor 0 run")
    ap.add_argument("--repeats", type=int, default=3, help="alternating node / runner runs")
    a = ap.parse_args()
    print(machine_line())
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"     # loopback only, no multicast
    rates = ["rate:=1000.0", "seed:=1"]     # every other parameter at its default
    print(f"bench_ros: vehicle uris, ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}, "
          f"{os.cpu_count()} CPUs")
    fast = rates + ["real_time_factor:=0.0"]
    in_process(fast, 0.5)                    # warm-up (numba cache, imports)
    runner_only(fast, 0.5)
    ratios = []
    for _ in range(a.repeats):
        t, wall, _ = in_process(fast, a.seconds)
        tr, wr = runner_only(fast, a.seconds)
        ratios.append((t / wall) / (tr / wr))
        print(f"  real_time_factor 0   : node {t / wall:5.1f}x real time ({t:.0f} s sim in "
              f"{wall:.2f} s wall); ROS-free runner, same parameters {tr / wr:5.1f}x: node/runner"
              f" {ratios[-1]:.2f} (1 kHz physics, every default topic; goal node >= 60x)")
    print(f"  real_time_factor 0   : node/runner median {np.median(ratios):.2f} over "
          f"{a.repeats} alternating pairs")
    t, wall, errs = in_process(rates + ["real_time_factor:=1.0"], min(a.seconds, 5.0))
    e = np.abs(errs) * 1e3
    print(f"  real_time_factor 1   : step period error |dT - 1 ms| p50 {np.percentile(e, 50):.3f}"
          f" ms, p99 {np.percentile(e, 99):.3f} ms, max {e.max():.3f} ms over {e.size} steps "
          f"(target p99 < 1 ms); achieved {t / wall:.3f}x")
    lat = latency()
    if lat.size:
        lat_ms = lat * 1e3
        print(f"  cmd_wrench -> odom   : mean {lat_ms.mean():.1f} ms, p50 "
              f"{np.percentile(lat_ms, 50):.1f} ms, max {lat_ms.max():.1f} ms over {lat.size} "
              "trials (odometry at 50 Hz: the next sample is <= 20 ms away)")
    else:
        print("  cmd_wrench -> odom   : no measurement (no response)")


if __name__ == "__main__":
    main()
