"""Lockstep frames/s with the REAL autopilot binaries: each link beside a trivial physics
that speaks the same protocol (a constant state), against the same binary, one after the
other in this process (the aim: link >= 0.8 x trivial).

    # MARINE_SIM_ARDUSUB_SITL (+ _DEFAULTS), MARINE_SIM_PX4_SITL (+ _ROOT): docs/sitl-builds.md
    unshare -n bash -c 'ip link set lo up && .venv/bin/python bench/bench_autopilot_sitl.py'

ArduSub (BlueROV2 Heavy, 1200 Hz, --speedup 100 so SITL never waits for the wall clock):
frames/s over ``--seconds`` of wall time after 5 s of boot.  PX4 (HippoCampus, 250 Hz): the
same after its 50 silent boot frames.  Runs only in a private network namespace (fixed ports
9002 / 5760 / 4560).
"""
import argparse
import os
import socket
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "test", "sitl"))
sys.path.insert(0, os.path.dirname(__file__))
from bench_autopilot import FloorJson, TrivialJson, px4_trivial_server  # noqa: E402
from sitl_tools import Gcs, px4_argv  # noqa: E402

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map  # noqa: E402
from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink  # noqa: E402
from marine_sim.autopilot.px4_hil import Px4HilLink  # noqa: E402
from marine_sim.autopilot.sitl import SitlProcess, ardusub_argv  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402


def frames_per_second(count, settle, seconds):
    """Frames/s over ``seconds`` of wall time after ``settle`` s more; ``count[0]``: the frames
    answered so far (the serving thread counts)."""
    time.sleep(settle)
    c0, t0 = count[0], time.perf_counter()
    time.sleep(seconds)
    return (count[0] - c0) / (time.perf_counter() - t0)


def ardusub_rate(physics, seconds, workdir):
    """Frames/s of the real ArduSub against ``physics`` ("ours" | "trivial" | "floor": the
    trivial physics plus one physics step, bench_autopilot.FloorJson)."""
    argv = ardusub_argv(os.environ["MARINE_SIM_ARDUSUB_SITL"], speedup=100,
                        defaults=(os.environ["MARINE_SIM_ARDUSUB_DEFAULTS"],))
    count = [0]
    stop = threading.Event()
    if physics == "ours":
        v = load_vehicle("bluerov2_heavy")
        plant = SimPlant(v, seed=1, config=PlantConfig(start_position=(0, 0, 5.0)))
        link = ArduPilotJsonLink(plant, load_channel_map("bluerov2_heavy", "ardupilot", v),
                                 port=9002)

        def loop():
            while not stop.is_set():
                if link.poll(0.1):
                    count[0] += 1
        close = link.close
    else:
        if physics == "floor":
            v = load_vehicle("bluerov2_heavy")
            link = ArduPilotJsonLink(SimPlant(v), load_channel_map("bluerov2_heavy",
                                                                   "ardupilot", v), port=0)
            link.close()
            server = FloorJson(v, link._thrusters, port=9002, start=(0, 0, 5.0))
        else:
            server = TrivialJson(port=9002)

        def loop():
            while not stop.is_set():
                try:
                    server.poll(0.1)
                    count[0] += 1
                except socket.timeout:
                    pass
        close = server.close
    th = threading.Thread(target=loop, daemon=True)
    th.start()
    proc = SitlProcess("ardusub", argv, workdir)
    gcs = Gcs.ardusub()
    try:
        gcs.wait_heartbeat(60)
        return frames_per_second(count, 5.0, seconds)
    finally:
        gcs.close()
        proc.stop()
        stop.set()
        th.join(2)
        close()


def px4_rate(physics, seconds, workdir):
    argv = px4_argv(os.environ["MARINE_SIM_PX4_SITL"], os.environ.get("MARINE_SIM_PX4_ROOT"),
                    workdir)
    count = [0]
    stop = threading.Event()
    if physics == "ours":
        v = load_vehicle("hippocampus")
        plant = SimPlant(v, seed=1, config=PlantConfig(start_position=(0, 0, 3.0)))
        link = Px4HilLink(plant, load_channel_map("hippocampus", "px4", v), port=4560)
        th = threading.Thread(target=link.serve, kwargs=dict(
            should_stop=stop.is_set, on_frame=lambda _l: count.__setitem__(0, count[0] + 1)),
            daemon=True)
        close = link.close
    else:
        server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        server.bind(("127.0.0.1", 4560))
        server.listen(1)
        th = threading.Thread(target=px4_trivial_server, args=(server, stop, count),
                              daemon=True)
        close = server.close
    th.start()
    proc = SitlProcess("px4", argv, workdir, env={"PX4_SIM_MODEL": "uuv_hippocampus"})
    try:
        end = time.monotonic() + 60
        while count[0] < 500:
            if time.monotonic() > end:
                raise RuntimeError(f"PX4 did not run: {proc.tail()}")
            time.sleep(0.05)
        return frames_per_second(count, 2.0, seconds)
    finally:
        proc.stop()
        stop.set()
        th.join(2)
        close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="wall time per measurement")
    ap.add_argument("--floor", action="store_true", help="ArduSub: also the floor (the "
                    "trivial physics plus one Simulator.advance_frame step)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        if os.environ.get("MARINE_SIM_ARDUSUB_SITL"):
            ours = ardusub_rate("ours", args.seconds, os.path.join(tmp, "a1"))
            trivial = ardusub_rate("trivial", args.seconds, os.path.join(tmp, "a2"))
            print(f"real ArduSub, BlueROV2 Heavy 1200 Hz: ours {ours:7.0f} frames/s "
                  f"({ours / 1200:4.1f}x real time), trivial physics {trivial:7.0f}/s: ratio "
                  f"{ours / trivial:4.2f} (goal >= 0.8)", flush=True)
            if args.floor:
                floor = ardusub_rate("floor", args.seconds, os.path.join(tmp, "a3"))
                print(f"  floor (trivial physics + one Simulator.advance_frame step) "
                      f"{floor:7.0f}/s: ratio to trivial {floor / trivial:4.2f}, ours / floor "
                      f"{ours / floor:4.2f}", flush=True)
        if os.environ.get("MARINE_SIM_PX4_SITL"):
            ours = px4_rate("ours", args.seconds, os.path.join(tmp, "p1"))
            trivial = px4_rate("trivial", args.seconds, os.path.join(tmp, "p2"))
            print(f"real PX4, HippoCampus 250 Hz: ours {ours:7.0f} frames/s "
                  f"({ours / 250:4.1f}x real time), trivial physics {trivial:7.0f}/s: ratio "
                  f"{ours / trivial:4.2f} (goal >= 0.8)", flush=True)


if __name__ == "__main__":
    main()
