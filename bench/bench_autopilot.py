"""Lockstep frames/s of the autopilot links with BlueROV2 Heavy (8 dc-motor T200 models),
peers on 127.0.0.1 in the same process, beside a trivial physics that speaks the same
protocol (a constant state: the cost of the protocol and the peer alone) and the bare
Simulator.advance loop.  Goal: each link >= 0.8 of its trivial physics' rate.

    .venv/bin/python bench/bench_autopilot.py [--frames N]

ArduSub JSON at 1200 Hz: peer and link interleaved in one thread (send, link.poll, parse the
reply with ArduPilot's rules).  PX4 at 250 Hz: link serving in a thread, pymavlink peer
answering every HIL_SENSOR.  Ours and the baseline both live, measured in 10 alternating
blocks (this machine's load changes within seconds: one figure each, taken one after the
other, swung the ratios by 2x).  Targets: ArduSub >= 8,400 frames/s (7x real time), PX4 >= 2,500
frames/s (10x real time).
"""
import argparse
import os
import socket
import struct
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "test"))
from peers.ardupilot_peer import ArduPilotPeer  # noqa: E402
from peers.px4_peer import Px4Peer  # noqa: E402

from marine_sim.cli.bench import machine_line  # noqa: E402
from marine_sim.autopilot import SimPlant, load_channel_map  # noqa: E402
from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink  # noqa: E402
from marine_sim.autopilot.px4_hil import Px4HilLink  # noqa: E402
from marine_sim.core.simulator import Simulator  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402


def bare_advance(vehicle, rate, frames):
    sim = Simulator(vehicle, integration_step=1e-3)
    sim.set_thruster_commands(np.full(8, 1550.0), "pwm")
    sim.advance(1.0 / rate)
    t0 = time.perf_counter()
    for _ in range(frames):
        sim.advance(1.0 / rate)
    return frames / (time.perf_counter() - t0)


class TrivialJson:
    """ArduPilot JSON physics that never moves: one constant state per servo packet."""

    def __init__(self, port=0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.address = self.sock.getsockname()
        self.t = 0.0

    def poll(self, timeout):
        self.sock.settimeout(timeout)
        data, addr = self.sock.recvfrom(2048)
        _magic, rate, _fc = struct.unpack_from("<HHI", data)
        self.t += 1.0 / rate
        self.sock.sendto(TRIVIAL_STATE % self.t, addr)

    def close(self):
        self.sock.close()


class FloorJson(TrivialJson):
    """The trivial physics plus one physics step: the servo pulses set the simulator's
    thruster commands (the link's own mapping), one ``Simulator.advance_frame`` call, and the
    reply's 20 numbers from its frame (no IMU noise, no frame bookkeeping, no checks).  What
    any Python link with this compiled step costs at least: the floor under ours."""

    def __init__(self, vehicle, thruster_table, port=0, start=(0.0, 0.0, 0.0)):
        super().__init__(port)
        from marine_sim.autopilot.ardupilot_json import _STATE_BYTES, _pulses_to_thrusters
        self.sim = Simulator(vehicle, integration_step=1e-3)
        self.sim.reset(position=start)
        self.sim.set_thruster_commands([1500.0] * vehicle.actuators.n_thrusters, "pwm")
        self.buf, self.table, self.pulses = bytearray(2048), thruster_table, struct.Struct("<16H")
        self.reply, self.to_thrusters = _STATE_BYTES, _pulses_to_thrusters

    def poll(self, timeout):
        self.sock.settimeout(timeout)
        _n, addr = self.sock.recvfrom_into(self.buf)
        _magic, rate, _fc = struct.unpack_from("<HHI", self.buf)
        cmd, _ = self.to_thrusters(self.pulses.unpack_from(self.buf, 8), self.table)
        self.sim.set_thruster_commands(cmd)
        f = self.sim.advance_frame(1.0 / rate)
        # gyro = the body rates, accel = the trivial physics' -g (a real ArduSub must see
        # a plausible specific force): the same count of numbers as the IMU's
        self.sock.sendto(self.reply % (self.sim.time, *f[16:19], 0.0, 0.0, -9.80665, *f[0:3],
                                       *f[3:6], *f[10:13], *f[6:10]), addr)


TRIVIAL_STATE = (b'\n{"timestamp":%.9f,"imu":{"gyro":[0,0,0],"accel_body":[0,0,-9.80665]},'
                 b'"position":[0,0,0.5],"velocity":[0,0,0],"attitude":[0,0,0],'
                 b'"quaternion":[1,0,0,0]}\n')


def px4_trivial_server(server, stop, count=None):
    """PX4 HIL physics that never moves: a constant HIL_SENSOR per frame (pymavlink, with
    small noise on every field, as PX4 ignores constant data), then wait for the
    HIL_ACTUATOR_CONTROLS echoing its time; steps unanswered after 5 ms until PX4 first
    answers (its boot). ``count[0]`` counts the frames."""
    from pymavlink.dialects.v20 import common as mavlink
    conn, _ = server.accept()
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=51)
    rng = np.random.default_rng(0)
    t_us, booting = 0, True
    try:
        while not stop.is_set():
            t_us += 4000
            a, g, m = rng.normal(0.0, 0.02, 3), rng.normal(0.0, 0.002, 3), rng.normal(0, 5e-4, 3)
            msg = mav.hil_sensor_encode(t_us, a[0], a[1], a[2] - 9.81, g[0], g[1], g[2],
                                        0.21 + m[0], m[1], 0.42 + m[2],
                                        1013.25 + rng.normal(0, 0.005), 0, 0, 15, 0x1BFF, 0)
            conn.sendall(msg.pack(mav))
            answered = False
            conn.settimeout(0.005 if booting else 1.0)
            while not answered and not stop.is_set():
                try:
                    data = conn.recv(65536)
                except socket.timeout:
                    if booting:
                        break
                    continue
                except OSError:
                    return
                if not data:
                    return
                for m in mav.parse_buffer(data) or []:
                    answered |= (m.get_type() == "HIL_ACTUATOR_CONTROLS"
                                 and m.time_usec == t_us)
            booting = booting and not answered
            if count is not None:
                count[0] += 1
    finally:
        conn.close()


class JsonSession:
    """One ArduPilot JSON lockstep: the in-process peer and ``physics`` (ours: the link; or
    the trivial physics), stepped a block of frames at a time."""

    def __init__(self, physics, strict, pwm=None):
        self.physics = physics
        self.peer = ArduPilotPeer(physics.address, frame_rate=1200)
        self.pwm = pwm or [1550] * 8 + [0] * 8
        self.receive = self.peer.receive if strict else self.peer.receive_raw
        self.run(100)

    def run(self, frames) -> float:
        """frames/s over ``frames`` lockstep frames."""
        peer, physics, pwm, receive = self.peer, self.physics, self.pwm, self.receive
        t0 = time.perf_counter()
        for _ in range(frames):
            peer.send(pwm)
            physics.poll(1.0)
            receive()
            peer.frame_count += 1
        return frames / (time.perf_counter() - t0)

    def close(self):
        self.peer.close()
        self.physics.close()


class Px4Session:
    """One PX4 HIL lockstep: the in-process PX4 peer and, in a thread, our link (``link``) or
    the trivial physics (``link`` None)."""

    def __init__(self, link=None):
        self.stop = threading.Event()
        self.link = link
        if link is None:
            self.server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self.server.bind(("127.0.0.1", 0))
            self.server.listen(1)
            address, target = self.server.getsockname(), px4_trivial_server
            args, kwargs = (self.server, self.stop), {}
        else:
            address, target = link.address, link.serve
            args, kwargs = (), dict(should_stop=self.stop.is_set)
        self.th = threading.Thread(target=target, args=args, kwargs=kwargs, daemon=True)
        self.th.start()
        self.peer = Px4Peer(address, boot_frames=0, driven=8)
        self.run(100)

    def run(self, frames) -> float:
        out, peer = [0.1] * 8, self.peer
        t0 = time.perf_counter()
        for _ in range(frames):
            peer.frame(out)
        return frames / (time.perf_counter() - t0)

    def close(self):
        self.stop.set()
        self.peer.close()
        self.th.join(3)
        (self.server if self.link is None else self.link).close()


def interleaved(ours, baseline, frames, blocks=10, floor=None):
    """Alternate blocks of frames between two (three, with ``floor``) live sessions (the
    machine's load then weighs on all alike); (median frames/s of ours, of the baseline, min
    and max of the ratio of each pair of neighbouring blocks), and with ``floor`` also its
    median and neighbouring-block ratio range to the baseline."""
    a, b, c = [], [], []
    for _ in range(blocks):
        a.append(ours.run(frames // blocks))
        b.append(baseline.run(frames // blocks))
        if floor is not None:
            c.append(floor.run(frames // blocks))
    ratios = [x / y for x, y in zip(a, b)]
    out = float(np.median(a)), float(np.median(b)), min(ratios), max(ratios)
    if floor is None:
        return out
    fr = [x / y for x, y in zip(c, b)]
    return out + (float(np.median(c)), min(fr), max(fr))


def ardusub(vehicle, frames, strict=True, floor=False):
    plant = SimPlant(vehicle, seed=1)
    link = ArduPilotJsonLink(plant, load_channel_map("bluerov2_heavy", "ardupilot", vehicle),
                             port=0)
    ours, trivial = JsonSession(link, strict), JsonSession(TrivialJson(), strict)
    low = JsonSession(FloorJson(vehicle, link._thrusters), strict) if floor else None
    try:
        return interleaved(ours, trivial, frames, floor=low)
    finally:
        for s in (ours, trivial, low):
            if s is not None:
                s.close()


def px4(vehicle, frames):
    plant = SimPlant(vehicle, seed=1)
    ours = Px4Session(Px4HilLink(plant, load_channel_map("bluerov2_heavy", "px4", vehicle),
                                 port=0))
    trivial = Px4Session()
    try:
        return interleaved(ours, trivial, frames)
    finally:
        ours.close()
        trivial.close()


class ProcessSession:
    """The `simulator` node (subprocess) with autopilot:=ardupilot, publishing every ROS topic
    (odom, imu, depth, /tf, /clock, ...), or with ``cli`` `marine-sim hil` (no ROS, the node's
    baseline), each answering its own in-process ArduSub peer."""

    def __init__(self, cli=False):
        import random
        import subprocess

        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        env = dict(os.environ, ROS_DOMAIN_ID=str(random.SystemRandom().randint(1, 100)),
                   ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")     # loopback only, no multicast
        bindir = os.path.dirname(sys.executable)
        argv = ([os.path.join(bindir, "marine-sim"), "hil", "bluerov2_heavy", "--autopilot",
                 "ardupilot", "--port", str(port)] if cli else
                [os.path.join(bindir, "simulator"), "--ros-args", "-p",
                 "vehicle:=bluerov2_heavy", "-p", "autopilot:=ardupilot", "-p",
                 f"autopilot_port:={port}"])
        self.proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, env=env)
        self.peer = ArduPilotPeer(("127.0.0.1", port), frame_rate=1200, timeout=0.5)
        self.pwm = [1550] * 8 + [0] * 8
        deadline = time.monotonic() + 90
        while True:                     # until the process's link answers
            try:
                self.peer.send(self.pwm)
                self.peer.receive_raw()
                break
            except socket.timeout:
                if time.monotonic() > deadline:
                    self.close()
                    raise
        self.run(100)

    def run(self, frames) -> float:
        peer, pwm = self.peer, self.pwm
        t0 = time.perf_counter()
        for _ in range(frames):
            peer.frame_count += 1
            peer.send(pwm)
            peer.receive_raw()
        return frames / (time.perf_counter() - t0)

    def close(self):
        import signal
        import subprocess

        self.peer.close()
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)


def node_ardusub(frames):
    """The ROS node beside `marine-sim hil`, both running, in alternating blocks."""
    node = ProcessSession()
    try:
        cli = ProcessSession(cli=True)
    except BaseException:
        node.close()
        raise
    try:
        return interleaved(node, cli, frames)
    finally:
        node.close()
        cli.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000, help="frames per measurement")
    ap.add_argument("--skip-node", action="store_true", help="leave out the ROS node run")
    ap.add_argument("--floor", action="store_true", help="ArduSub: also the floor, the "
                    "trivial physics plus one Simulator.advance_frame step (FloorJson)")
    args = ap.parse_args(argv)
    print(machine_line())
    v = load_vehicle("bluerov2_heavy")
    print("bluerov2_heavy lockstep frames/s (one process, 127.0.0.1), beside a trivial physics "
          "speaking the same protocol, in 10 alternating blocks each (medians; ratio: of the "
          "medians, [min-max] over neighbouring blocks); goal: link >= 0.8 x trivial")
    b = bare_advance(v, 1200, args.frames)
    for strict in (False, True):
        a, t, lo, hi, *low = ardusub(v, args.frames, strict, args.floor)
        what = "peer parses like SITL" if strict else "peer only receives  "
        print(f"  ArduSub JSON 1200 Hz, {what}: {a:7.0f} frames/s = {a / 1200:4.1f}x real "
              f"time; trivial physics {t:7.0f}/s: ratio {a / t:4.2f} [{lo:4.2f}-{hi:4.2f}] "
              f"(bare Simulator.advance {b:7.0f}/s)")
        if low:
            f, flo, fhi = low
            print(f"    floor (trivial physics + one Simulator.advance_frame step, no sensors): "
                  f"{f:7.0f}/s: ratio to trivial {f / t:4.2f} [{flo:4.2f}-{fhi:4.2f}], "
                  f"ours / floor {a / f:4.2f}")
    if not args.skip_node:
        n, c, lo, hi = node_ardusub(args.frames)
        print(f"  ArduSub JSON 1200 Hz, the ROS node publishing every topic: {n:7.0f} frames/s "
              f"= {n / 1200:4.1f}x real time; marine-sim hil (no ROS) {c:7.0f}/s: ratio "
              f"{n / c:4.2f} [{lo:4.2f}-{hi:4.2f}] (goal >= 0.8)")
    p, t, lo, hi = px4(v, args.frames // 4)
    b = bare_advance(v, 250, args.frames)
    print(f"  PX4 HIL       250 Hz : {p:9.0f} frames/s = {p / 250:5.1f}x real time; trivial "
          f"physics {t:7.0f}/s: ratio {p / t:4.2f} [{lo:4.2f}-{hi:4.2f}] (bare "
          f"Simulator.advance {b:9.0f}/s)")


if __name__ == "__main__":
    main()
