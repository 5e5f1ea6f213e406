"""Inverse chain, per thruster: wanted force -> propeller speed n (at the current Va) ->
command (rpm | voltage | pwm | normalized: :mod:`marine_sim.actuators.modes`), and the forward
steady state it inverts.

The arithmetic is the kernels' own scalar helpers (:mod:`marine_sim.actuators.kernel`), so
``steady_output(command_for_thrust(F))`` gives back F exactly (to rounding) whenever F and the
command are inside the thruster's limits:

* force -> n: the propeller quadratic (1 - t) eta rho (CT n|n| + CTV |n| Va) = F solved on the
  branch sign(n) = sign(F) (Indiveri 2004 p. 33-34; unique root there);
* n -> voltage: dc motor at steady state, V = R (b omega + Q(n, Va))/K + K omega, plus the dead
  zone; lag/static: V = n / kv (+ dead zone);
* voltage -> pwm: the ESC map inverted, pwm = neutral +- (deadband + |u| (half range -
  deadband)), u = V / V_supply; or u = n / n_max for an ESC that outputs speed; normalized
  mode is u itself.

All functions take an :class:`~marine_sim.actuators.ActuatorSet`, the thruster index, and the
advance speed ``va`` [m/s] (see :func:`advance_speed`); rho [kg/m^3].
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_sim.actuators import kernel
from marine_sim.actuators import steady_kernel as SK
from marine_sim.actuators.config import ActuatorSet
from marine_sim.actuators.modes import (MODE_NORMALIZED, MODE_PWM, MODE_THRUST, MODE_VOLTAGE,
                                        mode_code)
from marine_sim.constants import WATER_DENSITY


def advance_speed(act: ActuatorSet, i: int, nu_r, nu_g=None) -> float:
    """Va [m/s] at thruster i for body velocity nu_r (6,) relative to the water (FRD); nu_g
    (6,) the velocity over ground for a thruster with ``advance_speed: over_ground`` (None:
    taken as nu_r)."""
    nu_r = np.asarray(nu_r, dtype=float)
    nu_g = nu_r if nu_g is None else np.asarray(nu_g, dtype=float)
    return float(kernel.thruster_advance_speed(act.thr_table, i, nu_r, nu_g))


def propeller_thrust(act: ActuatorSet, i: int, n: float, va: float, rho: float = WATER_DENSITY) -> float:
    """Propeller thrust T [N] (before the thrust deduction) at n [rev/s], Va [m/s]."""
    return float(kernel.propeller_thrust(act.thr_table, i, float(n), float(va), float(rho)))


def propeller_torque(act: ActuatorSet, i: int, n: float, va: float, rho: float = WATER_DENSITY) -> float:
    return float(kernel.propeller_torque(act.thr_table, i, float(n), float(va), float(rho)))


def force_for_speed(act: ActuatorSet, i: int, n: float, va: float, rho: float = WATER_DENSITY) -> float:
    """Force on the hull (1 - t) eta T [N] at speed n (eta of the thrust's direction)."""
    return float(kernel.hull_force(act.thr_table, i, propeller_thrust(act, i, n, va, rho)))


def speed_for_force(act: ActuatorSet, i: int, force: float, va: float,
                    rho: float = WATER_DENSITY) -> float:
    """n [rev/s], sign(n) = sign(force), such that the force on the hull is ``force`` [N]."""
    tab = act.thr_table
    thrust = kernel.thrust_for_hull_force(tab, i, float(force))
    return float(kernel.speed_for_thrust(tab, i, thrust, float(va), float(rho)))


def command_for_speed(act: ActuatorSet, i: int, n: float, mode: str, va: float = 0.0,
                      rho: float = WATER_DENSITY) -> float:
    """The ``mode`` command (thrust [N] | rpm [rev/min] | voltage [V] | pwm [us] | normalized
    [1]) whose steady state is n."""
    code = mode_code(mode)
    if code == MODE_THRUST:
        return force_for_speed(act, i, n, va, rho)
    return float(SK.command_for_speed(act.thr_table, i, code, float(n), float(va), float(rho)))


def steady_speed(act: ActuatorSet, i: int, command: float, mode: str, va: float = 0.0,
                 rho: float = WATER_DENSITY) -> float:
    """Forward steady state: the speed n [rev/s] that ``command`` settles to (limits applied)."""
    return float(SK.steady_speed(act.thr_table, i, mode_code(mode), float(command), float(va),
                                 float(rho)))


def steady_output(act: ActuatorSet, i: int, command: float, mode: str, va: float = 0.0,
                  rho: float = WATER_DENSITY) -> tuple[float, float, float]:
    """Forward steady state (force on the hull [N], shaft torque Q [N m], n [rev/s])."""
    code = mode_code(mode)
    tab = act.thr_table
    n = SK.steady_speed(tab, i, code, float(command), float(va), float(rho))
    if code == MODE_THRUST:
        lo, hi = kernel.thrust_limits(tab, i, float(va), float(rho))
        force = min(max(float(command), lo), hi)
    else:
        force = force_for_speed(act, i, n, va, rho)
    return force, propeller_torque(act, i, n, va, rho), float(n)


def speed_range(act: ActuatorSet, i: int, mode: str, va: float = 0.0,
                rho: float = WATER_DENSITY) -> tuple[float, float]:
    """(lowest, highest) steady speed [rev/s] reachable in ``mode``: the speed limits, and for
    voltage / pwm / normalized also what +-V_max (+-V_supply), the current limit and the load
    allow."""
    code = mode_code(mode)
    tab, t = act.thr_table, act.thrusters[i]
    lo, hi = -t.limits.speed[1], t.limits.speed[0]
    ends = {MODE_VOLTAGE: (-t.limits.voltage, t.limits.voltage),
            MODE_PWM: (t.esc.pwm_min, t.esc.pwm_max), MODE_NORMALIZED: (-1.0, 1.0)}
    if code in ends:
        lo, hi = (SK.steady_speed(tab, i, code, c, float(va), float(rho)) for c in ends[code])
    return float(min(lo, 0.0)), float(max(hi, 0.0))


def force_range(act: ActuatorSet, i: int, mode: str, va: float = 0.0,
                rho: float = WATER_DENSITY) -> tuple[float, float]:
    """(lowest, highest) steady force on the hull [N] reachable in ``mode`` at va."""
    nlo, nhi = speed_range(act, i, mode, va, rho)
    return (min(force_for_speed(act, i, nlo, va, rho), 0.0),
            max(force_for_speed(act, i, nhi, va, rho), 0.0))


# A steady speed below this fraction of the thruster's speed limit (0.04 rpm on a T200; thrust
# ~1e-10 of full) is the rounding of a zero demand (an allocator's 1e-14 N), not a demand: it
# is exactly stopped, never the dead-zone edge voltage with the sign of a rounding residue.
IDLE_SPEED_FRACTION = 1e-5


def is_idle(act: ActuatorSet, i: int, n: float) -> bool:
    """True when a steady speed n [rev/s] is a zero demand (``IDLE_SPEED_FRACTION``): the one
    zero rule of the allocation, its node, ``marine-sim allocate`` and every sink's setpoints."""
    return abs(n) <= IDLE_SPEED_FRACTION * max(act.thrusters[i].limits.speed)


@dataclass(frozen=True)
class ThrusterCommand:
    """Result of :func:`command_for_force`: force [N] actually commanded (after limits), n
    [rev/s], command (mode units), voltage [V] and current [A] at steady state (dc: armature;
    nan where the model has none), and whether a limit was hit."""

    force: float
    n: float
    command: float
    voltage: float
    current: float
    saturated: bool


def command_for_force(act: ActuatorSet, i: int, force: float, mode: str, va: float = 0.0,
                      rho: float = WATER_DENSITY) -> ThrusterCommand:
    """Wanted force on the hull [N] -> (limited) force, n, and the ``mode`` command; a zero
    demand (:func:`is_idle`) is exactly 0 N, n = 0 and the mode's neutral (0, the ESC's
    neutral pulse, 0 V)."""
    lo, hi = force_range(act, i, mode, va, rho)
    f = min(max(float(force), lo), hi)
    sat = f != float(force)
    n = speed_for_force(act, i, f, va, rho)
    if is_idle(act, i, n):
        f, n = 0.0, 0.0
    cmd = command_for_speed(act, i, n, mode, va, rho)
    volt, cur = motor_at_speed(act, i, n, va, rho)
    return ThrusterCommand(force=f, n=n, command=cmd, voltage=volt, current=cur, saturated=sat)


def motor_at_speed(act: ActuatorSet, i: int, n: float, va: float = 0.0,
                   rho: float = WATER_DENSITY) -> tuple[float, float]:
    """(terminal voltage [V], armature current [A]) that hold the propeller at steady speed n
    [rev/s] at va; NaN where the motor takes no voltage / is not a dc motor."""
    tab, t = act.thr_table, act.thrusters[i]
    volt = (float(SK.undo_dead_zone(SK.motor_voltage_for_speed(tab, i, n, va, rho),
                                    t.limits.dead_zone))
            if "voltage" in t.modes else math.nan)
    cur = float(SK.motor_current_for_speed(tab, i, n, va, rho)) \
        if t.motor.model == "dc" else math.nan
    return volt, cur


def esc_unit(act: ActuatorSet, i: int, pwm: float) -> float:
    """ESC map: pulse [us] -> normalised output in [-1, 1] (0 inside neutral +- deadband)."""
    return float(kernel.esc_unit(act.thr_table, i, float(pwm)))


def esc_neutral(act: ActuatorSet, i: int) -> float:
    """The ESC's neutral pulse [us] (NaN for a thruster without a pwm command)."""
    if "pwm" not in act.thrusters[i].modes:
        return math.nan
    return float(act.thrusters[i].esc.neutral)


def esc_supply_voltage(act: ActuatorSet, i: int) -> float:
    """The ESC supply voltage [V] (0 where the thruster has none)."""
    v = float(act.thrusters[i].esc.supply_voltage)
    return v if math.isfinite(v) else 0.0


def esc_pwm_range(act: ActuatorSet, i: int) -> tuple[float, float]:
    """(pwm_min, pwm_max) [us] of the thruster's ESC."""
    esc = act.thrusters[i].esc
    return float(esc.pwm_min), float(esc.pwm_max)


def voltage_limit(act: ActuatorSet, i: int) -> float:
    """V_max [V] (inf where the file gives none)."""
    return float(act.thrusters[i].limits.voltage)
