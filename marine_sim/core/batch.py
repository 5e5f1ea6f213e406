"""N differently parameterised vehicles stepped together in one compiled call (Monte Carlo).

:func:`marine_sim.core.dynamics.rk4_steps_batch` steps N vehicles that share one parameter
set; :func:`rk4_steps_batch_params` gives each vehicle its own hull matrices and values,
environment (density, current, disturbance) and thruster and fin tables, stacked along a
leading axis by :func:`pack_batch`. Row i runs exactly the arithmetic of
``rk4_steps(xs[i], us[i], *simulator_i.kernel_args, h, n)``, so a batch reproduces the
one-vehicle :class:`~marine_sim.core.simulator.Simulator` bit for bit (without its seabed
contact and Gauss-Markov current, which the batch does not model).
"""
from __future__ import annotations

import numpy as np

from marine_sim.core.dynamics import rk4_steps
from marine_sim.core.model import pack_environment, pack_hull
from marine_sim.core.simulator import KernelArgs
from marine_sim.jit import jit, prange


# The kernel's parameter arrays, each stacked over N vehicles: matrices (N, 7, 6, 6),
# hull (N, HV_SIZE), env (N, EV_SIZE), thrusters (N, m, cols), fins (N, k,
# cols); modes (m,) int64 shared (one command mode per thruster for the whole batch).
BatchArgs = KernelArgs


def pack_batch(vehicles, environments, mode: str | None = None) -> BatchArgs:
    """Stack the kernel parameters of ``vehicles`` (each with its Environment, same length).
    All must have the same thrusters and fins in number and table layout (the same vehicle
    file with other numbers); ``mode``: the thrusters' command mode (default: the first
    vehicle's default mode)."""
    vehicles, environments = list(vehicles), list(environments)
    if not vehicles or len(vehicles) != len(environments):
        raise ValueError(f"need one environment per vehicle, got {len(vehicles)} vehicles and "
                         f"{len(environments)} environments")
    packed = [pack_hull(v.hull, e) for v, e in zip(vehicles, environments)]
    thr = [np.asarray(v.actuators.thr_table, dtype=float) for v in vehicles]
    fin = [np.asarray(v.actuators.fin_table, dtype=float) for v in vehicles]
    for i, (t, f) in enumerate(zip(thr, fin)):
        if t.shape != thr[0].shape or f.shape != fin[0].shape:
            raise ValueError(f"vehicle {i} ({vehicles[i].name}) has thruster/fin tables "
                             f"{t.shape}/{f.shape}, vehicle 0 {thr[0].shape}/{fin[0].shape}: "
                             "a batch needs one actuator layout")
    act = vehicles[0].actuators
    modes = np.zeros(act.n_thrusters, dtype=np.int64)
    if act.n_thrusters:
        modes[:] = act.mode_code(mode or act.default_mode)
    return BatchArgs(np.ascontiguousarray([p[0] for p in packed]),
                     np.ascontiguousarray([p[1] for p in packed]),
                     np.ascontiguousarray([pack_environment(e) for e in environments]),
                     np.ascontiguousarray(thr).reshape(len(vehicles), *thr[0].shape),
                     np.ascontiguousarray(fin).reshape(len(vehicles), *fin[0].shape),
                     modes)


@jit(parallel=True)
def rk4_steps_batch_params(xs, us, matrices, hull, env, thrusters, fins, modes, h, nsteps, ok):
    """Advance N vehicles in place, vehicle i with its own parameters (row i of every stacked
    array, see :class:`BatchArgs`) by nsteps RK4 steps of h seconds; ok[i] is set False where
    vehicle i's state stopped being finite (that row then holds the first non-finite state)."""
    for i in prange(xs.shape[0]):
        ok[i] = rk4_steps(xs[i], us[i], matrices[i], hull[i], env[i], thrusters[i], fins[i],
                          modes, h, nsteps)
