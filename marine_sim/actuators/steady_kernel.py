"""Steady-state and inverse thruster kernels (numba nopython subset).

Scalar helpers shared by the forward steady state and the inverse chain
(:mod:`marine_sim.actuators.inverse`): the speed a command settles to, and the command, voltage
and current that hold a speed. They reuse the forward chain's pieces
(:mod:`marine_sim.actuators.kernel`: command decoding, limits, propeller), so the forward and the
backward direction share one implementation and cannot disagree.
"""
from __future__ import annotations

import math

from marine_sim.actuators.kernel import (T_B, T_CQ_F, T_CQ_R, T_CQV_F, T_CQV_R, T_DEADZONE,
                                         T_ESC_OUT, T_ESC_SUPPLY, T_IMAX, T_K, T_KV_F, T_KV_R,
                                         T_MOTOR, T_NMAX_F, T_NMAX_R, T_PWM_DEADBAND, T_PWM_MAX,
                                         T_PWM_MIN, T_PWM_NEUTRAL, T_R, TWO_PI, clamp_speed,
                                         decode_command, propeller_torque, speed_for_thrust,
                                         speed_per_volt, thrust_for_hull_force, thrust_limits)
from marine_sim.actuators.esc import pulse_of_unit
from marine_sim.actuators.layout import ESC_SPEED, MOTOR_DC
from marine_sim.actuators.modes import (MODE_NORMALIZED, MODE_PWM, MODE_RPM, MODE_THRUST,
                                        MODE_VOLTAGE)
from marine_sim.jit import jit


@jit
def _positive_root(a, b, c):
    """The root x >= 0 of a x^2 + b x - c = 0 for c >= 0 (a >= 0; stable forms)."""
    if c <= 0.0:
        return 0.0
    if a <= 0.0:
        if b > 0.0:
            return c / b
        return math.inf
    disc = math.sqrt(b * b + 4.0 * a * c)
    if b >= 0.0:
        return 2.0 * c / (b + disc)
    return (-b + disc) / (2.0 * a)


@jit
def steady_speed_dc(tab, i, v, va, rho):
    """Steady dc-motor speed n [rev/s] at terminal voltage v [V] (after dead zone) and advance
    speed va: K i = b omega + Q(n, Va) with i = (v - K omega)/R, i.e. for n >= 0
        rho CQ n^2 + (rho CQV Va + 2 pi (b + K^2/R)) n - K v / R = 0
    (mirrored with the reverse coefficients for v < 0); when |i| would exceed i_max the current
    limit sets K i_max = b omega + Q instead. Held at the speed limits like the kernel."""
    kk = tab[i, T_K]
    r = tab[i, T_R]
    bb = tab[i, T_B]
    sgn = 1.0
    cq = tab[i, T_CQ_F]
    cqv = tab[i, T_CQV_F] * va
    if v < 0.0:
        sgn = -1.0
        cq = tab[i, T_CQ_R]
        cqv = -tab[i, T_CQV_R] * va
    av = abs(v)
    m = _positive_root(rho * cq, rho * cqv + TWO_PI * (bb + kk * kk / r), kk * av / r)
    cur = (av - kk * TWO_PI * m) / r
    imax = tab[i, T_IMAX]
    if cur > imax:
        m = _positive_root(rho * cq, rho * cqv + TWO_PI * bb, kk * imax)
    n = sgn * m
    return clamp_speed(tab, i, n)


@jit
def steady_speed(tab, i, mode, cmd, va, rho):
    """Steady propeller speed n [rev/s] that command ``cmd`` (unit of ``mode``) settles to."""
    model = int(tab[i, T_MOTOR])
    if mode == MODE_THRUST:
        lo, hi = thrust_limits(tab, i, va, rho)
        f = min(max(cmd, lo), hi)
        return speed_for_thrust(tab, i, thrust_for_hull_force(tab, i, f), va, rho)
    use_voltage, val, nt = decode_command(tab, i, mode, cmd)
    if not use_voltage:
        return clamp_speed(tab, i, nt)
    if model == MOTOR_DC:
        return steady_speed_dc(tab, i, val, va, rho)
    return clamp_speed(tab, i, speed_per_volt(tab, i, val) * val)


@jit
def motor_voltage_for_speed(tab, i, n, va, rho):
    """Terminal voltage [V] (before the dead zone) that holds speed n steady at va:
    dc: V = R (b omega + Q(n, Va))/K + K omega; lag/static: V = n / kv."""
    if int(tab[i, T_MOTOR]) == MOTOR_DC:
        omega = TWO_PI * n
        cur = (tab[i, T_B] * omega + propeller_torque(tab, i, n, va, rho)) / tab[i, T_K]
        return tab[i, T_R] * cur + tab[i, T_K] * omega
    kv = tab[i, T_KV_F] if n >= 0.0 else tab[i, T_KV_R]
    if kv <= 0.0:
        return math.nan
    return n / kv


@jit
def motor_current_for_speed(tab, i, n, va, rho):
    """Steady armature current [A] at speed n (dc motor; 0 for the other models)."""
    if int(tab[i, T_MOTOR]) != MOTOR_DC:
        return 0.0
    return (tab[i, T_B] * TWO_PI * n + propeller_torque(tab, i, n, va, rho)) / tab[i, T_K]


@jit
def undo_dead_zone(v, dz):
    """Inverse of :func:`apply_dead_zone` (0 stays 0)."""
    if v > 0.0:
        return v + dz
    if v < 0.0:
        return v - dz
    return 0.0


@jit
def pwm_for_unit(tab, i, u):
    """Inverse ESC map: normalised output u in [-1, 1] -> PWM [us]
    (:func:`marine_sim.actuators.esc.pulse_of_unit`)."""
    return pulse_of_unit(u, tab[i, T_PWM_MIN], tab[i, T_PWM_NEUTRAL], tab[i, T_PWM_MAX],
                         tab[i, T_PWM_DEADBAND])


@jit
def command_for_speed(tab, i, mode, n, va, rho):
    """The command (unit of ``mode``: rpm | voltage | pwm | normalized) whose steady state is
    speed n."""
    if mode == MODE_RPM:
        return 60.0 * n
    if mode != MODE_VOLTAGE and mode != MODE_PWM and mode != MODE_NORMALIZED:
        return math.nan
    if mode != MODE_VOLTAGE and int(tab[i, T_ESC_OUT]) == ESC_SPEED:
        if n >= 0.0:
            u = n / tab[i, T_NMAX_F]
        else:
            u = n / tab[i, T_NMAX_R]
    else:
        v = undo_dead_zone(motor_voltage_for_speed(tab, i, n, va, rho), tab[i, T_DEADZONE])
        if mode == MODE_VOLTAGE:
            return v
        u = v / tab[i, T_ESC_SUPPLY]
    if mode == MODE_PWM:
        return pwm_for_unit(tab, i, u)
    return u
