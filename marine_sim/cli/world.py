"""``marine-sim world FILE``: every vehicle of a world file on one clock, without ROS.

Vehicles with an ``autopilot`` entry wait for their SITL (one per vehicle, ``-I N``); the
world advances in lockstep with all of them. Vehicles with a ``hardware`` entry drive that rig
(disarmed unless ``--arm``). The others hold the ``--command`` given for them (none: neutral).
One status line a wall second; ``--csv`` writes every vehicle's true pose at its odometry
rate. ``register(sub)`` adds the command to an argparse sub-parser set.
"""
from __future__ import annotations

import csv
import sys
import threading
import time

from marine_sim.cli.entry import module_main
from marine_sim.constants import DEFAULT_WORLD_RATE
from marine_sim.errors import MarineSimError


def register(sub) -> None:
    p = sub.add_parser("world", help="several vehicles in one world on one clock (no ROS)",
                       description=__doc__)
    p.add_argument("world", help="shipped world name (config/worlds/<name>.yaml) or a path")
    p.add_argument("--duration", type=float, default=0.0,
                   help="stop after this sim time [s] (default 0: until Ctrl-C)")
    p.add_argument("--rate", type=float, default=DEFAULT_WORLD_RATE,
                   help="physics rate [Hz] (default %(default)g)")
    p.add_argument("--real-time-factor", type=float, default=1.0,
                   help="sim seconds per wall second (0 = as fast as possible; default 1)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (vehicle i: seed + i)")
    p.add_argument("--command", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="hold these thruster commands (the vehicle's command mode) on vehicle "
                   "NAME; repeat per vehicle")
    p.add_argument("--csv", default=None, metavar="PATH",
                   help="write t, vehicle, north, east, depth [m], roll, pitch, yaw [rad]")
    p.add_argument("--arm", action="store_true", help="arm the hardware of `hardware` entries")
    p.add_argument("--quiet", action="store_true", help="no status lines")
    p.set_defaults(func=run)


def build(world, rate: float, real_time_factor: float, seed, duration: float, events=None,
          sinks=None, sink_rates=None):
    """The WorldRunner of a world with its autopilot links attached."""
    from marine_sim.autopilot.links import attach_world_links
    from marine_sim.runtime.world import WorldConfig, WorldRunner

    wr = WorldRunner(world, WorldConfig(rate=rate, real_time_factor=real_time_factor,
                                        seed=seed, duration=duration, events=events or {}),
                     sinks=sinks, sink_every={n: max(1, round(rate / r))
                                              for n, r in (sink_rates or {}).items()})
    try:
        attach_world_links(wr)
    except Exception:
        wr.close()
        raise
    return wr


def _commands(args, world) -> dict:
    out = {}
    for text in args.command:
        name, _, values = text.partition("=")
        try:
            entry = world.entry(name)
        except KeyError as e:
            raise MarineSimError(f"--command {text!r}: {e.args[0]}") from None
        try:
            vals = [float(v) for v in values.split(",")]
        except ValueError:
            raise MarineSimError(f"--command {text!r}: values must be numbers") from None
        n = entry.vehicle.actuators.n_thrusters
        if len(vals) != n:
            raise MarineSimError(f"--command {text!r}: vehicle `{name}` has {n} thrusters "
                                 f"({', '.join(entry.vehicle.actuators.thruster_names)})")
        out[name] = vals
    return out


def run(args) -> int:
    from marine_sim.vehicle.world import load_world

    world = load_world(args.world)
    commands = _commands(args, world)
    from marine_sim.backends.world_sinks import open_world_sinks

    sinks, rates = open_world_sinks(world)
    wr = build(world, args.rate, args.real_time_factor, args.seed, args.duration,
               sinks=sinks, sink_rates=rates)
    for name, sink in sinks.items():
        if args.arm:
            sink.arm(True)
    writer, fh = None, None
    if args.csv:
        fh = open(args.csv, "w", newline="")
        writer = csv.writer(fh)
        writer.writerow(["t", "vehicle", "north", "east", "depth", "roll", "pitch", "yaw"])
    for name, r in wr.runners.items():
        if name in commands:
            r.command_timeout = 0.0          # held for the whole run
            problem = r.submit_thrusters(commands[name])
            if problem:
                raise MarineSimError(f"--command for `{name}`: {problem}")
        if writer is not None:
            r.add_hook(_csv_hook(writer, name))
    linked = ", ".join(f"{n} ({type(link).__name__} on {link.address[0]}:{link.address[1]})"
                       for n, link in wr.links.items())
    print(f"marine-sim world: {world.source}: {len(wr.runners)} vehicles "
          f"[{', '.join(wr.runners)}] in frame `{world.frame}`, physics {args.rate:g} Hz"
          + (f"; waiting for autopilots: {linked}" if linked else ""), flush=True)
    code = 0
    th_error: list = []

    def body():
        try:
            wr.run()
        except Exception as e:  # noqa: BLE001 - reported below, outputs already neutral
            th_error.append(e)
    th = threading.Thread(target=body, daemon=True)
    th.start()
    try:
        last = time.monotonic()
        while th.is_alive():
            th.join(1.0)
            if not args.quiet and time.monotonic() - last >= 1.0:
                last = time.monotonic()
                print(_status(wr), flush=True)
    except KeyboardInterrupt:
        wr.stop()
        th.join(2.0)
    finally:
        wr.close()
        if fh is not None:
            fh.close()
    if th_error:
        print(f"marine-sim world: {th_error[0]}", file=sys.stderr, flush=True)
        code = 1
    elif not args.quiet:
        print(_status(wr), flush=True)
    return code


def _status(wr) -> str:
    parts = []
    for name, r in wr.runners.items():
        x = r.sim.state_vector
        parts.append(f"{name} N {x[0]:.2f} E {x[1]:.2f} D {x[2]:.2f}")
    return f"t {wr.t:9.3f} s  {wr.achieved_rtf():7.1f}x  " + " | ".join(parts)


def _csv_hook(writer, name):
    def hook(tick):
        if "odometry" in tick.due:
            st = tick.samples["state"]
            writer.writerow([f"{tick.t:.6f}", name, *(f"{v:.6f}" for v in st.position),
                             *(f"{v:.6f}" for v in st.euler)])
    return hook


def main(argv=None) -> int:
    return module_main(register, "python -m marine_sim.cli.world", argv, command="world")


if __name__ == "__main__":
    sys.exit(main())
