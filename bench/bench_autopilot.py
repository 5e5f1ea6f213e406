"""Lockstep frames/s of the autopilot links with BlueROV2 Heavy (8 dc-motor T200 models),
peers on 127.0.0.1 in the same process, beside the bare Simulator.advance loop.

    .venv/bin/python bench/bench_autopilot.py [--frames N]

ArduSub JSON at 1200 Hz: peer and link interleaved in one thread (send, link.poll, parse the
reply with ArduPilot's rules).  PX4 at 250 Hz: link serving in a thread, pymavlink peer
answering every HIL_SENSOR.  Targets: ArduSub >= 8,400 frames/s (7x real time), PX4 >= 2,500
frames/s (10x real time).
"""
import argparse
import os
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "test"))
from ardupilot_peer import ArduPilotPeer  # noqa: E402
from px4_peer import Px4Peer  # noqa: E402

from marine_sim.autopilot import SimPlant, load_channel_map  # noqa: E402
from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink  # noqa: E402
from marine_sim.autopilot.px4_hil import Px4HilLink  # noqa: E402
from marine_sim.core.simulator import Simulator  # noqa: E402
from marine_sim.vehicle_file import load_vehicle  # noqa: E402


def bare_advance(vehicle, rate, frames):
    sim = Simulator(vehicle, integration_step=1e-3)
    sim.set_thruster_commands(np.full(8, 1550.0), "pwm")
    sim.advance(1.0 / rate)
    t0 = time.perf_counter()
    for _ in range(frames):
        sim.advance(1.0 / rate)
    return frames / (time.perf_counter() - t0)


def ardusub(vehicle, frames, strict=True):
    plant = SimPlant(vehicle, seed=1)
    link = ArduPilotJsonLink(plant, load_channel_map("bluerov2_heavy", "ardupilot", vehicle),
                             port=0)
    peer = ArduPilotPeer(link.address, frame_rate=1200)
    pwm = [1550] * 8 + [0] * 8
    for _ in range(100):
        peer.send(pwm)
        link.poll(1.0)
        peer.receive()
        peer.frame_count += 1
    receive = peer.receive if strict else peer.receive_raw
    t0 = time.perf_counter()
    for _ in range(frames):
        peer.send(pwm)
        link.poll(1.0)
        receive()
        peer.frame_count += 1
    rate = frames / (time.perf_counter() - t0)
    peer.close()
    link.close()
    return rate


def px4(vehicle, frames):
    plant = SimPlant(vehicle, seed=1)
    link = Px4HilLink(plant, load_channel_map("bluerov2_heavy", "px4", vehicle), port=0)
    stop = threading.Event()
    th = threading.Thread(target=link.serve, kwargs=dict(should_stop=stop.is_set), daemon=True)
    th.start()
    peer = Px4Peer(link.address, boot_frames=0, driven=8)
    out = [0.1] * 8
    for _ in range(100):
        peer.frame(out)
    t0 = time.perf_counter()
    for _ in range(frames):
        peer.frame(out)
    rate = frames / (time.perf_counter() - t0)
    stop.set()
    peer.close()
    th.join(3)
    link.close()
    return rate


def node_ardusub(frames):
    """frames/s of the `simulator` node (subprocess) with autopilot:=ardupilot: the same JSON
    lockstep with every ROS topic (odom, imu, depth, /tf, /clock, ...) published as well."""
    import random
    import signal
    import socket
    import subprocess

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.SystemRandom().randint(1, 100)),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")        # loopback only, no multicast
    exe = os.path.join(os.path.dirname(sys.executable), "simulator")
    proc = subprocess.Popen([exe, "--ros-args", "-p", "vehicle:=bluerov2_heavy", "-p",
                             "autopilot:=ardupilot", "-p", f"autopilot_port:={port}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    peer = ArduPilotPeer(("127.0.0.1", port), frame_rate=1200, timeout=0.5)
    pwm = [1550] * 8 + [0] * 8
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:       # until the node's link answers
            try:
                peer.send(pwm)
                peer.receive_raw()
                break
            except socket.timeout:
                continue
        t0 = time.perf_counter()
        for _ in range(frames):
            peer.frame_count += 1
            peer.send(pwm)
            peer.receive_raw()
        return frames / (time.perf_counter() - t0)
    finally:
        peer.close()
        proc.send_signal(signal.SIGINT)
        proc.wait(20)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000, help="frames per measurement")
    args = ap.parse_args(argv)
    v = load_vehicle("bluerov2_heavy")
    print("bluerov2_heavy lockstep frames/s (one process, 127.0.0.1)")
    b = bare_advance(v, 1200, args.frames)
    for strict in (False, True):
        a = ardusub(v, args.frames, strict)
        what = "peer parses like SITL" if strict else "peer only receives  "
        print(f"  ArduSub JSON 1200 Hz, {what}: {a:7.0f} frames/s = {a / 1200:4.1f}x real "
              f"time (bare Simulator.advance {b:7.0f}/s)  target >= 8400")
    n = node_ardusub(args.frames)
    print(f"  ArduSub JSON 1200 Hz, the ROS node publishing every topic: {n:7.0f} frames/s = "
          f"{n / 1200:4.1f}x real time")
    p, b = px4(v, args.frames // 4), bare_advance(v, 250, args.frames)
    print(f"  PX4 HIL       250 Hz : {p:9.0f} frames/s = {p / 250:5.1f}x real time "
          f"(bare Simulator.advance {b:9.0f}/s)  target >= 2500")


if __name__ == "__main__":
    main()
