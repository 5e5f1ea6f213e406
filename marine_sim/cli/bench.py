"""``marine-sim bench``: RK4 steps per second, compiled core vs a straightforward numpy baseline.

What is compared. The core row is the full model of each vehicle file, as the simulator runs
it: quaternion attitude, every hull term the file enables, the actuator states (propeller
speeds with 1 N thrust commands, fin angles) and the free-surface buoyancy fade (the bench
starts at the origin, z = 0, where a hull with a hydrostatics ``height`` is partly emerged).
The baseline is a textbook numpy *hull* model -- Euler angles and J(eta), M = M_RB + M_A,
C_RB(nu), the full C_A(nu), D = D_l + D_q |nu| (diagonal |nu|), submerged weight/buoyancy at
r_g / r_b, no current, tau = 0, the 6x6 matrices rebuilt on every call and
``np.linalg.solve``. It is the core's equations (to 1e-9, test_core_physics) only for a
submerged hull with none of the optional terms, deep below the surface: URIS and BlueROV2
Heavy hulls. It leaves out cross-flow drag, hull lift/drag, the damping speed schedule, the
zeroed C_A entries, surface (waterplane/GM) hydrostatics, the surface buoyancy fade and all
actuators; each row lists what its vehicle uses of these (:func:`baseline_omits`), so a
speed-up on REMUS or the Otter is against a smaller model, not the same equations. Both run
in this process.
"""
from __future__ import annotations

import dataclasses
import os
import platform
import time
from datetime import datetime, timezone

import numpy as np

from marine_sim.actuators import ActuatorSet
from marine_sim.constants import DEFAULT_INTEGRATION_STEP
from marine_sim.jit import JIT_ENABLED
from marine_sim.core.dynamics import X_NU, rk4_steps, rk4_steps_batch
from marine_sim.core.reference import reference_rk4_step
from marine_sim.core.simulator import Simulator
from marine_sim.vehicle.file import load_vehicle, shipped_vehicles


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo), else what the platform module knows."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_line() -> str:
    """Where and when a benchmark ran: CPU model, cores, load average now, date (UTC). Every
    figure a benchmark prints stands beside a baseline from the same run; this line says how
    busy the machine was while both ran."""
    load = "/".join(f"{x:.2f}" for x in os.getloadavg())
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return (f"machine: {cpu_model()}, {os.cpu_count()} cores, load average {load} "
            f"(1/5/15 min) at start; {when}")


def baseline_omits(veh) -> list:
    """What the core runs for ``veh`` that the numpy reference
    (:func:`~marine_sim.core.reference.reference_derivative`) leaves out, read from the vehicle
    file's sections; an empty list: the same hull equations."""
    raw = veh.raw
    omits = []
    if raw.get("cross_flow_drag"):
        omits.append("cross-flow drag")
    if raw.get("lift_drag"):
        omits.append("hull lift/drag")
    if any((raw.get("damping") or {}).get("speed_schedule") or ()):
        omits.append("damping speed schedule")
    if (raw.get("added_mass_coriolis") or {}).get("zeroed_entries"):
        omits.append("C_A zeroed entries")
    hydro = raw.get("hydrostatics") or {}
    if raw.get("type") == "surface":
        omits.append("surface hydrostatics")
    elif hydro.get("height"):
        omits.append("surface buoyancy fade (z = 0)")
    m, k = veh.actuators.n_thrusters, veh.actuators.n_fins
    if m or k:
        omits.append(f"actuators ({m} propeller{'s' * (m != 1)}"
                     + (f", {k} fin{'s' * (k != 1)}" if k else "") + ")")
    return omits


def _rate(fn, seconds: float) -> float:
    fn(10)  # warm-up (JIT compile, caches)
    n, elapsed = 100, 0.0
    while True:
        t0 = time.perf_counter()
        fn(n)
        elapsed = time.perf_counter() - t0
        if elapsed > seconds or n > 50_000_000:
            return n / elapsed
        n = int(n * max(2.0, 1.2 * seconds / max(elapsed, 1e-6)))


def _hull_only(veh):
    """The same vehicle without its actuators (the hull dynamics alone)."""
    return dataclasses.replace(veh, actuators=ActuatorSet())


def _single_rate(veh, seconds, h, mode=None, command=None):
    sim = Simulator(veh, integration_step=h)
    sim.reset(nu=(0.5, 0.1, 0.05, 0.01, 0.02, 0.05))
    if veh.actuators.n_thrusters and mode is not None:
        sim.set_thruster_commands(np.full(veh.actuators.n_thrusters, command), mode)

    def core(n):
        for _ in range(n):
            sim.advance(h)
    return _rate(core, seconds), sim.state_vector.size


def _kernel_rate(veh, seconds, h, mode=None, command=None):
    """RK4 steps/s of the compiled loop alone (many steps per call)."""
    sim = Simulator(veh, integration_step=h)
    if veh.actuators.n_thrusters and mode is not None:
        sim.set_thruster_commands(np.full(veh.actuators.n_thrusters, command), mode)
    x = sim.state_vector
    x[X_NU] = (0.5, 0.1, 0.05, 0.01, 0.02, 0.05)
    args = (sim.input_vector, *sim.kernel_args, h)
    return _rate(lambda n: rk4_steps(x, *args, n), seconds)


def _batch_rate(veh, seconds, h, batch):
    sim = Simulator(veh, integration_step=h)
    xs = np.tile(sim.state_vector, (batch, 1))
    xs[:, 7] = np.linspace(0.0, 1.0, batch)  # a spread of initial surge speeds
    us = np.zeros((batch, 6 + veh.actuators.n_thrusters + veh.actuators.n_fins))
    us[:, 0] = 10.0
    ok = np.ones(batch, dtype=np.bool_)
    args = sim.kernel_args

    def batched(n):
        rk4_steps_batch(xs, us, *args, h, max(1, n), ok)
    rate = _rate(batched, seconds) * batch
    return rate, bool(ok.all())


def _batch_params_rate(veh, seconds, h, batch):
    """As :func:`_batch_rate` with one parameter set per vehicle (yaw damping and surge added
    mass spread by +-10 %, a current per vehicle): the Monte Carlo case."""
    import copy

    from marine_sim.core.batch import pack_batch, rk4_steps_batch_params
    from marine_sim.core.environment import Environment
    from marine_sim.vehicle.file import parse_vehicle

    vehicles, envs = [], []
    for f in np.linspace(0.9, 1.1, batch):
        raw = copy.deepcopy(dict(veh.raw))
        raw["damping"]["linear"][5] *= f
        raw["added_mass"][0] *= f
        vehicles.append(parse_vehicle(raw, veh.name))
        envs.append(Environment(current_ned=(0.1 * (f - 1.0), 0.0, 0.0)))
    args = pack_batch(vehicles, envs)
    sim = Simulator(veh, integration_step=h)
    xs = np.tile(sim.state_vector, (batch, 1))
    xs[:, 7] = np.linspace(0.0, 1.0, batch)
    us = np.zeros((batch, 6 + veh.actuators.n_thrusters + veh.actuators.n_fins))
    us[:, 0] = 10.0
    ok = np.ones(batch, dtype=np.bool_)

    def batched(n):
        rk4_steps_batch_params(xs, us, *args, h, max(1, n), ok)
    return _rate(batched, seconds) * batch, bool(ok.all())


def run(seconds: float = 1.0, batch: int = 1000) -> dict:
    """Print and return the figures (steps/s); everything runs in this process."""
    h = DEFAULT_INTEGRATION_STEP
    results = {}
    print(machine_line())
    print(f"marine-sim bench: RK4 steps/s, h = {h} s, one step per call from Python, numba "
          f"JIT {'on' if JIT_ENABLED else 'OFF (pure Python fallback)'}")
    print("core: the vehicle's full model (quaternions, its hull terms, actuator states, "
          "starting at z = 0); baseline: a textbook numpy hull model (Euler angles, M, C_RB, "
          "C_A, D, submerged restoring, tau = 0, no actuators); 'baseline omits' lists the "
          "parts of each vehicle's model the baseline does not compute")
    print(f"{'vehicle':16s} {'states':>6s} {'core steps/s':>14s} {'baseline steps/s':>17s} "
          f"{'speed-up':>9s}  baseline omits")
    for name in shipped_vehicles():
        veh = load_vehicle(name)
        core_rate, states = _single_rate(veh, seconds, h, "thrust", 1.0)
        x = np.array([0, 0, 0, 0.0, 0.0, 0.0, 0.5, 0.1, 0.05, 0.01, 0.02, 0.05])
        tau = np.zeros(6)

        def base(n, x=x, hull=veh.hull):
            y = x
            for _ in range(n):
                y = reference_rk4_step(hull, y, tau, h)
        base_rate = _rate(base, seconds / 2)
        results[name] = (core_rate, base_rate)
        print(f"{name:16s} {states:6d} {core_rate:14,.0f} {base_rate:17,.0f} "
              f"{core_rate / base_rate:8.1f}x  {', '.join(baseline_omits(veh)) or '-'}")

    heavy = load_vehicle("bluerov2_heavy")
    per_full = 1e6 / _kernel_rate(heavy, seconds, h, "pwm", 1700.0)
    per_hull = 1e6 / _kernel_rate(_hull_only(heavy), seconds, h)
    results["bluerov2_heavy_us_per_step"] = (per_full, per_hull)
    print(f"BlueROV2 Heavy inside the kernel (no Python call), pwm commands, 8 dc-motor + "
          f"propeller states: {per_full:.2f} us/RK4 step; hull alone {per_hull:.2f} us -> "
          f"actuators {per_full - per_hull:.2f} us/step")

    uris = load_vehicle("uris")
    for label, veh in (("URIS with its 4 thruster states", uris),
                       ("URIS hull only", _hull_only(uris))):
        rate, finite = _batch_rate(veh, seconds, h, batch)
        results[f"batch {label}"] = rate
        print(f"batched, N = {batch}, {label}: {rate:,.0f} vehicle-steps/s "
              f"({'all finite' if finite else 'NON-FINITE rows'})")
    rate, finite = _batch_params_rate(uris, seconds, h, batch)
    results["batch URIS per-vehicle parameters"] = rate
    print(f"batched, N = {batch}, URIS with its 4 thruster states, one parameter set per "
          f"vehicle (Monte Carlo): {rate:,.0f} vehicle-steps/s "
          f"({'all finite' if finite else 'NON-FINITE rows'})")
    return results
