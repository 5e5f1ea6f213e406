"""``marine-sim``: the headless command line (simulate, allocate, identify, bench, sweep).

Thin adapter: parses options, builds a :class:`Simulator` from a vehicle file and writes CSV.
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import sys
import time

import numpy as np

from marine_sim.actuators.modes import MODES, mode_help
from marine_sim.cli.args import comma_floats
from marine_sim.cli.entry import run_command
from marine_sim.constants import DEFAULT_INTEGRATION_STEP, WATER_DENSITY
from marine_sim.errors import MarineSimError
from marine_sim.schema import counted

CSV_HEADER = ["t", "x", "y", "z", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r"]
SENSOR_COLUMNS = {   # --sensors: CSV columns per navigation sensor, in this order
    "dvl": ("dvl_vx", "dvl_vy", "dvl_vz", "dvl_altitude", "dvl_valid"),
    "altimeter": ("alt_range",),
    "gnss": ("gnss_fix", "gnss_lat", "gnss_lon"),
    "magnetometer": ("mag_x", "mag_y", "mag_z"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="marine-sim",
        description="6-DOF marine vehicle simulator (Fossen's model). World frame NED, body "
                    "frame FRD (x forward, y starboard, z down); SI units; angles in rad.")
    sub = parser.add_subparsers(dest="subcommand", metavar="COMMAND")
    sub.required = True
    _register_simulate(sub)
    _register_vehicles(sub)
    _register_bench(sub)
    for module in ("marine_sim.cli.allocate", "marine_sim.cli.identify",
                   "marine_sim.cli.hardware", "marine_sim.cli.hil", "marine_sim.cli.world",
                   "marine_sim.cli.sweep"):
        _register_optional(sub, module)
    return parser


def _register_optional(sub, module: str) -> None:
    import importlib

    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name != module:
            raise
        return
    mod.register(sub)


def _register_simulate(sub) -> None:
    p = sub.add_parser(
        "simulate", help="run a vehicle headless and write its trajectory as CSV",
        description="Simulate a vehicle with constant inputs; CSV columns "
                    "t,x,y,z,roll,pitch,yaw,u,v,w,p,q,r (NED/FRD; s, m, rad, m/s, rad/s), then "
                    "n_<thruster> [rev/s], thrust_<thruster> [N], fin_<fin> [rad].")
    p.add_argument("vehicle", help="shipped vehicle name (see `marine-sim vehicles`) or path "
                   "to a vehicle YAML file")
    p.add_argument("--duration", type=float, default=20.0, help="simulated time [s] (default 20)")
    p.add_argument("--dt", type=float, default=0.1, help="output step [s] (default 0.1)")
    p.add_argument("--integration-step", type=float, default=DEFAULT_INTEGRATION_STEP,
                   help="RK4 step [s] (default 0.001); each output step is split into equal "
                        "sub-steps no longer than this")
    p.add_argument("--wrench", type=comma_floats(6, "--wrench"), default=None,
                   metavar="X,Y,Z,K,M,N",
                   help="constant body-frame (FRD) generalised force [N, N m]")
    p.add_argument("--current", type=comma_floats(3, "--current"), default=None, metavar="N,E,D",
                   help="constant ocean current in NED [m/s]")
    p.add_argument("--initial", type=comma_floats(12, "--initial"), default=None,
                   metavar="x,y,z,roll,pitch,yaw,u,v,w,p,q,r",
                   help="initial pose (NED m, ZYX rad) and body velocity (m/s, rad/s) "
                        "(default: at rest, level, at the depth where the vehicle can rest: "
                        "0 for a surface craft, the floating depth of a buoyant one, else "
                        "1 m below full submersion; printed on stderr)")
    p.add_argument("--thrusters", type=comma_floats(None, "--thrusters"), default=None,
                   metavar="c1,c2,...", help="constant thruster commands, one per thruster in "
                   "vehicle-file order, in the unit of --mode")
    p.add_argument("--mode", default=None, choices=MODES,
                   help="thruster command mode: " + mode_help() + " (default: the vehicle's); "
                        "a command outside the thruster's range is refused (pwm: "
                        "[pwm_min, pwm_max] or 0 = no pulse)")
    p.add_argument("--fins", type=comma_floats(None, "--fins"), default=None, metavar="a1,a2,...",
                   help="constant fin deflection commands [rad], vehicle-file order")
    p.add_argument("--initial-actuators", type=comma_floats(None, "--initial-actuators"),
                   default=None, metavar="n1,...,d1,...",
                   help="initial propeller speeds [rev/s] then fin angles [rad] "
                        "(default: at rest)")
    p.add_argument("--out", default=None, help="CSV file to write (default: stdout)")
    p.add_argument("--plot", default=None, help="PNG with track, depth, attitude, velocities")
    p.add_argument("--water-density", type=float, default=WATER_DENSITY, help=f"[kg/m^3] (default {WATER_DENSITY:g})")
    p.add_argument("--seabed", type=float, default=math.inf, metavar="DEPTH",
                   help="flat seabed at this depth [m] below the surface (default: none); the "
                        "vehicle stops on it")
    p.add_argument("--sensors", action="store_true",
                   help="add the vehicle's navigation-sensor readings at each row: "
                        + ",".join(c for cols in SENSOR_COLUMNS.values() for c in cols)
                        + " (DVL velocity [m/s] in its frame, altitude [m], valid 1/0; "
                        "altimeter range [m], -inf/inf out of range; GNSS fix 1/0, lat/lon "
                        "[deg]; magnetometer field [T] in its frame), only for sensors the "
                        "vehicle has; no bottom lock / no fix gives nan")
    p.add_argument("--seed", type=int, default=0,
                   help="sensor-noise seed for --sensors (default 0; negative = random)")
    p.set_defaults(func=run_simulate)


def _register_vehicles(sub) -> None:
    p = sub.add_parser("vehicles", help="list the shipped vehicle files",
                       description="List the vehicles shipped in config/ with their source.")
    p.set_defaults(func=run_vehicles)


def _register_bench(sub) -> None:
    p = sub.add_parser("bench", help="measure RK4 steps per second against a numpy baseline",
                       description="Prints RK4 steps/s per shipped vehicle (one step per call "
                       "from Python), the same for a straightforward numpy implementation "
                       "(matrices rebuilt each call) as the baseline, and the batched path "
                       "(N vehicles stepped together).")
    p.add_argument("--seconds", type=float, default=1.0,
                   help="wall time per measurement [s] (default 1)")
    p.add_argument("--batch", type=int, default=1000, help="vehicles in the batched run")
    p.set_defaults(func=run_bench)


def run_vehicles(args) -> int:
    from marine_sim.vehicle.file import load_vehicle, shipped_vehicles

    for name in shipped_vehicles():
        veh = load_vehicle(name)
        act = veh.actuators
        print(f"{name:16s} {counted(act.n_thrusters, 'thruster')}, {counted(act.n_fins, 'fin')}"
              f"  {veh.description}")
    return 0


def run_bench(args) -> int:
    from marine_sim.cli.bench import run

    run(seconds=args.seconds, batch=args.batch)
    return 0


def run_simulate(args) -> int:
    from marine_sim.core.environment import Environment
    from marine_sim.core.seabed import Seabed
    from marine_sim.core.simulator import Simulator
    from marine_sim.sensors.suite import SensorSuite
    from marine_sim.vehicle.file import load_vehicle

    if not (args.duration > 0 and math.isfinite(args.duration)):
        raise MarineSimError(f"--duration must be > 0 s, got {args.duration}")
    if not (args.dt > 0 and math.isfinite(args.dt)):
        raise MarineSimError(f"--dt must be > 0 s, got {args.dt}")
    if not args.seabed > 0:
        raise MarineSimError(f"--seabed must be a depth > 0 m, got {args.seabed}")
    veh = load_vehicle(args.vehicle)
    # the vehicle file's sea (waves, wind, ...) under the flags' density, current and seabed
    env = dataclasses.replace(
        veh.environment or Environment(), water_density=args.water_density,
        current_ned=tuple(args.current) if args.current is not None else (0, 0, 0),
        seabed=Seabed(args.seabed))
    sim = Simulator(veh, environment=env, integration_step=args.integration_step)
    _start(sim, veh, args)
    suite = (SensorSuite(veh.sensor_config, None, {}, 1.0 / args.dt, args.seed,
                         args.water_density, env.gravity) if args.sensors else None)
    sensors = [name for name in SENSOR_COLUMNS if suite is not None and name in suite.present]
    header = CSV_HEADER + [f"n_{n}" for n in sim.thruster_names] + \
        [f"thrust_{n}" for n in sim.thruster_names] + [f"fin_{n}" for n in sim.fin_names] + \
        [c for name in sensors for c in SENSOR_COLUMNS[name]]
    steps = int(round(args.duration / args.dt))
    rows = np.empty((steps + 1, len(header)))
    rows[0] = _row(sim.state, suite, sensors, sim)
    wall0 = last = time.monotonic()
    for i in range(1, steps + 1):
        sim.advance(args.dt)
        rows[i] = _row(sim.state, suite, sensors, sim)
        rows[i, 0] = round(i * args.dt, 9)  # exact output times, not the accumulated sum
        now = time.monotonic()
        if now - last > 2.0:
            last = now
            print(f"simulate: t = {sim.time:.1f} / {args.duration:.1f} s "
                  f"({100.0 * i / steps:.0f} %, {now - wall0:.0f} s wall)", file=sys.stderr)
    _write_csv(args.out, header, rows)
    if args.plot:
        from marine_sim.plotting import plot_run

        plot_run(rows, header, args.plot, title=f"{veh.name}: {args.duration:g} s")
    return 0


def _start(sim, veh, args) -> None:
    """Initial state and the constant inputs of ``simulate``."""
    m, k = veh.actuators.n_thrusters, veh.actuators.n_fins
    if args.initial is not None:
        init = np.asarray(args.initial, dtype=float)
    else:            # where it can rest, like the node (a submerged hull at z = 0 would move)
        init = np.zeros(12)
        from marine_sim.core.restoring import rest_depth

        init[2] = rest_depth(veh.hull, sim.environment.gravity, args.water_density)
        print(f"simulate: start at rest, level, depth {init[2]:.3f} m (NED z; --initial to "
              "choose)", file=sys.stderr)
    try:
        sim.reset(position=init[0:3], euler=init[3:6], nu=init[6:12],
                  actuator_state=args.initial_actuators)
        if args.wrench is not None:
            sim.set_body_wrench(args.wrench)
        if args.thrusters is not None:
            from marine_sim.runtime.commands import (check_command, clamp_command,
                                                     thruster_limits)

            mode = args.mode or veh.actuators.default_mode
            limits = thruster_limits(veh.actuators, mode)
            cmd, problem = check_command(args.thrusters, limits)
            if problem is not None:
                raise MarineSimError(f"--thrusters: {problem}")
            cmd, clamped = clamp_command(cmd, limits)
            if clamped.any():
                print("simulate: --thrusters clamped to the limits at rest: "
                      + ", ".join(f"{n} {a:g} -> {c:g} {limits.unit}" for n, a, c, k in
                                  zip(limits.names, args.thrusters, cmd, clamped) if k),
                      file=sys.stderr)
            sim.set_thruster_commands(cmd, args.mode)
        elif args.mode is not None and m:
            sim.set_thruster_commands(np.zeros(m), args.mode)
        if args.fins is not None:
            sim.set_fin_commands(args.fins)
    except ValueError as exc:  # wrong number of thruster/fin values, etc.
        raise MarineSimError(f"{veh.source}: {exc} (vehicle `{veh.name}` has {m} thrusters "
                             f"{list(sim.thruster_names)} and {k} fins {list(sim.fin_names)})")


def _write_csv(path, header, rows) -> None:
    out = open(path, "w", newline="") if path else sys.stdout
    try:
        writer = csv.writer(out)
        writer.writerow(header)
        for row in rows:
            writer.writerow([repr(float(v)) for v in row])
    finally:
        if path:
            out.close()


def _row(st, suite=None, sensors=(), sim=None) -> np.ndarray:
    row = np.concatenate(([st.t], st.position, st.euler, st.nu, st.propeller_speed,
                          st.thrust, st.fin_angle))
    if not sensors:
        return row
    samples = suite.sample(frozenset(sensors), sim)
    return np.concatenate([row] + [_sensor_values(name, samples[name]) for name in sensors])


def _sensor_values(name: str, sample) -> list:
    """The SENSOR_COLUMNS values of one sensor sample."""
    if name == "dvl":
        return [*sample.velocity, sample.altitude, float(sample.valid)]
    if name == "altimeter":
        return [sample.range]
    if name == "gnss":
        return [float(sample.fix), sample.lat_deg, sample.lon_deg]
    return list(sample.field)   # magnetometer


def main(argv=None) -> int:
    return run_command(build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
