"""The stateful wrapper around the pure dynamics: ``reset`` / ``set_*`` / ``step`` / ``state``.

The caller's step ``dt`` and the integration step ``h`` are independent: each ``step(dt)`` runs
ceil(dt / h) equal RK4 sub-steps. Commands are held constant over a ``step`` call (zero-order
hold), which is what a controller running at a fixed rate does.

Waves, wind and a varying current (:mod:`marine_sim.core.sea`): when the environment has any,
each ``advance`` is split into pieces of at most ``wave_update_period`` and the field is
evaluated at the vehicle before each; without them nothing of it runs.

Seabed contact: when the environment has a seabed, every ``advance`` ends with
:func:`marine_sim.core.seabed.seabed_contact` on the new state (the hull is a sphere of
:func:`hull_contact_clearance` about the body origin); without one the check is a single test.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from marine_sim.actuators import inverse
from marine_sim.actuators.kernel import thruster_outputs_over_ground
from marine_sim.constants import DEFAULT_INTEGRATION_STEP
from marine_sim.core.dynamics import (FRAME_SIZE, N_RIGID, N_WRENCH, TERMS, W_NU, W_NUR,
                                      WORK_SHAPE, X_NU, X_POSITION, X_QUATERNION, derivative,
                                      generalized_forces, rk4_steps, rk4_steps_frame,
                                      state_frame)
from marine_sim.core.environment import Environment, gauss_markov_update
from marine_sim.core.kinematics import euler_to_quaternion, quaternion_to_euler, rotation_matrix
from marine_sim.core.model import EV_CURRENT, EV_RHO, pack_environment, pack_hull
from marine_sim.core.sea import SeaField
from marine_sim.core.seabed import seabed_contact
from marine_sim.errors import NonFiniteStateError


class KernelArgs(NamedTuple):
    """The parameter arrays every dynamics kernel takes after (x, u), in this order
    (:mod:`marine_sim.core.dynamics`: ``rk4_steps(x, u, *sim.kernel_args, h, n)``): the hull
    matrices and values (:func:`marine_sim.core.model.pack_hull`), the environment values, the
    thruster and fin tables (:mod:`marine_sim.actuators`) and the per-thruster mode codes."""

    hull_matrices: np.ndarray
    hull_values: np.ndarray
    environment: np.ndarray
    thrusters: np.ndarray
    fins: np.ndarray
    modes: np.ndarray


@dataclass(frozen=True)
class VehicleState:
    """A snapshot of the vehicle (copies; NED world, FRD body, SI).

    t [s]; position (3) NED [m]; quaternion (4) w,x,y,z body->NED; euler (3) ZYX roll, pitch,
    yaw [rad]; nu (6) body velocities u,v,w [m/s], p,q,r [rad/s]; nu_dot (6) d(nu)/dt at this
    state and the current command; propeller_speed (m) [rev/s]; thrust (m) [N];
    fin_angle (k) [rad]; current_ned (3) [m/s] the current the vehicle is in.
    """

    t: float
    position: np.ndarray
    quaternion: np.ndarray
    euler: np.ndarray
    nu: np.ndarray
    nu_dot: np.ndarray
    propeller_speed: np.ndarray
    thrust: np.ndarray
    fin_angle: np.ndarray
    current_ned: np.ndarray

    @property
    def rotation(self) -> np.ndarray:
        """R (3x3) body FRD -> world NED."""
        return np.asarray(rotation_matrix(self.quaternion))


DEFAULT_CONTACT_CLEARANCE = 0.1   # m, hull origin to keel when the file gives no hull size


def hull_contact_clearance(hull) -> float:
    """Distance [m] from the body origin to the hull's lowest point, for seabed contact.

    ``hydrostatics.height`` h given (submerged hulls): h / 2 (the origin taken at mid-height);
    else the cross-flow section height ("draft") T (surface hulls: origin near the waterline,
    keel T below it); else :data:`DEFAULT_CONTACT_CLEARANCE`.
    """
    if hull.height is not None:
        return 0.5 * float(hull.height)
    if hull.cross_flow is not None:
        return float(hull.cross_flow.draft)
    return DEFAULT_CONTACT_CLEARANCE


class Simulator:
    """Steps one vehicle in an environment with fixed-step RK4.

    contact_clearance [m] (seabed contact radius about the body origin): None = from the hull
    (:func:`hull_contact_clearance`)."""

    def __init__(self, vehicle, environment: Environment | None = None,
                 integration_step: float = DEFAULT_INTEGRATION_STEP, seed: int | None = None,
                 contact_clearance: float | None = None):
        if not (math.isfinite(integration_step) and integration_step > 0):
            raise ValueError(f"integration_step must be > 0 s, got {integration_step}")
        clearance = (hull_contact_clearance(vehicle.hull) if contact_clearance is None
                     else float(contact_clearance))
        if not (math.isfinite(clearance) and clearance >= 0):
            raise ValueError(f"contact_clearance must be >= 0 m, got {contact_clearance}")
        self.contact_clearance = clearance
        self.in_contact = False   # the vehicle touched the seabed in the last advance/reset
        self.vehicle = vehicle
        self.environment = environment or Environment()
        self.integration_step = float(integration_step)
        self._rng = np.random.default_rng(seed)
        self._mats, self._hv = pack_hull(vehicle.hull, self.environment)
        act = vehicle.actuators
        self._thr = np.ascontiguousarray(act.thr_table, dtype=float)
        self._fin = np.ascontiguousarray(act.fin_table, dtype=float)
        self._m, self._k = act.n_thrusters, act.n_fins
        self._modes = np.zeros(self._m, dtype=np.int64)
        if self._m:
            self._modes[:] = act.mode_code(act.default_mode)
        self._u = np.zeros(N_WRENCH + self._m + self._k)
        self._x = np.zeros(N_RIGID + self._m + self._k)
        self._before = np.empty_like(self._x)     # advance_frame's copy for an error report
        self._frame = np.empty(FRAME_SIZE)
        seabed = self.environment.seabed
        self._seabed = seabed if seabed.present else None   # None: the hot path's early-out
        self._seabed_cos = -float(seabed.normal[2])          # cos(slope angle)
        self.sea = (SeaField(self.environment, vehicle.hull, self._rng)
                    if self.environment.time_varying else None)
        self.reset()

    # ----------------------------------------------------------------------------- set-up
    @property
    def thruster_names(self) -> tuple:
        return tuple(self.vehicle.actuators.thruster_names)

    @property
    def fin_names(self) -> tuple:
        return tuple(self.vehicle.actuators.fin_names)

    @property
    def kernel_args(self) -> KernelArgs:
        """The kernels' parameter arrays (live: the simulator's own, not copies)."""
        return KernelArgs(self._mats, self._hv, self._ev, self._thr, self._fin, self._modes)

    @property
    def input_vector(self) -> np.ndarray:
        """A copy of the kernel input u = [body wrench (6), thruster commands, fin commands]."""
        return self._u.copy()

    @property
    def time(self) -> float:
        return self._t

    def reset(self, position=None, euler=None, nu=None, actuator_state=None) -> VehicleState:
        """Back to t = 0 at the given pose/velocity (NED/FRD; default: at rest at the origin,
        level, heading north) with actuators at rest and all commands zero."""
        self._x = initial_state(position, euler, nu, self._m + self._k, actuator_state)
        self._u[:] = 0.0
        self._t = 0.0
        self._current = self.environment.current.copy()
        self._ev = pack_environment(self.environment, self._current)
        self.in_contact = False
        if self._seabed is not None:
            self._seabed_contact(0.0)   # an initial pose inside the seabed starts on it
        if self.sea is not None:
            self.sea.reset()
            self.sea.update(0.0, self._x, self._ev, self._current)
        self._sea_fresh = self.sea is not None   # the sea field evaluated at this state
        return self.state

    def set_state(self, position=None, quaternion=None, nu=None) -> VehicleState:
        """Overwrite the pose and/or velocity now (None keeps that part): position (3) NED [m],
        quaternion (4) w, x, y, z body FRD -> NED (normalised here), nu (6) body FRD [m/s,
        rad/s].  Time, commands and actuator states are kept; seabed contact is applied."""
        if position is not None:
            self._x[X_POSITION] = _vec(position, 3, "position")
        if quaternion is not None:
            q = _vec(quaternion, 4, "quaternion")
            norm = float(np.linalg.norm(q))
            if norm < 1e-9:
                raise ValueError(f"quaternion must be non-zero, got {q.tolist()}")
            self._x[X_QUATERNION] = q / norm
        if nu is not None:
            self._x[X_NU] = _vec(nu, 6, "nu")
        self._sea_fresh = False
        self.in_contact = False
        if self._seabed is not None:
            self._seabed_contact(0.0)
        return self.state

    def set_body_wrench(self, tau) -> None:
        """Constant body-frame wrench [X, Y, Z, K, M, N] (FRD; N, N m) added to the actuators'."""
        self._u[:N_WRENCH] = _vec(tau, 6, "body wrench")

    def set_thruster_commands(self, values, mode: str | None = None) -> None:
        """One command per thruster (vehicle-file order) in the unit of ``mode``
        (thrust N | rpm rev/min | voltage V | pwm us | normalized 1); ``mode`` None keeps the
        current one."""
        if type(values) is list and len(values) == self._m and _fast_finite_list(values):
            vals = values     # the links' per-frame list of floats: checked without numpy
        else:
            vals = _vec(values, self._m, "thruster commands")
        if mode is not None:
            self._modes[:] = self.vehicle.actuators.mode_code(mode)
        self._u[N_WRENCH:N_WRENCH + self._m] = vals

    def set_fin_commands(self, values) -> None:
        """One deflection command [rad] per fin (vehicle-file order)."""
        self._u[N_WRENCH + self._m:] = _vec(values, self._k, "fin commands")

    # ----------------------------------------------------------------------------- running
    def step(self, dt: float) -> VehicleState:
        """Advance the simulation by dt seconds (ceil(dt/h) RK4 sub-steps)."""
        self.advance(dt)
        return self.state

    def advance(self, dt: float) -> None:
        """As :meth:`step` without building the state snapshot (the fast path)."""
        _check_step(dt)
        if self.sea is not None:
            self._advance_sea(dt)
            return
        self._integrate(dt)
        self._t += dt

    def _integrate(self, h: float) -> None:
        """h [s] of RK4 sub-steps (ceil(h / integration_step) of them) from the time now, then
        seabed contact and the Gauss-Markov current over h; time itself is the caller's."""
        n = self._substeps(h)
        before = self._x.copy()
        if not rk4_steps(self._x, self._u, self._mats, self._hv, self._ev, self._thr,
                         self._fin, self._modes, h / n, n):
            self._raise_non_finite(before, h)
        if self._seabed is not None:
            self._seabed_contact(h)
        self._step_gauss_markov(h)

    def _substeps(self, dt: float) -> int:
        return max(1, math.ceil(dt / self.integration_step - 1e-9))

    def _advance_sea(self, dt: float) -> None:
        """:meth:`advance` in a time-varying environment: pieces of at most the update
        period, the field evaluated at the vehicle before each (module docstring)."""
        pieces = max(1, math.ceil(dt / self.environment.wave_update_period - 1e-9))
        h = dt / pieces
        t0 = self._t
        for i in range(pieces):
            self._t = t = t0 + i * h
            if i > 0 or not self._sea_fresh:   # (the last advance's closing update is t0's)
                self.sea.update(t, self._x, self._ev, self._current)
            self._integrate(h)
            self.sea.advance_current(h)
        self._t = t0 + dt
        self.sea.update(self._t, self._x, self._ev, self._current)
        self._sea_fresh = True

    @property
    def wave_elevation(self) -> float:
        """Surface elevation [m, up] at the vehicle's horizontal position at the last update
        (0 without waves)."""
        return self.sea.elevation if self.sea is not None else 0.0

    def _step_gauss_markov(self, dt: float) -> None:
        gm = self.environment.current_gauss_markov
        if gm is not None:
            self._current = gauss_markov_update(self._current, self.environment.current, gm,
                                                dt, self._rng)
            self._ev[EV_CURRENT:EV_CURRENT + 3] = self._current

    def advance_frame(self, dt: float) -> list:
        """:meth:`advance`, then :meth:`frame`: the autopilot links' per-frame path, one
        compiled call (:func:`~marine_sim.core.dynamics.rk4_steps_frame`) where nothing acts
        after the integration (no seabed, no Gauss-Markov current), else the two in turn;
        the same numbers either way."""
        if (self._seabed is not None or self.environment.current_gauss_markov is not None
                or self.sea is not None):
            self.advance(dt)
            return self.frame()
        _check_step(dt)
        n = self._substeps(dt)
        if not rk4_steps_frame(self._x, self._u, self._mats, self._hv, self._ev, self._thr,
                               self._fin, self._modes, dt / n, n, self._before, self._frame):
            self._raise_non_finite(self._before.copy(), dt)
        self._t += dt
        return self._frame.tolist()

    def frame(self) -> list:
        """The state now as the frame vector (Python floats; layout
        :data:`marine_sim.core.dynamics.F_POSITION` ... ``F_NU_DOT``): position NED [m],
        velocity NED [m/s], quaternion, ZYX Euler [rad], nu, nu_dot (as :attr:`state` has
        them; the NED velocity is R(q) v summed as the dynamics sum it)."""
        state_frame(self._x, self._u, self._mats, self._hv, self._ev, self._thr, self._fin,
                    self._modes, self._frame)
        return self._frame.tolist()

    @property
    def state(self) -> VehicleState:
        x = self._x
        xdot = np.empty_like(x)
        work = np.empty(WORK_SHAPE)
        derivative(x, self._u, self._mats, self._hv, self._ev, self._thr, self._fin,
                   self._modes, xdot, work)
        thrust = np.zeros(self._m)
        torque = np.zeros(self._m)
        if self._m:  # nu_r as the derivative computed it
            thruster_outputs_over_ground(self._thr, self._modes, x[N_RIGID:],
                                         self._u[N_WRENCH:], work[W_NUR].copy(),
                                         work[W_NU].copy(), self._ev[EV_RHO], thrust, torque)
        q = x[X_QUATERNION].copy()
        return VehicleState(t=self._t, position=x[X_POSITION].copy(), quaternion=q,
                            euler=np.asarray(quaternion_to_euler(q)), nu=x[X_NU].copy(),
                            nu_dot=xdot[X_NU].copy(),
                            propeller_speed=x[N_RIGID:N_RIGID + self._m].copy(),
                            thrust=thrust, fin_angle=x[N_RIGID + self._m:].copy(),
                            current_ned=self._ev[EV_CURRENT:EV_CURRENT + 3].copy())

    def advance_speeds(self, state: VehicleState | None = None) -> np.ndarray:
        """Advance speed Va [m/s] at each thruster (vehicle-file order) at ``state`` (default:
        now), from the body velocity relative to the water (over ground for a thruster with
        ``advance_speed: over_ground``)."""
        st = self.state if state is None else state
        nu_r = st.nu.copy()
        nu_r[:3] -= st.rotation.T @ st.current_ned
        act = self.vehicle.actuators
        return np.array([inverse.advance_speed(act, i, nu_r, st.nu) for i in range(self._m)])

    def set_propeller_speeds(self, speeds, mask) -> None:
        """Overwrite the propeller-speed states [rev/s] where ``mask`` is True (measured speeds
        from hardware replace the motor model's own state)."""
        sel = np.flatnonzero(np.asarray(mask, dtype=bool))
        self._x[N_RIGID + sel] = np.asarray(speeds, dtype=float)[sel]

    @property
    def state_vector(self) -> np.ndarray:
        """A copy of the kernel state x (see :mod:`marine_sim.core.dynamics`)."""
        return self._x.copy()

    def force_terms(self) -> dict:
        """Each generalised-force term at the current state, body FRD [N, N m] (diagnostics)."""
        work = np.zeros(WORK_SHAPE)
        generalized_forces(self._x, self._u, self._mats, self._hv, self._ev, self._thr,
                           self._fin, self._modes, work, np.zeros_like(self._x))
        return {name: work[i].copy() for i, name in enumerate(TERMS)}

    def kinetic_energy(self) -> float:
        """1/2 nu^T (M_RB + M_A) nu [J] (relative to the water when there is no current)."""
        nu = self._x[X_NU]
        return 0.5 * float(nu @ self.vehicle.hull.mass_matrix @ nu)

    # ----------------------------------------------------------------------------- internals
    def _seabed_contact(self, dt: float) -> None:
        """Project the state out of the seabed (friction acting over dt [s])."""
        x, sb = self._x, self._seabed
        # scalar clear-of-the-seabed test first, the same float operations as
        # Seabed.height_above, so that it agrees with seabed_contact bit for bit
        vertical = sb.depth + sb.slope_north * x[0] + sb.slope_east * x[1] - x[2]
        if vertical * self._seabed_cos - self.contact_clearance > 0.0:
            self.in_contact = False
            return
        position, nu, self.in_contact = seabed_contact(x[X_POSITION], x[X_QUATERNION], x[X_NU],
                                                       self._seabed, self.contact_clearance, dt)
        if self.in_contact:
            x[X_POSITION], x[X_NU] = position, nu

    def _raise_non_finite(self, last_finite: np.ndarray, dt: float) -> None:
        bad = self._x
        self._x = last_finite
        terms = self.force_terms()
        culprit = None
        for name, value in terms.items():
            if not np.all(np.isfinite(value)):
                culprit = f"`{name}` is not finite"
                break
        if culprit is None:
            name, value = max(terms.items(), key=lambda kv: float(np.max(np.abs(kv[1]))))
            culprit = (f"largest term `{name}` = {np.array2string(value, precision=3)} "
                       "at the last finite state (likely too large an integration step, or a "
                       "coefficient with a wrong sign or unit)")
        labels = ["x", "y", "z", "qw", "qx", "qy", "qz", "u", "v", "w", "p", "q", "r"]
        labels += [f"n_{n}" for n in self.thruster_names] + [f"fin_{n}" for n in self.fin_names]
        bad_entries = [labels[i] for i in np.flatnonzero(~np.isfinite(bad))][:6]
        raise NonFiniteStateError(
            f"vehicle `{self.vehicle.name}`: state became non-finite ({', '.join(bad_entries)}) "
            f"between t = {self._t:.6f} s and t = {self._t + dt:.6f} s; {culprit}")


def _check_step(dt: float) -> None:
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"step dt must be > 0 s, got {dt}")


def _fast_finite_list(values: list) -> bool:
    """Fast path of :func:`_vec`'s check for the autopilot links' per-frame command lists
    (numpy's per-call cost was most of a lockstep frame; ``bench/bench_autopilot.py``): every
    entry a finite int or float. Anything else, a failure included, goes through
    :func:`_vec`, the canonical check and error (tested alike:
    test_thruster_command_list_is_checked_like_an_array)."""
    for v in values:
        if type(v) is not float and type(v) is not int or not math.isfinite(v):
            return False
    return True


def initial_state(position=None, euler=None, nu=None, n_actuators: int = 0,
                  actuator_state=None) -> np.ndarray:
    """The kernel state x of a reset: position (3) NED [m], ZYX euler (3) [rad], nu (6) FRD
    [m/s, rad/s] (None: zeros), then the ``n_actuators`` actuator states (None: at rest);
    ValueError naming the part that has the wrong size or is not finite."""
    x = np.zeros(N_RIGID + n_actuators)
    x[X_POSITION] = _vec(position, 3, "position")
    e = _vec(euler, 3, "euler")
    x[X_QUATERNION] = euler_to_quaternion(e[0], e[1], e[2])
    x[X_NU] = _vec(nu, 6, "nu")
    if actuator_state is not None:
        x[N_RIGID:] = _vec(actuator_state, n_actuators, "actuator_state")
    return x


def _vec(value, n: int, what: str) -> np.ndarray:
    if value is None:
        return np.zeros(n)
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,):
        raise ValueError(f"{what} must have {n} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be finite, got {arr.tolist()}")
    return arr
