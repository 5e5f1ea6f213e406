"""Actuator kernels (numba nopython subset): thrusters (motor + ESC + propeller) and fins.

Called by the core inside every RK4 stage (:func:`actuator_derivative`) and for the state
snapshot (:func:`thruster_outputs`). The steady-state / inverse kernels
(:mod:`marine_sim.actuators.steady_kernel`) call the scalar helpers below, so the forward and
the backward direction share one implementation and cannot disagree.

Thruster model, per thruster i (Indiveri 2004 pp. 33-34; Unit 02 "Propulsion"):

* advance speed  Va = (1 - w) (v_r + omega x r_i) . d_i   [m/s], w the wake fraction,
  v_r the body velocity relative to the water, d_i the unit thrust direction (FRD);
* propeller      T = rho D^4 K_T(J0) n|n|,  Q = rho D^5 K_Q(J0) n|n|,  J0 = Va / (n D),
  K_T = a + b J0 and K_Q = a_q + b_q J0 with one (a, b) pair for n >= 0 and one for n < 0
  (forward/reverse asymmetry).  Multiplying out, with no division by n:
      T = rho (D^4 a) n|n| + rho (D^3 b) |n| Va          (the bilinear form of Indiveri 2004 p. 34:
                                                           T_n|n| = rho D^4 a, T_|n|Va = -rho D^3 b)
  and the same for Q.  All four (n, Va) quadrants use these expressions.
* force on the hull  (1 - t) eta T along d_i (t the thrust deduction; eta the per-direction
  thrust efficiency, eta+ for T >= 0 and eta- for T < 0: the propeller-hull interaction that
  loses part of the thrust in one direction, Indiveri 2004 pp. 75-77, ROMEO's upward eta = 0.57);
  moment r_i x force; the propeller reaction torque  -react Q d_i  (react = spin *
  reaction_torque_scale). The propeller still makes T and Q: a thrust command of F on the
  hull needs the speed of F / ((1 - t) eta).
* motor (state n [rev/s]):
    dc:     J 2pi dn/dt = K i - b 2pi n - Q(n, Va),  i = sat_imax((V - K 2pi n) / R)
            (quasi-static armature, no inductance); at +-n_max a governor stops further
            acceleration (an overshoot decays back with T_n).
    lag:    dn/dt = (n_target - n) / T_n,  n_target = kv V (voltage) or the rpm command.
    static: n = kv V instantly (thrust = C_t V|V|, Indiveri 2004 ROMEO); the state follows with
            T_n for reporting only.
  rpm mode with a dc motor is a speed loop modelled as the first-order lag T_n.
  thrust mode is ideal: the commanded force (clamped to what +-n_max gives at this Va) acts at
  once; the state n follows the speed that produces it (time constant T_n) for reporting.
* voltage chain:  V -> clamp +-V_max -> dead zone (|V| <= dz gives 0, else V - dz sign V).
* ESC (pwm mode): pwm <= 0 (no pulse) stops; else pwm clamped to [pwm_min, pwm_max]; u = 0
  inside neutral +- deadband, else (pwm - neutral -+ deadband) / (half range - deadband) in
  [-1, 1]; normalized mode gives u directly (clamped to [-1, 1]); output u V_supply [V] (into
  the voltage chain) or u n_max (speed command).

Fins: :mod:`marine_sim.actuators.fin_kernel`. Steady state and inverse helpers:
:mod:`marine_sim.actuators.steady_kernel`.

Table layouts: the columns T_* of thr_table and F_* of fin_table are computed from the
declared fields of :mod:`marine_sim.actuators.layout`, where the tables are computed from each
actuator's typed parts and the integer codes stored in them (MOTOR_*, ESC_*, LIFT_*) are
declared; the command-mode codes MODE_* are the mode table's
(:mod:`marine_sim.actuators.modes`).
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.actuators.esc import unit_of_pulse
from marine_sim.actuators.layout import (ESC_SPEED, ESC_VOLTAGE, MOTOR_DC,  # noqa: F401
                                         MOTOR_LAG, MOTOR_STATIC, THRUSTER_LAYOUT)
from marine_sim.actuators.modes import (MODE_NORMALIZED, MODE_PWM, MODE_RPM,  # noqa: F401
                                        MODE_THRUST, MODE_VOLTAGE)
from marine_sim.jit import jit

# ----------------------------------------------------------------------------- tables
# Column offsets, computed from the declared layouts (numba reads them as constants).
_T = THRUSTER_LAYOUT.offset
T_DIR, T_POS, T_REACT = _T("direction"), _T("position"), _T("reaction")
T_CT_F, T_CTV_F, T_CT_R, T_CTV_R = _T("ct_f"), _T("ctv_f"), _T("ct_r"), _T("ctv_r")
T_CQ_F, T_CQV_F, T_CQ_R, T_CQV_R = _T("cq_f"), _T("cqv_f"), _T("cq_r"), _T("cqv_r")
T_WAKE, T_DEDUCT, T_MOTOR = _T("wake"), _T("deduction"), _T("motor")
T_HULL_F, T_HULL_R = _T("hull_f"), _T("hull_r")
T_INV_HULL_F, T_INV_HULL_R = _T("inv_hull_f"), _T("inv_hull_r")
T_VA_GROUND = _T("va_over_ground")
T_R, T_K, T_J, T_B = _T("resistance"), _T("motor_constant"), _T("inertia"), _T("friction")
T_TC, T_KV_F, T_KV_R = _T("time_constant"), _T("kv_f"), _T("kv_r")
T_VMAX, T_IMAX, T_NMAX_F, T_NMAX_R = _T("vmax"), _T("imax"), _T("nmax_f"), _T("nmax_r")
T_DEADZONE = _T("dead_zone")
T_PWM_MIN, T_PWM_MAX, T_PWM_NEUTRAL = _T("pwm_min"), _T("pwm_max"), _T("pwm_neutral")
T_PWM_DEADBAND, T_ESC_OUT, T_ESC_SUPPLY = _T("pwm_deadband"), _T("esc_output"), _T("esc_supply")
T_INV_R, T_INV_2PIJ, T_INV_TC = _T("inv_r"), _T("inv_2pij"), _T("inv_tc")
NT = THRUSTER_LAYOUT.size

# the fin table's columns live with the fin kernels (the only ones that read them)
from marine_sim.actuators.fin_kernel import (F_AREA, F_AXIS, F_CD0, F_CHORD,  # noqa: E402,F401
                                             F_CLA, F_DMAX, F_KIND, F_LIFT_ANGLE, F_NORMAL,
                                             F_POS, F_RATE, F_STALL, F_TSERVO, LIFT_DEFLECTION,
                                             LIFT_EFFECTIVE, NF, fin_force, fin_rate)

TWO_PI = 2.0 * math.pi


# ----------------------------------------------------------------------------- propeller
@jit(inline=True)
def four_quadrant(tab, i, n, va, rho, c_f, cv_f, c_r, cv_r):
    """The propeller law of the module docstring for one coefficient: rho (C n|n| + C_V |n| Va)
    with (C, C_V) from columns (c_f, cv_f) of thruster i for n >= 0 and (c_r, cv_r) for n < 0;
    n [rev/s], va [m/s], rho [kg/m^3]. K_T gives thrust [N], K_Q shaft torque [N m]."""
    an = abs(n)
    if n >= 0.0:
        return rho * (tab[i, c_f] * n * an + tab[i, cv_f] * an * va)
    return rho * (tab[i, c_r] * n * an + tab[i, cv_r] * an * va)


@jit
def propeller_thrust(tab, i, n, va, rho):
    """Propeller thrust T [N] at speed n [rev/s] and advance speed va [m/s] (before the thrust
    deduction): rho D^4 K_T(J0) n|n| written as rho (CT n|n| + CTV |n| Va); any quadrant."""
    return four_quadrant(tab, i, n, va, rho, T_CT_F, T_CTV_F, T_CT_R, T_CTV_R)


@jit
def propeller_torque(tab, i, n, va, rho):
    """Propeller shaft torque Q [N m] = rho D^5 K_Q(J0) n|n| (signed like n|n| where K_Q > 0)."""
    return four_quadrant(tab, i, n, va, rho, T_CQ_F, T_CQV_F, T_CQ_R, T_CQV_R)


@jit
def speed_for_thrust(tab, i, thrust, va, rho):
    """Inverse propeller: the n [rev/s] with sign(n) = sign(thrust) giving propeller thrust
    ``thrust`` [N] at advance speed va. Solves the quadratic of :func:`propeller_thrust`; the
    root is unique on that branch. Returns 0 for thrust 0 (or the zero-thrust windmill speed
    when approached from thrust > 0 is wanted: call with a tiny positive thrust)."""
    if thrust > 0.0:
        a = tab[i, T_CT_F]
        b = tab[i, T_CTV_F] * va
        c = thrust / rho
        if a <= 0.0:
            if b > 0.0:
                return c / b
            return 0.0
        # a n^2 + b n - c = 0, n > 0 (numerically stable form)
        disc = math.sqrt(b * b + 4.0 * a * c)
        if b >= 0.0:
            return 2.0 * c / (b + disc)
        return (-b + disc) / (2.0 * a)
    if thrust < 0.0:
        a = tab[i, T_CT_R]
        b = tab[i, T_CTV_R] * va
        c = -thrust / rho
        # thrust = rho(-a m^2 + b m) with m = |n|:  a m^2 - b m - c = 0, m > 0
        if a <= 0.0:
            if b < 0.0:
                return c / b
            return 0.0
        disc = math.sqrt(b * b + 4.0 * a * c)
        if b <= 0.0:
            return -2.0 * c / (-b + disc)
        return -(b + disc) / (2.0 * a)
    return 0.0


@jit(inline=True)
def hull_force(tab, i, thrust):
    """Force on the hull [N] along d from propeller thrust T [N]: (1 - t) eta+ T for T >= 0,
    (1 - t) eta- T for T < 0 (same sign as T)."""
    if thrust >= 0.0:
        return tab[i, T_HULL_F] * thrust
    return tab[i, T_HULL_R] * thrust


@jit(inline=True)
def thrust_for_hull_force(tab, i, force):
    """Inverse of :func:`hull_force`: the propeller thrust T [N] that puts ``force`` on the
    hull."""
    if force >= 0.0:
        return tab[i, T_INV_HULL_F] * force
    return tab[i, T_INV_HULL_R] * force


# ----------------------------------------------------------------------------- motor / ESC
@jit
def apply_dead_zone(v, dz):
    """Dead zone [V]: 0 for |v| <= dz, else v - dz sign(v) (continuous, invertible)."""
    if v > dz:
        return v - dz
    if v < -dz:
        return v + dz
    return 0.0


@jit(inline=True)
def esc_unit(tab, i, pwm):
    """ESC map: PWM [us] -> normalised output u in [-1, 1] (neutral +- deadband gives 0; the
    law of :func:`marine_sim.actuators.esc.unit_of_pulse`; pwm <= 0, no pulse, gives 0)."""
    return unit_of_pulse(pwm, tab[i, T_PWM_MIN], tab[i, T_PWM_NEUTRAL], tab[i, T_PWM_MAX],
                         tab[i, T_PWM_DEADBAND])


@jit
def clamp_speed(tab, i, n):
    """n limited to [-n_max_reverse, n_max_forward] [rev/s]."""
    if n > tab[i, T_NMAX_F]:
        return tab[i, T_NMAX_F]
    if n < -tab[i, T_NMAX_R]:
        return -tab[i, T_NMAX_R]
    return n


@jit
def speed_per_volt(tab, i, v):
    if v >= 0.0:
        return tab[i, T_KV_F]
    return tab[i, T_KV_R]


@jit
def dc_motor_current(tab, i, v, n):
    """Armature current [A] = sat_imax((V - K omega) / R), omega = 2 pi n."""
    cur = (v - tab[i, T_K] * TWO_PI * n) * tab[i, T_INV_R]
    imax = tab[i, T_IMAX]
    if cur > imax:
        return imax
    if cur < -imax:
        return -imax
    return cur


@jit
def dc_motor_acceleration(tab, i, v, n, va, rho):
    """dn/dt [rev/s^2] of the dc motor at terminal voltage v (after limits and dead zone)."""
    cur = dc_motor_current(tab, i, v, n)
    torque = tab[i, T_K] * cur - tab[i, T_B] * TWO_PI * n - propeller_torque(tab, i, n, va, rho)
    ndot = torque * tab[i, T_INV_2PIJ]
    # speed governor: at or beyond a limit the drive cannot push further, and a fixed-step
    # overshoot returns to the limit with the time constant T_n
    if n >= tab[i, T_NMAX_F]:
        return min(ndot, (tab[i, T_NMAX_F] - n) * tab[i, T_INV_TC])
    if n <= -tab[i, T_NMAX_R]:
        return max(ndot, (-tab[i, T_NMAX_R] - n) * tab[i, T_INV_TC])
    return ndot


@jit
def thrust_limits(tab, i, va, rho):
    """(lowest, highest) force on the hull [N] reachable with n in [-n_max_r, n_max_f] at va
    (evaluated at the two speed limits; the end points of the monotone branches)."""
    lo = hull_force(tab, i, propeller_thrust(tab, i, -tab[i, T_NMAX_R], va, rho))
    hi = hull_force(tab, i, propeller_thrust(tab, i, tab[i, T_NMAX_F], va, rho))
    if lo > 0.0:
        lo = 0.0
    if hi < 0.0:
        hi = 0.0
    return lo, hi


@jit(inline=True)
def decode_command(tab, i, mode, cmd):
    """A non-thrust command -> (is_voltage, voltage, speed): the motor terminal voltage [V]
    after the +-V_max clamp and the dead zone when is_voltage, else the target propeller speed
    [rev/s] before the speed clamp. rpm: n = cmd / 60; voltage: cmd; pwm: the ESC map;
    normalized: the ESC output u = cmd clamped to [-1, 1]; an ESC with speed output gives
    u n_max, else u V_supply. The one decoder of the forward step and the steady state /
    inverse chain. It and the ESC map it calls are inlined: a compiled call that takes the
    table from inside an inlined kernel cost 0.4 us more per BlueROV2 Heavy RK4 step
    (measured: actuators 1.0 us -> 0.65 us per step, as before the decoder was shared)."""
    is_voltage = False
    v = 0.0
    nt = 0.0
    if mode == MODE_RPM:
        nt = cmd / 60.0
    elif mode == MODE_VOLTAGE:
        v = cmd
        is_voltage = True
    elif mode == MODE_PWM or mode == MODE_NORMALIZED:
        if mode == MODE_PWM:
            u = esc_unit(tab, i, cmd)
        else:
            u = min(max(cmd, -1.0), 1.0)
        if int(tab[i, T_ESC_OUT]) == ESC_SPEED:
            if u >= 0.0:
                nt = u * tab[i, T_NMAX_F]
            else:
                nt = u * tab[i, T_NMAX_R]
        else:
            v = u * tab[i, T_ESC_SUPPLY]
            is_voltage = True
    if is_voltage:
        vmax = tab[i, T_VMAX]
        v = apply_dead_zone(min(max(v, -vmax), vmax), tab[i, T_DEADZONE])
    return is_voltage, v, nt


@jit(inline=True)
def thruster_point(tab, i, n, mode, cmd, va, rho):
    """One thruster: (force on the hull along d [N], shaft torque Q [N m], dn/dt [rev/s^2])
    for state n [rev/s], command ``cmd`` in the unit of ``mode`` and advance speed va."""
    model = int(tab[i, T_MOTOR])
    if mode == MODE_THRUST:
        lo, hi = thrust_limits(tab, i, va, rho)
        f = min(max(cmd, lo), hi)
        nt = speed_for_thrust(tab, i, thrust_for_hull_force(tab, i, f), va, rho)
        return f, propeller_torque(tab, i, nt, va, rho), (nt - n) * tab[i, T_INV_TC]
    use_voltage, v, nt = decode_command(tab, i, mode, cmd)
    if use_voltage:
        if model == MOTOR_DC:
            ndot = dc_motor_acceleration(tab, i, v, n, va, rho)
            return (hull_force(tab, i, propeller_thrust(tab, i, n, va, rho)),
                    propeller_torque(tab, i, n, va, rho), ndot)
        nt = speed_per_volt(tab, i, v) * v
    nt = clamp_speed(tab, i, nt)
    ne = n
    if model == MOTOR_STATIC:
        ne = nt
    return (hull_force(tab, i, propeller_thrust(tab, i, ne, va, rho)),
            propeller_torque(tab, i, ne, va, rho), (nt - n) * tab[i, T_INV_TC])


@jit(inline=True)
def advance_speed(tab, i, nu_r):
    """Va [m/s] = (1 - w) (v_r + omega x r) . d at thruster i."""
    rx = tab[i, T_POS]
    ry = tab[i, T_POS + 1]
    rz = tab[i, T_POS + 2]
    vx = nu_r[0] + nu_r[4] * rz - nu_r[5] * ry
    vy = nu_r[1] + nu_r[5] * rx - nu_r[3] * rz
    vz = nu_r[2] + nu_r[3] * ry - nu_r[4] * rx
    return (1.0 - tab[i, T_WAKE]) * (vx * tab[i, T_DIR] + vy * tab[i, T_DIR + 1]
                                     + vz * tab[i, T_DIR + 2])


@jit(inline=True)
def thruster_advance_speed(tab, i, nu_r, nu_g):
    """Va [m/s] at thruster i: :func:`advance_speed` from the velocity through the water nu_r,
    or, for a thruster with ``advance_speed: over_ground`` (PVS REMUS, PVS quirk 7 of
    docs/sources.md), (1 - w) |(u, v, w)| of the velocity over ground nu_g."""
    if tab[i, T_VA_GROUND] != 0.0:
        return (1.0 - tab[i, T_WAKE]) * math.sqrt(nu_g[0] * nu_g[0] + nu_g[1] * nu_g[1]
                                                  + nu_g[2] * nu_g[2])
    return advance_speed(tab, i, nu_r)


# ----------------------------------------------------------------------------- contract API
@jit
def actuator_derivative(thr_table, fin_table, modes, act_state, command, nu_r, rho,
                        tau_out, act_dot_out):
    """Adds the actuators' body wrench [X,Y,Z,K,M,N] (FRD, N and N m) into tau_out (6,) and
    writes d(act_state)/dt into act_dot_out (m+k,). thr_table (m, NT) and fin_table (k, NF) are
    float64 parameter tables (layout: T_* / F_* above), modes (m,) int64 MODE_* codes,
    act_state (m+k,) = [n_i rev/s..., delta_j rad...], command (m+k,) in each thruster's mode
    units (N | rev/min | V | us | 1) then fin angles in rad, nu_r (6,) body velocity relative to the
    water (FRD), rho [kg/m^3]. The convenient form of :func:`actuator_rates`."""
    rows = np.zeros((2, 6))
    for j in range(6):
        rows[0, j] = nu_r[j]
    # no current known here: the velocity over ground is taken as nu_r
    actuator_rates(thr_table, fin_table, modes, act_state, 0, command, 0, rows, 0, 0, 1, rho,
                   act_dot_out)
    for j in range(6):
        tau_out[j] += rows[1, j]


@jit(inline=True)
def actuator_rates(thr_table, fin_table, modes, x, x0, u, u0, work, nur, nug, dst, rho,
                   xdot):
    """The actuators inside the vehicle's RK4 stage, in the core's hot-path convention
    (offsets, not sub-arrays; see :mod:`marine_sim.core.dynamics`): actuator states
    x[x0:x0+m+k], commands u[u0:u0+m+k], nu_r = work[nur], nu over ground = work[nug]; adds the
    body wrench into work[dst] and writes the state derivatives into xdot[x0:x0+m+k].
    Allocation-free."""
    m = thr_table.shape[0]
    nu_r = work[nur]
    nu_g = work[nug]
    for i in range(m):
        va = thruster_advance_speed(thr_table, i, nu_r, nu_g)
        f, q, ndot = thruster_point(thr_table, i, x[x0 + i], modes[i], u[u0 + i], va, rho)
        xdot[x0 + i] = ndot
        dx = thr_table[i, T_DIR]
        dy = thr_table[i, T_DIR + 1]
        dz = thr_table[i, T_DIR + 2]
        rx = thr_table[i, T_POS]
        ry = thr_table[i, T_POS + 1]
        rz = thr_table[i, T_POS + 2]
        rq = -thr_table[i, T_REACT] * q
        work[dst, 0] += f * dx
        work[dst, 1] += f * dy
        work[dst, 2] += f * dz
        work[dst, 3] += f * (ry * dz - rz * dy) + rq * dx
        work[dst, 4] += f * (rz * dx - rx * dz) + rq * dy
        work[dst, 5] += f * (rx * dy - ry * dx) + rq * dz
    for j in range(fin_table.shape[0]):
        delta = x[x0 + m + j]
        xdot[x0 + m + j] = fin_rate(fin_table, j, delta, u[u0 + m + j])
        fin_force(fin_table, j, delta, nu_r, rho, work, dst)


@jit
def thruster_outputs(thr_table, modes, act_state, command, nu_r, rho, thrust_out, torque_out):
    """Per thruster: the force on the hull along its direction, (1 - t) eta T [N], into thrust_out
    (m,) and the propeller shaft torque Q [N m] into torque_out (m,), at this state/command
    (nu_r through the water, also taken as the velocity over ground: see
    :func:`thruster_outputs_over_ground`)."""
    thruster_outputs_over_ground(thr_table, modes, act_state, command, nu_r, nu_r, rho,
                                 thrust_out, torque_out)


@jit
def thruster_outputs_over_ground(thr_table, modes, act_state, command, nu_r, nu_g, rho,
                                 thrust_out, torque_out):
    """:func:`thruster_outputs` with the velocity over ground nu_g (6,) given apart from nu_r,
    for thrusters whose advance speed is over ground (``advance_speed: over_ground``)."""
    for i in range(thr_table.shape[0]):
        va = thruster_advance_speed(thr_table, i, nu_r, nu_g)
        f, q, ndot = thruster_point(thr_table, i, act_state[i], modes[i], command[i], va, rho)
        thrust_out[i] = f
        torque_out[i] = q
