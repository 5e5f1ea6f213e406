"""Control allocation: wanted body wrench -> thruster forces, speeds and commands (+ fins).

The runner's ``cmd_wrench`` path, the ROS allocator node and ``marine-sim allocate`` call
:func:`allocate`. Method:

1. Linear model at the operating point: tau = A u with u = [thruster forces on the hull (m);
   fin deflections (k')]. Thruster columns are the configuration matrix B (Unit 02 "Thruster
   Configuration Matrix": [d_i; r_i x d_i], + reaction torque where configured); fin columns are
   d(fin wrench)/d(delta) at delta = 0 for the given water-relative velocity. Fins with no
   authority there (U = 0) are left out (k' <= k).
2. Bounds per variable: the force range each thruster reaches in the chosen command mode at
   its advance speed (speed limits; for voltage/pwm/normalized also V_max, i_max and the
   load), and +-min(max deflection, stall angle) per fin.
3. Weighted minimum-norm solution on the requested DOF: min sum w_i (u_i/s_i)^2 subject to
   A_mask u = tau_mask (s_i the variable's range, w_i its ``allocation_weight``), by the
   pseudo-inverse of the scaled matrix; the part of tau outside the range of A_mask (DOF the
   actuators cannot produce) is reported as unachieved.
4. Saturation: variables that leave their bounds are fixed at the bound one at a time and the
   rest re-solved in the null space (redistributed pseudo-inverse). If even that fails, the
   largest scale lambda in [0, 1] is found (bisection) for which lambda * tau is met exactly,
   so the achieved wrench keeps the wanted direction on the requested DOF. With a priority
   (``priority``; "auto" = surge first when fins take part, none otherwise) this is done level
   by level: the priority DOF first, then the other DOF, each later level moving in the null
   space of the DOF already served by the largest fraction its bounds allow. A fin-steered
   vehicle thus keeps its surge thrust when the wanted yaw is beyond the fins' authority at
   low speed (it speeds up and gains that authority) instead of scaling everything to ~0.
5. A few correction passes against the forward (nonlinear) chain remove the linearisation
   error of the fins and of the reaction torque.

``achieved`` is then recomputed with the forward steady-state chain at the final commands.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_sim.actuators import kernel
from marine_sim.actuators.fin_kernel import fin_force
from marine_sim.actuators import inverse as inv
from marine_sim.actuators.bounded_lsq import exact_solve, prioritised_solve
from marine_sim.actuators.config import ActuatorSet
from marine_sim.actuators.modes import MODE_THRUST, mode_code
from marine_sim.constants import WATER_DENSITY

DOF_LETTERS = "XYZKMN"
# Largest wanted force / moment component accepted [N, N m] (the simulator node's bound): far
# above any shipped vehicle's actuators, small enough that the allocation's squares stay finite.
MAX_WRENCH = 1e6


@dataclass(frozen=True)
class Allocation:
    """Result of :func:`allocate` (thrusters in vehicle-file order, then fins).

    thrust (m,) force on the hull along each thruster's direction [N]; n (m,) propeller speed
    [rev/s]; rpm (m,) = 60 n; command (m,) in ``mode`` units (N | rev/min | V | us | 1);
    voltage (m,) steady terminal voltage [V] (nan where the motor has no voltage model);
    fin_angle (k,) [rad]; achieved (6,) wrench [N, N m] (FRD) the forward chain produces at
    steady state with these commands; unachieved (6,) = wanted - achieved on the requested DOF
    (0 on the others); saturated (m + k,) bool: at a limit; scale: fraction lambda of the
    (reachable part of the) wanted wrench met; wanted (6,); dof_mask (6,) bool; mode str.
    """

    thrust: np.ndarray
    n: np.ndarray
    command: np.ndarray
    voltage: np.ndarray
    fin_angle: np.ndarray
    achieved: np.ndarray
    unachieved: np.ndarray
    saturated: np.ndarray
    scale: float
    wanted: np.ndarray
    dof_mask: np.ndarray
    mode: str

    @property
    def rpm(self) -> np.ndarray:
        return 60.0 * self.n


def parse_dof_mask(dof_mask) -> np.ndarray:
    """None (all six) | six booleans | a string of SNAME letters, e.g. "XZMN"."""
    if dof_mask is None:
        return np.ones(6, dtype=bool)
    if isinstance(dof_mask, str):
        letters = dof_mask.replace(",", "").upper()
        bad = [c for c in letters if c not in DOF_LETTERS]
        if bad or not letters:
            raise ValueError(f"dof mask {dof_mask!r}: use letters of {DOF_LETTERS}, e.g. 'XN'")
        return np.array([c in letters for c in DOF_LETTERS])
    mask = np.asarray(dof_mask, dtype=bool)
    if mask.shape != (6,):
        raise ValueError(f"dof mask must have 6 entries (X,Y,Z,K,M,N), got {mask.shape}")
    return mask


def actuator_wrench(act: ActuatorSet, thrust, fin_angle, nu_r, rho: float = WATER_DENSITY,
                    fin_mask=None) -> np.ndarray:
    """Forward steady-state wrench (6,) of hull forces ``thrust`` (m,) [N] and fin angles (k,)
    at body velocity nu_r relative to the water (thrust mode of the kernels: exact forces,
    reaction torque from the speed that produces them)."""
    tab, ftab = act.thr_table, act.fin_table
    nu_r = np.asarray(nu_r, dtype=float)
    tau = np.zeros(6)
    modes = np.full(act.n_thrusters, MODE_THRUST, dtype=np.int64)
    state = np.zeros(act.n_thrusters + act.n_fins)
    cmd = np.zeros(act.n_thrusters + act.n_fins)
    cmd[:act.n_thrusters] = thrust
    state[act.n_thrusters:] = fin_angle
    cmd[act.n_thrusters:] = fin_angle
    dot = np.zeros_like(state)
    kernel.actuator_derivative(tab, ftab, modes, state, cmd, nu_r, float(rho), tau, dot)
    return tau


def fin_columns(act: ActuatorSet, nu_r, rho: float = WATER_DENSITY, h: float = 1e-4) -> np.ndarray:
    """d(wrench)/d(delta_j) at delta = 0 (6 x k), central differences of the fin kernel."""
    ftab = act.fin_table
    nu_r = np.asarray(nu_r, dtype=float)
    cols = np.zeros((6, act.n_fins))
    for j in range(act.n_fins):
        pm = np.zeros((2, 6))           # the wrench at +h, at -h
        fin_force(ftab, j, h, nu_r, float(rho), pm, 0)
        fin_force(ftab, j, -h, nu_r, float(rho), pm, 1)
        cols[:, j] = (pm[0] - pm[1]) / (2.0 * h)
    return cols


def check_wrench(values) -> str | None:
    """Problem text for a wanted body wrench, or None when it is acceptable.

    values: [X, Y, Z, K, M, N] [N, N m] (any frame). Acceptable: six finite numbers, each within
    +-MAX_WRENCH. The one input check: :func:`allocate` makes it on every call (a few
    microseconds beside the allocation), so the allocator node, ``marine-sim allocate`` and
    the simulator node's cmd_wrench (``Runner.submit_wrench``, which also counts the refusal
    per input) refuse the same messages.
    """
    try:
        tau = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return f"wrench must be 6 numbers [X,Y,Z,K,M,N], got {values!r}"
    if tau.shape != (6,):
        return f"wrench must be 6 numbers [X,Y,Z,K,M,N], got {tau.size}"
    if not np.all(np.isfinite(tau)):
        return f"non-finite value in {tau.tolist()}"
    if np.max(np.abs(tau)) > MAX_WRENCH:
        return f"component beyond +-{MAX_WRENCH:g} N / N m in {tau.tolist()}"
    return None


def parse_priority(priority, mask, use_fins: bool, has_fins: bool) -> list:
    """Priority levels (list of bool (6,) row masks, within ``mask``) for :func:`allocate`.

    priority: "auto" (surge first when fins take part, else one level), "" / None (one level:
    the direction of the whole wanted wrench is kept), or SNAME letters allocated first, e.g.
    "X" or "XZ"; the remaining requested DOF form the second level.
    """
    if priority == "auto":
        priority = "X" if (use_fins and has_fins) else ""
    if not priority:
        return [mask.copy()]
    if not isinstance(priority, str) or any(c not in DOF_LETTERS for c in priority.upper()):
        raise ValueError(f"priority {priority!r}: use 'auto', '' or letters of {DOF_LETTERS}")
    first = np.array([c in priority.upper() for c in DOF_LETTERS]) & mask
    levels = [first, mask & ~first]
    return [lv for lv in levels if lv.any()] or [mask.copy()]


def _variables(act: ActuatorSet, mode: str, nu_r: np.ndarray, rho: float, use_fins: bool):
    """The allocation's variables (thrusts [N], then the fins with authority [rad]) at relative
    velocity nu_r: (advance speeds va (m,), their wrench columns (6, m + f), indices of the fins
    taking part, fin deflection limits (f,), lower and upper bounds (m + f,), weights)."""
    m, k = act.n_thrusters, act.n_fins
    va = np.array([inv.advance_speed(act, i, nu_r) for i in range(m)])
    flo = np.zeros(m)
    fhi = np.zeros(m)
    for i in range(m):
        flo[i], fhi[i] = inv.force_range(act, i, mode, va[i], rho)
    b = act.configuration_matrix
    fcols = fin_columns(act, nu_r, rho) if (use_fins and k) else np.zeros((6, 0))
    fin_idx = [j for j in range(fcols.shape[1]) if np.linalg.norm(fcols[:3, j]) > 1e-9]
    a_full = np.hstack([b, fcols[:, fin_idx]])
    dlim = np.array([min(act.fins[j].max_deflection, act.fins[j].stall_angle)
                     for j in fin_idx])
    lo = np.concatenate([flo, -dlim])
    hi = np.concatenate([fhi, dlim])
    weights = np.concatenate([[t.allocation_weight for t in act.thrusters],
                              np.ones(len(fin_idx))])
    return va, a_full, fin_idx, dlim, lo, hi, weights


def _correct(act: ActuatorSet, fin_idx, nu_r, rho, mask, a_s, z, zlo, zhi, scale):
    """Correction passes against the nonlinear forward chain (fins, reaction torque): keep the
    linear model's achieved wrench where the bounds leave room to do so exactly. Returns the
    variables u = z scale (m + f,)."""
    m, k = act.n_thrusters, act.n_fins

    def forward(uu):
        delta = np.zeros(k)
        delta[fin_idx] = uu[m:]
        return actuator_wrench(act, uu[:m], delta, nu_r, rho)

    u = z * scale
    target = a_s @ z
    lin = target
    for _ in range(4):
        err = target - forward(u)[mask]
        if np.linalg.norm(err) <= 1e-9 * (1.0 + np.linalg.norm(target)):
            break
        z2 = exact_solve(a_s, lin + err, zlo, zhi)
        if z2 is None:
            break
        z, lin = z2, a_s @ z2
        u = z * scale
    return u


def _commands(act: ActuatorSet, mode: str, thrust, fin_angle, va, nu_r, rho):
    """Per thruster the force on the hull (a zero demand exactly 0,
    :func:`~marine_sim.actuators.inverse.is_idle`), the steady speed n [rev/s], the command in
    ``mode`` and the voltage for ``thrust``, and the wrench the forward steady state of those
    commands achieves."""
    m, k = act.n_thrusters, act.n_fins
    force = np.zeros(m)
    n = np.zeros(m)
    command = np.zeros(m)
    volt = np.full(m, math.nan)
    for i in range(m):
        tc = inv.command_for_force(act, i, thrust[i], mode, va[i], rho)
        force[i], n[i], command[i], volt[i] = tc.force, tc.n, tc.command, tc.voltage
    achieved = np.zeros(6)
    dot = np.zeros(m + k)
    state = np.concatenate([n, fin_angle])
    cmd = np.concatenate([command, fin_angle])
    modes = np.full(m, mode_code(mode), dtype=np.int64)
    kernel.actuator_derivative(act.thr_table, act.fin_table, modes, state, cmd, nu_r, float(rho),
                          achieved, dot)
    return force, n, command, volt, achieved


def _checked_inputs(act, wrench6, speed, dof_mask, mode, nu_r) -> tuple:
    """(tau (6,), DOF mask (6,) bool, nu_r (6,)) of :func:`allocate`'s arguments; ValueError
    on a bad mode, wrench or mask."""
    mode_code(mode)         # ValueError on an unknown mode
    if act.n_thrusters:
        act.mode_code(mode)  # every thruster must support it
    problem = check_wrench(wrench6)
    if problem:
        raise ValueError(problem)
    if nu_r is None:
        nu_r = np.array([float(speed), 0, 0, 0, 0, 0])
    return (np.asarray(wrench6, dtype=float).reshape(6), parse_dof_mask(dof_mask),
            np.asarray(nu_r, dtype=float).reshape(6))


def _saturation(u, lo, hi, span, active, fin_idx, dlim, m: int, k: int) -> np.ndarray:
    """(m + k,) bool: thrusters at a force limit, fins at their deflection limit."""
    tol = 1e-9 * np.maximum(1.0, span)
    sat = np.zeros(m + k, dtype=bool)
    sat[:m] = active[:m] & ((np.abs(u[:m] - hi[:m]) <= tol[:m]) |
                            (np.abs(u[:m] - lo[:m]) <= tol[:m]))
    for c, j in enumerate(fin_idx):
        sat[m + j] = abs(abs(u[m + c]) - dlim[c]) <= 1e-9
    return sat


def allocate(actuators: ActuatorSet, wrench6, speed: float = 0.0, dof_mask=None,
             mode: str = "thrust", *, nu_r=None, rho: float = WATER_DENSITY,
             use_fins: bool = True, priority: str = "auto") -> Allocation:
    """Allocate a wanted body wrench to the thrusters (and fins).

    actuators: the vehicle's :class:`ActuatorSet` (``load_vehicle(...).actuators``);
    wrench6: wanted [X, Y, Z, K, M, N] (body FRD; N, N m); speed: surge speed relative to the
    water [m/s] (sets the propellers' advance speed and the fins' authority) unless ``nu_r``
    (6,) gives the full relative velocity; dof_mask: which DOF to meet (None = all six; six
    booleans; or letters like "XZMN"); the others are left free; mode: command returned per
    thruster: "thrust" [N] | "rpm" [rev/min] | "voltage" [V] | "pwm" [us] | "normalized" [1]
    (:mod:`marine_sim.actuators.modes`); rho [kg/m^3];
    use_fins: let fins take part (only where the flow gives them authority); priority: which
    DOF are served first when the actuators cannot meet the whole wrench -- "auto" (default:
    "X", surge first, when fins take part; else none), "" (none) or SNAME letters.

    Returns an :class:`Allocation`. Inside the limits, B thrust (+ fins) = wrench on the
    requested DOF (to rounding). Under saturation, with no priority (fully actuated vehicles
    such as BlueROV2 Heavy and URIS by default) the achieved wrench is scale * (the reachable
    part of) the wanted one: its direction is kept. With a priority (fin-steered vehicles such
    as REMUS by default: surge first) the priority DOF get the largest fraction of their wanted
    values the actuators allow, then the other DOF get what the remaining actuators can give
    without taking any of it back (direction kept among them), so a yaw moment beyond the fins'
    authority at low speed no longer scales the surge thrust down to nothing; ``scale`` is then
    the smallest level's fraction. The rest is in ``unachieved``. Raises ValueError on a bad
    mode, mask, priority or wrench (:func:`check_wrench`).
    """
    act = actuators
    tau, mask, nu_r = _checked_inputs(act, wrench6, speed, dof_mask, mode, nu_r)
    m, k = act.n_thrusters, act.n_fins
    va, a_full, fin_idx, dlim, lo, hi, weights = _variables(act, mode, nu_r, rho, use_fins)
    span = np.maximum(np.abs(lo), np.abs(hi))
    active = span > 0
    scale = np.where(active, span / np.sqrt(weights), 0.0)
    a_s = a_full[mask] * scale  # normalised variables z = u / scale
    with np.errstate(divide="ignore", invalid="ignore"):
        zlo = np.where(active, lo / np.where(active, scale, 1.0), 0.0)
        zhi = np.where(active, hi / np.where(active, scale, 1.0), 0.0)
    levels = [lv[mask] for lv in parse_priority(priority, mask, use_fins, bool(fin_idx))]
    z, lam = prioritised_solve(a_s, tau[mask], levels, zlo, zhi)
    u = _correct(act, fin_idx, nu_r, rho, mask, a_s, z, zlo, zhi, scale)
    fin_angle = np.zeros(k)
    fin_angle[fin_idx] = u[m:]
    thrust, n, command, volt, achieved = _commands(act, mode, u[:m], fin_angle, va, nu_r, rho)
    unach = np.where(mask, tau - achieved, 0.0)
    sat = _saturation(u, lo, hi, span, active, fin_idx, dlim, m, k)
    return Allocation(thrust=thrust, n=n, command=command, voltage=volt, fin_angle=fin_angle,
                      achieved=achieved, unachieved=unach, saturated=sat, scale=float(lam),
                      wanted=tau, dof_mask=mask, mode=mode)
