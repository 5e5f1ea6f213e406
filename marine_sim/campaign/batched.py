"""Several samples of a scenario stepped together by the per-vehicle batch kernel
(:func:`marine_sim.core.batch.rk4_steps_batch_params`): one compiled call per control step for
the whole chunk instead of one per sample. Each row runs the arithmetic of its own
``Simulator.advance``; the commands come from the same code as one sample's (the open-loop
command of t, or the closed-loop controllers of :mod:`marine_sim.campaign.closed_loop`, there
vectorised across the chunk's samples), so the rows equal
:func:`marine_sim.campaign.sample.run_sample`'s (tested: bit for bit for the open-loop
scenarios; within 1e-9 relative for the closed-loop ones, whose numpy transcendental
functions may round differently across array lengths); a row whose state stops being finite
gets the simulator's error class.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.campaign.closed_loop import CLOSED_LOOP, controller
from marine_sim.campaign.open_loop import command, metrics
from marine_sim.campaign.sample import NON_FINITE, finish, run_sample, start_states
from marine_sim.campaign.spec import CampaignSpec


def run_batch(spec: CampaignSpec, indices) -> list:
    """The result rows of ``indices`` (an open-loop scenario), in that order."""
    rows, starts = start_states(spec, indices)
    live = [k for k, st in enumerate(starts) if st is not None]
    trajs, ctrl = ({}, None)
    if live:
        trajs, ctrl = _step_together(spec, [starts[k] for k in live])
    position = {k: j for j, k in enumerate(live)}
    out = []
    for k, row in enumerate(rows):
        j = position.get(k)
        traj = trajs.get(j) if j is not None else None
        if j is not None and traj is None:
            row["error"] = NON_FINITE
        out.append(finish(spec, row, traj,
                          _metrics(spec, traj, ctrl, j) if traj is not None else {}))
    return out


def _metrics(spec, traj, ctrl, j) -> dict:
    from marine_sim.campaign.scenarios import final_state

    sc = spec.scenario
    out = ctrl.metrics(sc, j, traj) if ctrl is not None else metrics(sc, traj)
    out.update(final_state(traj))
    return out


def _step_together(spec, starts) -> tuple:
    """({position in starts: Trajectory} of the samples that stayed finite, the closed-loop
    controller or None); ``starts``: (Vehicle, Environment, kernel state) per sample."""
    from marine_sim.campaign.scenarios import Trajectory
    from marine_sim.core.batch import pack_batch, rk4_steps_batch_params
    from marine_sim.core.dynamics import N_RIGID, N_WRENCH
    from marine_sim.core.kinematics import quaternion_to_euler

    sc, dt = spec.scenario, spec.dt
    vehicles, envs, x0s = zip(*starts)
    args = pack_batch(vehicles, envs, sc["mode"])
    xs = np.ascontiguousarray(x0s)
    us = np.zeros((len(xs), N_WRENCH + xs.shape[1] - N_RIGID))
    ok = np.ones(len(xs), dtype=np.bool_)
    alive = np.ones(len(xs), dtype=bool)
    n = int(round(sc["duration"] / dt))
    t = np.round(np.arange(n + 1) * dt, 9)
    states = np.empty((n + 1, len(xs), 13))
    states[0] = xs[:, :13]
    sub = max(1, math.ceil(dt / spec.integration_step - 1e-9))   # as Simulator.advance
    ctrl = controller(sc, dt, xs[:, :13]) if sc["type"] in CLOSED_LOOP else None
    command_at = command(sc) if ctrl is None else None
    with np.errstate(all="ignore"):       # a row gone non-finite only feeds itself
        for i in range(1, n + 1):
            us[:] = command_at(t[i - 1]) if ctrl is None else ctrl.command(t[i - 1], xs[:, :13])
            rk4_steps_batch_params(xs, us, *args, dt / sub, sub, ok)
            alive &= ok
            states[i] = xs[:, :13]
    out = {}
    for k in np.flatnonzero(alive):
        eta = np.empty((n + 1, 6))
        eta[:, :3] = states[:, k, 0:3]
        for j in range(n + 1):
            eta[j, 3:] = quaternion_to_euler(states[j, k, 3:7])
        out[int(k)] = Trajectory(t, eta, states[:, k, 7:13].copy())
    return out, ctrl


def run_chunk(spec: CampaignSpec, indices) -> list:
    """The rows of several samples (one Dask task), stepped together in the per-vehicle batch
    kernel (the same numbers as one after the other); an autopilot scenario's one after
    the other, each with its SITL (:mod:`marine_sim.campaign.autopilot`)."""
    from marine_sim.campaign import autopilot

    if autopilot.is_autopilot(spec):
        return [autopilot.run_sample(spec, int(i)) for i in indices]
    if draws_sea(spec):      # the batch kernel evaluates no waves or wind
        return [run_sample(spec, int(i)) for i in indices]
    _one_kernel_thread_in_a_dask_worker()
    return run_batch(spec, [int(i) for i in indices])


def run_chunk_table(spec: CampaignSpec, indices):
    """:func:`run_chunk`'s rows as a pyarrow Table (:func:`marine_sim.campaign.results.to_table`,
    sorted by sample): what a campaign's task returns, so that the client receives a few
    column buffers per chunk and never builds a Python object per row."""
    from marine_sim.campaign.results import to_table

    return to_table(spec, run_chunk(spec, indices))


def draws_sea(spec: CampaignSpec) -> bool:
    """The spec draws waves or wind: its samples run one by one (their Simulator's sea
    field), not in the batch kernel."""
    return any(d.name.startswith(("env.waves.", "env.wind.")) for d in spec.draws)


def _one_kernel_thread_in_a_dask_worker() -> None:
    """A Dask worker is one of several processes sharing the cores (a LocalCluster runs one
    per core): its batch kernel runs on one thread, not on every core (oversubscription)."""
    try:
        from distributed import get_worker

        get_worker()
    except (ImportError, ValueError):
        return                     # not in a worker: the kernel may use every core
    try:     # (not through marine_sim.jit: importing it would make this a kernel source)
        import numba
    except ImportError:
        return
    numba.set_num_threads(1)
