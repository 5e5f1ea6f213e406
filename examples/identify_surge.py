"""The lecture notes' identification workflow (docs/sources.md) end to end, on a simulated URIS.

1. Run an uncoupled surge experiment with the core: the two horizontal thrusters (thrust mode)
   push steps and a sine, the vehicle starts 10 m deep; the log holds t, the surge force
   tau = (B T)_X from the thrusters' actual thrust [N], and the measured surge speed
   (with 5 mm/s white noise) and position.
2. Write it as a CSV log (t, tau, vel, pos), the format `marine-sim identify` reads.
3. Identify m_eff, the linear and quadratic damping and the bias by least squares (direct and
   integral methods) and compare with the vehicle file.

    .venv/bin/python examples/identify_surge.py [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from marine_sim.core.simulator import Simulator
from marine_sim.identification import make_experiment
from marine_sim.identification.data import write_csv
from marine_sim.vehicle.file import load_vehicle


def simulate_surge_log(duration: float = 60.0, dt: float = 0.05, noise: float = 0.005,
                       seed: int = 0):
    veh = load_vehicle("uris")
    sim = Simulator(veh)
    sim.reset(position=(0.0, 0.0, 10.0))
    b = veh.actuators.configuration_matrix
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    # steps of both signs and several amplitudes plus a sine, shared equally by the port and
    # starboard thrusters so that no yaw moment is produced
    force = (np.where((t % 20.0) < 10.0, 6.0, -4.0) + 2.0 * np.sin(2 * np.pi * t / 7.3))
    tau, vel, pos = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        sim.set_thruster_commands([force[k] / 2, force[k] / 2, 0.0, 0.0], "thrust")
        st = sim.state
        tau[k] = (b @ st.thrust)[0]
        vel[k], pos[k] = st.nu[0], st.position[0]
        sim.advance(dt)
    rng = np.random.default_rng(seed)
    return veh, make_experiment(t, tau, vel + rng.normal(scale=noise, size=n),
                                pos + rng.normal(scale=noise / 5, size=n), dof="surge",
                                name="uris-surge")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/identify"), help="output folder")
    ap.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    veh, exp = simulate_surge_log(seed=a.seed)
    log = a.out / "uris_surge.csv"
    write_csv(log, exp)
    cli = Path(sys.executable).with_name("marine-sim")
    proc = subprocess.run([str(cli), "identify", str(log), "--dof", "surge", "--method",
                           "both", "--tau-hold", "zoh", "--json"], capture_output=True, text=True, check=True)
    result = json.loads(proc.stdout)
    hull = veh.hull
    truth = {"mass_eff": hull.mass + hull.added_mass[0, 0],
             "linear_damping": hull.linear_damping[0, 0],
             "quadratic_damping": hull.quadratic_damping[0, 0], "bias": 0.0}
    print(f"URIS surge, {exp.n} samples at {exp.dt:g} s, log {log}")
    print("(the force is held over each sample: --tau-hold zoh; z = (estimate - file) / sigma)")
    print(f"{'':18s} {'vehicle file':>13s} {'direct':>30s} {'integral':>30s}")
    for key, true in truth.items():
        cells = []
        for m in ("direct", "integral"):
            est, std = result[m][key], result[m][key + "_std"]
            cells.append(f"{est:10.4f} ± {std:<8.4f} z {(est - true) / std:+5.1f}")
        print(f"{key:18s} {true:13.4f} {cells[0]:>30s} {cells[1]:>30s}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
