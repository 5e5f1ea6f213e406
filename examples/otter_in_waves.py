"""The Otter and a BlueROV2 in a stated sea state: the figure and the numbers of docs/vehicles.md.

    python examples/otter_in_waves.py [--out docs/img/otter_waves.png] [--duration 120]

Sea: JONSWAP Hs 1.0 m, Tp 5.0 s, gamma 3.3, long-crested, travelling south (head seas for the
Otter heading north), seed 11; wind 8 m/s from the north with Harris gusts, seed 4; deep
water. The Otter starts at rest at its equilibrium draft with its propellers stopped; the
BlueROV2 is trimmed neutral (its 2.3 N of net buoyancy cancelled) at 2 m and at 50 m.
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from marine_sim.core.environment import Environment
from marine_sim.core.simulator import Simulator
from marine_sim.core.waves import SeaState
from marine_sim.core.wind import Wind
from marine_sim.vehicle.file import load_vehicle

SEA = Environment(waves=SeaState(hs=1.0, tp=5.0, spectrum="jonswap", gamma=3.3,
                                 direction=math.pi, seed=11),
                  wind=Wind(speed=8.0, direction=0.0, gusts="harris", seed=4))


def otter(duration, dt=0.05):
    sim = Simulator(load_vehicle("otter"), SEA)
    sim.reset()
    rows = []
    for _ in range(int(round(duration / dt))):
        sim.advance(dt)
        st = sim.state
        rows.append([st.t, *st.position, *st.euler, sim.wave_elevation])
    return np.array(rows)


def rov(depth, duration, dt=0.05):
    veh = load_vehicle("bluerov2_heavy")
    sim = Simulator(veh, SEA)
    sim.reset(position=(0.0, 0.0, depth))
    w, b = veh.hull.weight_and_buoyancy(SEA.gravity, SEA.water_density)
    sim.set_body_wrench([0, 0, b - w, 0, 0, 0])
    rows = []
    for _ in range(int(round(duration / dt))):
        sim.advance(dt)
        st = sim.state
        rows.append([st.t, *st.position, *st.current_ned])
    return np.array(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/img/otter_waves.png")
    ap.add_argument("--duration", type=float, default=120.0)
    args = ap.parse_args(argv)
    o = otter(args.duration)
    steady = o[o[:, 0] > 20.0]
    eta, heave = steady[:, 7], -steady[:, 3]
    print(f"Otter: eta sigma {np.std(eta):.3f} m (4 sigma {4 * np.std(eta):.2f} m), heave sigma "
          f"{np.std(heave):.3f} m, pitch sigma {math.degrees(np.std(steady[:, 5])):.2f} deg, "
          f"roll sigma {math.degrees(np.std(steady[:, 4])):.2f} deg, drift "
          f"({(o[-1, 1] - steady[0, 1]) / (o[-1, 0] - steady[0, 0]):+.3f}, "
          f"{(o[-1, 2] - steady[0, 2]) / (o[-1, 0] - steady[0, 0]):+.3f}) m/s N, E")
    r2, r50 = rov(2.0, 60.0), rov(50.0, 60.0)
    for name, r in (("2 m", r2), ("50 m", r50)):
        s = r[r[:, 0] > 10.0]
        print(f"BlueROV2 at {name}: orbital velocity sigma (N, D) {np.std(s[:, 4]):.4f}, "
              f"{np.std(s[:, 6]):.4f} m/s; position sigma (N, D) {np.std(s[:, 1]):.4f}, "
              f"{np.std(s[:, 3]):.4f} m")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    ax[0].plot(o[:, 0], o[:, 7], lw=0.8, label="wave elevation at the Otter [m]")
    ax[0].plot(o[:, 0], -o[:, 3], lw=0.8, label="Otter heave (up) [m]")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(o[:, 0], np.degrees(o[:, 5]), lw=0.8, label="pitch [deg]")
    ax[1].plot(o[:, 0], np.degrees(o[:, 4]), lw=0.8, label="roll [deg]")
    ax[1].legend(loc="upper right", fontsize=8)
    ax[2].plot(o[:, 0], o[:, 1], lw=0.8, label="Otter north [m] (wind from N)")
    ax[2].plot(r2[:, 0], r2[:, 3] - 2.0, lw=0.8, label="BlueROV2 depth - 2 m [m]")
    ax[2].plot(r50[:, 0], r50[:, 3] - 50.0, lw=0.8, label="BlueROV2 depth - 50 m [m]")
    ax[2].legend(loc="lower left", fontsize=8)
    ax[2].set_xlabel("t [s]")
    fig.suptitle("JONSWAP Hs 1.0 m, Tp 5 s, head seas; wind 8 m/s from N (seeds 11, 4)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
