"""``marine-sim identify``: least-squares identification of one DOF from logged runs."""
from __future__ import annotations

import argparse
import json
import sys

from marine_sim.identification.data import DOFS

NAME = "identify"


def _terms(text: str) -> tuple:
    drop = {t.strip() for t in text.split(",") if t.strip()}
    bad = drop - {"linear", "quadratic", "bias"}
    if bad:
        raise argparse.ArgumentTypeError(f"--drop: unknown term(s) {sorted(bad)}; choose from "
                                         "linear, quadratic, bias")
    return tuple(t for t in ("linear", "quadratic", "bias") if t not in drop)


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``identify`` subcommand to an argparse subparsers object."""
    p = subparsers.add_parser(
        NAME, help="identify a DOF's mass, damping and bias from logged runs (least squares)",
        description="Fit m_eff nu_dot + d_l nu + d_q nu|nu| = tau + b (= the notes' nu_dot = "
                    "alpha nu + beta nu|nu| + gamma tau + delta) to uncoupled single-DOF "
                    "experiments by least squares, with parameter standard deviations, the chi^2 "
                    "under-fitting test and the significance test of each term (Indiveri 2004 pp. "
                    "64-80, Unit 02 URIS). Several LOGs are pooled (the lecture notes' Mean rows). "
                    "Frames NED/FRD, SI units, damping as positive magnitudes.")
    p.add_argument("logs", nargs="+", metavar="LOG",
                   help="CSV with header t [s], tau [N | N m], vel [m/s | rad/s] and/or pos "
                        "[m | rad]; or an MCAP recording of the simulator node (needs "
                        "--vehicle); with --thruster-map a CSV of command, thrust [N]")
    p.add_argument("--dof", choices=DOFS, help="the excited degree of freedom (required "
                                               "unless --thruster-map)")
    p.add_argument("--model", choices=("standard", "eta"), default="standard",
                   help="standard, or eta: the force is scaled by eta when negative (heave in "
                        "NED: pointing up), Indiveri 2004 p. 75 (default standard)")
    p.add_argument("--method", choices=("direct", "integral", "both"), default="both",
                   help="direct (Savitzky-Golay velocity/acceleration), integral (integrated "
                        "equation, no acceleration) or both (default)")
    p.add_argument("--drop", type=_terms, default=("linear", "quadratic", "bias"),
                   metavar="TERMS", dest="terms",
                   help="comma-separated terms to leave out of the model: linear, quadratic, "
                        "bias (e.g. after the significance test says so)")
    p.add_argument("--sg-window", type=int, default=None, metavar="N",
                   help="Savitzky-Golay window of the direct method [samples, odd] (default: "
                        "chosen automatically and reported)")
    p.add_argument("--sg-order", type=int, default=3, metavar="P",
                   help="Savitzky-Golay polynomial order (default 3)")
    p.add_argument("--noise-std", type=float, default=None, metavar="S",
                   help="sensor noise std of the logged vel [m/s, rad/s] (or pos [m, rad] when "
                        "there is no vel) for the chi^2 test (default: estimated from the log)")
    p.add_argument("--tau-hold", choices=("auto", "linear", "zoh"), default="auto",
                   help="how tau acts between samples: linear interpolation, held (zoh: "
                        "zero-order hold, e.g. a controller's command or a step experiment) or "
                        "auto (default): zoh when at least half of tau's one-sample changes "
                        "are zero, else the hold whose integrated fit has the smaller "
                        "residual; the choice is reported (text and --json)")
    p.add_argument("--level", type=float, default=0.05,
                   help="significance level of the parameter test (default 0.05)")
    p.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    p.add_argument("--plot", metavar="FIT.png", default=None,
                   help="save measured vs simulated velocity/position and residuals")
    p.add_argument("--vehicle", metavar="IN", default=None,
                   help="vehicle name or YAML: the thruster configuration matrix for MCAP logs "
                        "and the file --write-vehicle copies")
    p.add_argument("--write-vehicle", metavar="OUT.yaml", default=None,
                   help="write a copy of --vehicle with this DOF's identified added mass "
                        "(m_eff - rigid term) and damping (integral estimate when --method both)")
    p.add_argument("--thruster-map", action="store_true",
                   help="fit the static thruster map T = C_f V|V| (V >= 0), C_r V|V| (V < 0) to "
                        "a CSV with columns `command` and `thrust` [N]")
    p.set_defaults(func=run)
    return p


def _thruster_map(args) -> int:
    import numpy as np

    from marine_sim.identification.errors import IdentificationError
    from marine_sim.identification.thruster_map import fit_thruster_map

    outs = []
    for path in args.logs:
        try:
            data = np.genfromtxt(path, delimiter=",", names=True, comments="#")
        except (OSError, ValueError) as exc:
            raise IdentificationError(f"{path}: cannot read the CSV ({exc})") from None
        cols = data.dtype.names or ()
        if "command" not in cols or "thrust" not in cols:
            raise IdentificationError(f"{path}: a thruster-map CSV needs the columns `command` "
                                      f"and `thrust`; its header is {list(cols)}")
        tm = fit_thruster_map(data["command"], data["thrust"], noise_std=args.noise_std,
                              where=path)
        outs.append(tm.to_dict())
        if not args.json:
            print(f"{path}: T = C V|V|: C_forward = {tm.c_forward:.6g} ± {tm.c_forward_std:.2g}, "
                  f"C_reverse = {tm.c_reverse:.6g} ± {tm.c_reverse_std:.2g} N/unit^2, residual "
                  f"std {tm.residual_std:.4g} N ({tm.n} samples)")
    if args.json:
        print(json.dumps(outs[0] if len(outs) == 1 else outs, indent=2))
    return 0


def run(args) -> int:
    from marine_sim.identification import report
    from marine_sim.identification.logs import load_log
    from marine_sim.identification.errors import IdentificationError
    from marine_sim.identification.models import identify, pool

    if args.thruster_map:
        return _thruster_map(args)
    if args.dof is None:
        raise IdentificationError("--dof is required (surge, sway, heave, roll, pitch or yaw)")
    if args.write_vehicle and not args.vehicle:
        raise IdentificationError("--write-vehicle needs --vehicle IN (the file to copy)")
    vehicle = None
    if args.vehicle:
        from marine_sim.vehicle.file import load_vehicle

        vehicle = load_vehicle(args.vehicle)
    exps = [load_log(path, args.dof, vehicle=vehicle) for path in args.logs]
    methods = ("direct", "integral") if args.method == "both" else (args.method,)
    results, per_exp = {}, {}
    for method in methods:
        rs = [identify(e, model=args.model, method=method, terms=args.terms,
                       sg_window=args.sg_window, sg_order=args.sg_order,
                       noise_std=args.noise_std, tau_hold=args.tau_hold, level=args.level)
              for e in exps]
        per_exp[method] = rs
        results[method] = pool(rs)
    if args.json:
        def obj(method):
            o = report.to_json(results[method])
            if len(exps) > 1:
                o["experiments"] = [report.to_json(r) for r in per_exp[method]]
            return o
        out = obj(methods[0]) if len(methods) == 1 else {m: obj(m) for m in methods}
        print(json.dumps(out, indent=2))
    else:
        for method in methods:
            print(report.text_report(results[method], per_exp[method] if len(exps) > 1
                                     else None))
            print()
    if args.plot:
        report.plot_fit(args.plot, exps[0], {m: per_exp[m][0] for m in methods})
        print(f"wrote {args.plot}", file=sys.stderr)
    if args.write_vehicle:
        from marine_sim.identification.vehicle_writer import write_vehicle

        best = results["integral" if "integral" in results else methods[0]]
        terms = tuple(t for t in ("linear", "quadratic") if t in args.terms)
        notes = write_vehicle(vehicle.source, args.write_vehicle, args.dof, best.physical,
                              best.physical_std, terms=terms,
                              source_note=", ".join(args.logs) + f" ({best.method} method)")
        for n in notes:
            print(f"note: {n}", file=sys.stderr)
        print(f"wrote {args.write_vehicle}", file=sys.stderr)
    return 0
