"""N differently parameterised vehicles stepped together in one compiled call (Monte Carlo).

:func:`marine_sim.core.dynamics.rk4_steps_batch` steps N vehicles that share one parameter
set; :func:`rk4_steps_batch_params` gives each vehicle its own hull matrices and values,
environment (density, current, disturbance) and thruster and fin tables, stacked along a
leading axis by :func:`pack_batch`. Row i runs exactly the arithmetic of
``rk4_steps(xs[i], us[i], *simulator_i.kernel_args, h, n)``, so a batch reproduces the
one-vehicle :class:`~marine_sim.core.simulator.Simulator` bit for bit (:func:`pack_batch`
without its seabed contact and Gauss-Markov current, which it does not model, and refusing an
environment with waves, wind or a varying current; :class:`SimulatorBatch` with the seabed and
the sea fields of its simulators).
"""
from __future__ import annotations

import math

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
    for i, env in enumerate(environments):
        if env.time_varying:   # evaluated per vehicle by the Simulator's sea field only
            raise ValueError(f"environment {i} has waves, wind or a varying current, which the "
                             "batch kernel does not evaluate: step such vehicles one by one "
                             "with Simulator")
    if not vehicles or len(vehicles) != len(environments):
        raise ValueError(f"need one environment per vehicle, got {len(vehicles)} vehicles and "
                         f"{len(environments)} environments")
    hulls, tables = {}, {}   # vehicles shared by several rows (a Vehicle is immutable) pack once
    packed, thr, fin = [], [], []
    for v, e in zip(vehicles, environments):
        key = (id(v), e.water_density, e.gravity)
        if key not in hulls:
            hulls[key] = pack_hull(v.hull, e)
        if id(v) not in tables:
            tables[id(v)] = (np.asarray(v.actuators.thr_table, dtype=float),
                             np.asarray(v.actuators.fin_table, dtype=float))
        packed.append(hulls[key])
        thr.append(tables[id(v)][0])
        fin.append(tables[id(v)][1])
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
                     _read_only(np.ascontiguousarray(thr).reshape(len(vehicles), *thr[0].shape)),
                     _read_only(np.ascontiguousarray(fin).reshape(len(vehicles), *fin[0].shape)),
                     modes)


def _read_only(tables: np.ndarray) -> np.ndarray:
    """The stacked actuator tables read-only, as each vehicle's own are: the kernels then
    see one array type for a row and for a single Simulator's table, and numba compiles the
    RK4 chain once for both, not a second time for writable tables."""
    tables.setflags(write=False)
    return tables


@jit(parallel=True)
def rk4_steps_batch_params(xs, us, matrices, hull, env, thrusters, fins, modes, h, nsteps, ok):
    """Advance N vehicles in place, vehicle i with its own parameters (row i of every stacked
    array, see :class:`BatchArgs`) by nsteps RK4 steps of h seconds; ok[i] is set False where
    vehicle i's state stopped being finite (that row then holds the first non-finite state)."""
    for i in prange(xs.shape[0]):
        ok[i] = rk4_steps(xs[i], us[i], matrices[i], hull[i], env[i], thrusters[i], fins[i],
                          modes, h, nsteps)


@jit
def rk4_steps_batch_serial(xs, us, matrices, hull, env, thrusters, fins, modes, h, nsteps, ok):
    """:func:`rk4_steps_batch_params` on one thread: a world steps a few vehicles a few
    steps per call, where starting the parallel threads costs more than the steps (and a
    loaded machine may have no core to give them)."""
    for i in range(xs.shape[0]):
        ok[i] = rk4_steps(xs[i], us[i], matrices[i], hull[i], env[i], thrusters[i], fins[i],
                          modes, h, nsteps)


class SimulatorBatch:
    """Several :class:`~marine_sim.core.simulator.Simulator` of one actuator layout advanced
    together: :meth:`advance` is ``sim.advance(dt)`` of each, the integration in one compiled
    call (:func:`rk4_steps_batch_params`), the same numbers bit for bit; the seabed contact,
    which acts after the integration, is each simulator's own. Simulators with a sea field
    (waves, wind, a varying current) are advanced as their own ``advance`` does: pieces of
    at most the update period, each simulator's field evaluated at its vehicle before each
    piece (its own random walk), the pieces integrated together. Simulators with a
    Gauss-Markov current (its draw after each advance is per vehicle) are not batched
    (:func:`batch_key` None). A state going non-finite is reported by that simulator's own
    ``advance``, re-run from the last finite state (calm), or by its own error report for the
    piece that failed (sea): the same error naming the vehicle and the term."""

    def __init__(self, sims):
        self.sims = list(sims)
        keys = {batch_key(s) for s in self.sims}
        if len(keys) != 1 or None in keys:
            raise ValueError(f"a batch needs one actuator layout and integration step without "
                             f"a Gauss-Markov current; got {keys}")
        s0 = self.sims[0]
        args = [s.kernel_args for s in self.sims]
        self._mats = np.ascontiguousarray([a.hull_matrices for a in args])
        self._hv = np.ascontiguousarray([a.hull_values for a in args])
        self._thr = _read_only(np.ascontiguousarray([a.thrusters for a in args]).reshape(
            len(self.sims), *s0.kernel_args.thrusters.shape))
        self._fin = _read_only(np.ascontiguousarray([a.fins for a in args]).reshape(
            len(self.sims), *s0.kernel_args.fins.shape))
        self._xs = np.ascontiguousarray([s.state_vector for s in self.sims])
        self._us = np.ascontiguousarray([s.input_vector for s in self.sims])
        self._evs = np.ascontiguousarray([a.environment for a in args])
        self._ok = np.ones(len(self.sims), dtype=np.bool_)
        self.h = s0.integration_step
        self.failed = None        # index of the simulator whose advance raised

    def advance(self, dt: float) -> None:
        """Advance every simulator by dt [s] (ceil(dt/h) RK4 sub-steps each)."""
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"step dt must be > 0 s, got {dt}")
        n = max(1, math.ceil(dt / self.h - 1e-9))
        xs, us, evs, sims = self._xs, self._us, self._evs, self.sims
        modes = sims[0]._modes
        for i, s in enumerate(sims):
            if s._modes is not modes and (s._modes != modes).any():   # a mode of its own
                return self._one_by_one(dt)
            xs[i] = s._x
            us[i] = s._u
            evs[i] = s._ev
        if sims[0].sea is not None:
            return self._advance_sea(dt)
        self._ok[:] = True
        rk4_steps_batch_serial(xs, us, self._mats, self._hv, evs, self._thr, self._fin, modes,
                               dt / n, n, self._ok)
        for i, s in enumerate(sims):
            if not self._ok[i]:
                self.failed = i
                s.advance(dt)          # from the state it still holds: raises, naming it
                continue
            s._x[:] = xs[i]
            if s._seabed is not None:
                s._seabed_contact(dt)
            s._t += dt

    def _advance_sea(self, dt: float) -> None:
        """:meth:`Simulator._advance_sea <marine_sim.core.simulator.Simulator>` of every
        simulator, piece by piece, the integration of each piece in one call."""
        xs, us, evs, sims = self._xs, self._us, self._evs, self.sims
        pieces = max(1, math.ceil(dt / sims[0].environment.wave_update_period - 1e-9))
        h = dt / pieces
        n = max(1, math.ceil(h / self.h - 1e-9))
        t0 = [s._t for s in sims]
        for k in range(pieces):
            for i, s in enumerate(sims):
                if k > 0 or not s._sea_fresh:
                    s.sea.update(t0[i] + k * h, s._x, s._ev, s._current)
                evs[i] = s._ev
            before = xs.copy()
            self._ok[:] = True
            rk4_steps_batch_serial(xs, us, self._mats, self._hv, evs, self._thr, self._fin,
                                   sims[0]._modes, h / n, n, self._ok)
            for i, s in enumerate(sims):
                if not self._ok[i]:
                    self.failed = i
                    s._t = t0[i] + k * h
                    s._raise_non_finite(before[i].copy(), h)
                s._x[:] = xs[i]
                if s._seabed is not None:
                    s._seabed_contact(h)
                    xs[i] = s._x
                s.sea.advance_current(h)
        for i, s in enumerate(sims):
            s._t = t0[i] + dt
            s.sea.update(s._t, s._x, s._ev, s._current)
            s._sea_fresh = True

    def _one_by_one(self, dt: float) -> None:
        for i, s in enumerate(self.sims):
            self.failed = i
            s.advance(dt)
        self.failed = None


def batch_key(sim):
    """What simulators must share to be batched (None: this one cannot be: a Gauss-Markov
    current, whose draw after each advance is its own); simulators with a sea field batch
    with those of the same update period."""
    if sim.environment.current_gauss_markov is not None:
        return None
    a = sim.kernel_args
    sea = sim.environment.wave_update_period if sim.sea is not None else None
    return (a.thrusters.shape, a.fins.shape, sim.integration_step, sea)
