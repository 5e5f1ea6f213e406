"""``marine-sim allocate``: wanted body wrench -> per-thruster thrust, speed and command."""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

from marine_sim.actuators.modes import MODES, UNITS, mode_help
from marine_sim.cli.args import comma_floats
from marine_sim.constants import WATER_DENSITY
from marine_sim.errors import MarineSimError

NAME = "allocate"


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``allocate`` subcommand to an argparse subparsers object."""
    p = subparsers.add_parser(
        NAME, help="allocate a body wrench to the thrusters (and fins) of a vehicle",
        description="Bounded, prioritised least-squares allocation of a wanted body wrench "
                    "(FRD) with saturation that keeps the wanted direction (or, with --priority, serves "
                    "the priority DOF first: surge first by default for fin-steered vehicles); "
                    "prints per-thruster force on the hull [N], propeller speed [rpm], the "
                    "command in --mode units and the wrench the forward chain achieves at "
                    "steady state. A zero demand is exactly 0 N and the mode's neutral (0 rpm, "
                    "the ESC's neutral pulse, 0 V). Components beyond +-1e6 N / N m are refused "
                    "(exit 2).")
    p.add_argument("vehicle", help="shipped vehicle name or path to a vehicle YAML file")
    p.add_argument("--wrench", type=comma_floats(6, "--wrench"), required=True, metavar="X,Y,Z,K,M,N",
                   help="wanted body-frame (FRD) wrench [N, N, N, N m, N m, N m]")
    p.add_argument("--speed", type=float, default=0.0,
                   help="surge speed through the water [m/s] (propeller inflow, fin authority; "
                        "default 0)")
    p.add_argument("--mode", default="thrust", choices=MODES,
                   help=f"command to print: {mode_help()} (default thrust)")
    p.add_argument("--dof", default=None, metavar="LETTERS",
                   help="DOF to meet, SNAME letters of XYZKMN, e.g. XZMN (default all six; "
                        "the others are left free)")
    p.add_argument("--priority", default="auto", metavar="LETTERS|auto|none",
                   help="DOF served first when the wrench cannot be met: auto (X for vehicles "
                        "with fins, else none), none (keep the wanted direction) or SNAME "
                        "letters, e.g. X (default auto)")
    p.add_argument("--no-fins", action="store_true", help="thrusters only")
    p.add_argument("--water-density", type=float, default=WATER_DENSITY, help=f"[kg/m^3] (default {WATER_DENSITY:g})")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)
    return p


def _clean(a):
    return [None if not math.isfinite(float(v)) else float(v) for v in np.asarray(a).ravel()]


def run(args) -> int:
    from marine_sim.actuators.allocation import allocate, check_wrench
    from marine_sim.vehicle.file import load_vehicle

    problem = check_wrench(args.wrench)
    if problem:
        raise MarineSimError(f"--wrench: {problem}")
    veh = load_vehicle(args.vehicle)
    act = veh.actuators
    if act.n_thrusters == 0 and act.n_fins == 0:
        raise MarineSimError(f"{veh.source}: vehicle `{veh.name}` has no thrusters or fins")
    if not (math.isfinite(args.speed)):
        raise MarineSimError(f"--speed must be finite, got {args.speed}")
    try:
        res = allocate(act, args.wrench, speed=args.speed, dof_mask=args.dof, mode=args.mode,
                       rho=args.water_density, use_fins=not args.no_fins,
                       priority="" if args.priority == "none" else args.priority)
    except ValueError as exc:
        raise MarineSimError(str(exc)) from None
    m = act.n_thrusters
    if args.json:
        out = {"vehicle": veh.name, "mode": args.mode, "speed": args.speed,
               "thrusters": list(act.thruster_names), "fins": list(act.fin_names),
               "thrust": _clean(res.thrust), "rpm": _clean(res.rpm),
               "command": _clean(res.command), "voltage": _clean(res.voltage),
               "fin_angle": _clean(res.fin_angle), "wanted": _clean(res.wanted),
               "achieved": _clean(res.achieved), "unachieved": _clean(res.unachieved),
               "saturated": [bool(s) for s in res.saturated], "scale": res.scale,
               "dof_mask": [bool(b) for b in res.dof_mask], "priority": args.priority}
        print(json.dumps(out, indent=2))
        return 0
    unit = UNITS[args.mode]
    print(f"vehicle {veh.name}: mode {args.mode}, speed {args.speed:g} m/s, B rank {act.rank}, "
          f"condition {act.condition_number:.3g}")
    print(f"{'thruster':16s} {'thrust [N]':>11s} {'n [rpm]':>10s} {'command [' + unit + ']':>16s}"
          f" {'voltage [V]':>12s}  sat")
    for i, name in enumerate(act.thruster_names):
        print(f"{name:16s} {res.thrust[i]:11.4f} {res.rpm[i]:10.1f} {res.command[i]:16.4f} "
              f"{res.voltage[i]:12.4f}  {'*' if res.saturated[i] else ''}")
    for j, name in enumerate(act.fin_names):
        print(f"fin {name:12s} {res.fin_angle[j]:11.5f} rad{'':29s}"
              f"{'*' if res.saturated[m + j] else ''}")
    fmt = lambda v: ", ".join(f"{x:.4g}" for x in v)  # noqa: E731
    print(f"wanted     [{fmt(res.wanted)}]")
    print(f"achieved   [{fmt(res.achieved)}]   (scale {res.scale:.4g})")
    print(f"unachieved [{fmt(res.unachieved)}]")
    return 0
