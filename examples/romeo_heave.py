"""Indiveri 2004's ROMEO heave identification (pp. 73-77; docs/sources.md), on the simulator.

1. Five heave experiments like the lecture's Antarctic ones: buoyancy positive (1, 2), neutral
   (3) and negative (4, 5), set by changing the ballast of config/romeo.yaml; thrust steps up
   and down from the four vertical thrusters (voltage mode, the lecture's tau = C_t V|V|), depth
   from the vehicle's depth meter (pressure noise of the file) at 10 Hz.
2. The logged force is the NOMINAL one, C_t V|V| summed over the thrusters, as the lecture's
   operators knew it; the simulated hull receives eta x that upward (the file's
   thrust_efficiency), the propeller-hull loss the eta model is about.
3. Each experiment is identified with the standard and the eta model
   (marine_sim.identification, integral method on the depth) and the five are pooled.

Printed: the pooled k_w, k_w|w|, eta and the weight each model reads, against the lecture's table
(Indiveri 2004, pp. 73-77) and the simulated truth.

    .venv/bin/python examples/romeo_heave.py [--seed N] [--json]
"""
from __future__ import annotations

import argparse
import copy
import json
import math

import numpy as np

from marine_sim.actuators import inverse, parse_actuators
from marine_sim.core.simulator import Simulator
from marine_sim.identification import identify, make_experiment, pool
from marine_sim.sensors.depth import DepthMeter
from marine_sim.vehicle.file import load_vehicle, parse_vehicle

RHO, G = 1025.0, 9.81            # the simulator's default environment
SAMPLE = 0.1                     # s: the lecture's depth meter at 10 Hz
HOLD = 15.0                      # s each thrust level is held (several heave time constants)
START_DEPTH = 100.0              # m: far from the surface and within ROMEO's 500 m
#: net weight G - B [N] of the five experiments (lecture: 1, 2 positive buoyancy, 3 neutral,
#: 4, 5 negative); the magnitudes are OUR choice (the lecture gives none)
NET_WEIGHT = (-60.0, -30.0, 0.0, 30.0, 60.0)
#: the lecture's table (p. 76): value, sigma
SEED = {"standard": {"linear_damping": (116.0, 53.0), "quadratic_damping": (403.0, 145.0)},
        "eta": {"linear_damping": (50.0, 12.0), "quadratic_damping": (424.0, 28.0),
                "eta": (0.57, 0.03)}}
VERTICAL = ("v_fore_port", "v_fore_starboard", "v_aft_port", "v_aft_starboard")


def ballasted(veh, net_weight: float):
    """The vehicle with buoyancy B = W - net_weight [N] (positive net weight = heavy)."""
    raw = copy.deepcopy(dict(veh.raw))
    weight = veh.hull.mass * G
    raw["hydrostatics"] = dict(raw["hydrostatics"], buoyancy=weight - net_weight)
    return parse_vehicle(raw, str(veh.source), veh.source)


def nominal_actuators(veh):
    """The operators' thruster model: the file without the thrust loss (eta = 1)."""
    raw = copy.deepcopy(dict(veh.raw))
    for t in raw["thrusters"]:
        t.pop("thrust_efficiency", None)
    return parse_actuators(raw, f"{veh.source} (nominal)")


def thrust_levels(rng, n_levels: int = 8, low: float = 60.0, high: float = 400.0):
    """Nominal heave force levels [N] (NED: + down), alternating in sign so the vehicle goes
    down and up, magnitudes spread over [low, high] so that w|w| and w are told apart."""
    mags = np.linspace(low, high, n_levels)
    rng.shuffle(mags)
    signs = np.where(np.arange(n_levels) % 2 == 0, 1.0, -1.0)
    return mags * signs * (1.0 if rng.random() < 0.5 else -1.0)


def depth_meter(veh, seed: int) -> DepthMeter:
    """The vehicle file's depth meter (its mount, noise and resolution)."""
    sc = veh.sensor_config
    d = sc.values["depth"]
    return DepthMeter(sc.depth_mount, noise=d["pressure_noise"],
                      resolution=d["pressure_resolution"], bias=d["pressure_bias"],
                      atmospheric_pressure=d["atmospheric_pressure"], water_density=RHO,
                      gravity=G, rng=np.random.default_rng(seed))


def heave_experiment(veh, net_weight: float, levels, *, seed: int, name: str):
    """Simulate one experiment; returns (Experiment of nominal tau and measured depth, true
    depth)."""
    sim = Simulator(ballasted(veh, net_weight), integration_step=2e-3)
    sim.reset(position=(0.0, 0.0, START_DEPTH))
    nominal = nominal_actuators(veh)
    idx = [veh.actuators.thruster_names.index(nm) for nm in VERTICAL]
    meter = depth_meter(veh, seed)
    per_level = int(round(HOLD / SAMPLE))
    n = per_level * len(levels)
    t = np.arange(n) * SAMPLE
    tau, depth, truth = np.empty(n), np.empty(n), np.empty(n)
    volts = np.zeros(veh.actuators.n_thrusters)
    tau_k = 0.0
    for k in range(n):
        force = levels[k // per_level]
        if k % per_level == 0:
            volts[:] = 0.0
            for i in idx:   # the nominal force shared by the four vertical thrusters
                volts[i] = inverse.command_for_force(nominal, i, force / 4, "voltage").command
            sim.set_thruster_commands(volts, "voltage")
            # what the operators log: the nominal thrust of these voltages along +z
            tau_k = sum(inverse.steady_output(nominal, i, volts[i], "voltage")[0] for i in idx)
        st = sim.state
        sample = meter.sample(st.position, st.quaternion)
        tau[k], depth[k], truth[k] = tau_k, sample.depth, sample.true_depth
        sim.advance(SAMPLE)
    exp = make_experiment(t, tau, pos=depth - START_DEPTH, dof="heave", name=name)
    return exp, truth


def run(seed: int = 0) -> dict:
    """Simulate and identify the five experiments; the pooled results and the truth."""
    veh = load_vehicle("romeo")
    rng = np.random.default_rng(seed)
    std = math.sqrt(depth_meter(veh, 0).depth_variance)   # [m], for the chi^2 test
    out = {"experiments": [], "truth": {}}
    fits = {"standard": [], "eta": []}
    for e, net in enumerate(NET_WEIGHT, start=1):
        exp, _ = heave_experiment(veh, net, thrust_levels(rng), seed=seed * 100 + e,
                                  name=f"romeo-heave-{e}")
        row = {"name": exp.name, "net_weight": net}
        for model in fits:
            res = identify(exp, model=model, method="integral", tau_hold="zoh",
                           noise_std=std)
            fits[model].append(res)
            row[model] = {"bias": res.physical["bias"], "bias_std": res.physical_std["bias"]}
        out["experiments"].append(row)
    hull = veh.hull
    eta = veh.actuators.thrusters[veh.actuators.thruster_names.index(VERTICAL[0])].efficiency
    out["truth"] = {"mass_eff": hull.mass + hull.added_mass[2, 2],
                    "linear_damping": hull.linear_damping[2, 2],
                    "quadratic_damping": hull.quadratic_damping[2, 2], "eta": eta[1]}
    for model, res in fits.items():
        p = pool(res)
        out[model] = {k: p.physical[k] for k in p.physical}
        out[model].update({f"{k}_std": p.physical_std[k] for k in p.physical_std})
    out["depth_noise_std"] = std
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="seed of the levels and sensor noise")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    a = ap.parse_args(argv)
    res = run(a.seed)
    if a.json:
        print(json.dumps(res, indent=1))
        return 0
    tr = res["truth"]
    print(f"ROMEO heave, 5 experiments x {len(thrust_levels(np.random.default_rng(0)))} levels"
          f" x {HOLD:g} s, depth at {1 / SAMPLE:g} Hz, noise {100 * res['depth_noise_std']:.2f}"
          " cm; pooled over the experiments (integral method)")
    print(f"{'':18s} {'simulated':>10s} {'standard':>18s} {'eta':>18s} {'seed standard':>16s}"
          f" {'seed eta':>14s}")
    for key in ("linear_damping", "quadratic_damping", "eta", "mass_eff"):
        cells = []
        for model in ("standard", "eta"):
            if key in res[model]:
                d = 4 if key == "eta" else 3
                cells.append(f"{res[model][key]:9.{d}f} ± {res[model][key + '_std']:<6.{d}f}")
            else:
                cells.append("-")
        seed = [f"{SEED[m][key][0]:g} ± {SEED[m][key][1]:g}" if key in SEED[m] else "-"
                for m in ("standard", "eta")]
        print(f"{key:18s} {tr[key]:10.3f} {cells[0]:>18s} {cells[1]:>18s} {seed[0]:>16s}"
              f" {seed[1]:>14s}")
    print("net weight G - B [N] read by each model (the standard model reads the upward "
          "thrust loss as extra weight):")
    for row in res["experiments"]:
        print(f"  {row['name']}: simulated {row['net_weight']:+7.1f}   standard "
              f"{row['standard']['bias']:+8.2f} ± {row['standard']['bias_std']:.2f}   eta "
              f"{row['eta']['bias']:+8.2f} ± {row['eta']['bias_std']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
