"""The node's view of a vehicle's actuators: command limits, neutral commands, and cmd_wrench
allocation, all read from :mod:`marine_sim.actuators` (one description per actuator).

* ``command_limits(act, mode, rho)`` -> (lo, hi) arrays per thruster in the unit of ``mode``
  (thrust N | rpm rev/min | voltage V | pwm us), used to reject out-of-range commands.
* ``neutral_command(act, mode)`` -> the "stop" command (0, or the ESC neutral pulse in pwm).
* :class:`WrenchAllocator`: body wrench FRD -> thruster and fin commands through
  :func:`marine_sim.actuators.allocate`; a vehicle without thrusters gets the wrench applied
  directly to the hull (``Simulator.set_body_wrench``: ideal actuation).
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.actuators import allocate, inverse
from marine_sim.actuators import kernel as K


def command_limits(act, mode: str, rho: float = 1025.0):
    """Per-thruster (lo, hi) of valid commands in ``mode`` units (+-inf where unbounded)."""
    m = act.n_thrusters
    lo, hi = np.full(m, -math.inf), np.full(m, math.inf)
    tab = np.asarray(act.thr_table, dtype=float)
    for i in range(m):
        if mode == "thrust":
            lo[i], hi[i] = inverse.force_range(act, i, "thrust", 0.0, rho)
        elif mode == "rpm":
            lo[i], hi[i] = (x * 60.0 for x in inverse.speed_range(act, i, "rpm", 0.0, rho))
        elif mode == "voltage":
            lo[i], hi[i] = -tab[i, K.T_VMAX], tab[i, K.T_VMAX]
        elif mode == "pwm":   # 0 = no pulse (the ESC stops) is valid too
            lo[i], hi[i] = 0.0, tab[i, K.T_PWM_MAX]
        if not lo[i] < hi[i]:  # the file gives no bound for this mode: check finiteness only
            lo[i], hi[i] = -math.inf, math.inf
    return lo, hi


def neutral_command(act, mode: str) -> np.ndarray:
    """The command that stops every thruster: 0, or each ESC's neutral pulse in pwm mode."""
    if mode != "pwm":
        return np.zeros(act.n_thrusters)
    return np.asarray(act.thr_table, dtype=float)[:, K.T_PWM_NEUTRAL].copy()


def fin_limits(act):
    """(lo, hi) fin deflection commands [rad]."""
    d = np.array([f.max_deflection for f in act.fins], dtype=float).reshape(act.n_fins)
    return -d, d


class WrenchAllocator:
    """tau (6, FRD) -> (thruster commands or None, fin angles or None, hull wrench or None).

    Uses :func:`marine_sim.actuators.allocate` (weighted, saturation-aware; the same allocation
    as the ``allocator`` node and ``marine-sim allocate``) at the vehicle's current surge speed.
    ``direct`` is True when the wrench goes straight onto the hull (no thrusters).
    """

    def __init__(self, act, mode: str, rho: float = 1025.0):
        self.act, self.mode, self.rho = act, mode, rho
        self.m = act.n_thrusters
        self.last = None
        self.direct = self.m == 0
        self.reason = "the vehicle has no thrusters" if self.direct else ""

    def __call__(self, tau, speed: float = 0.0):
        tau = np.asarray(tau, dtype=float)
        if self.direct:
            return None, None, tau
        a = allocate(self.act, tau, speed=float(speed), mode=self.mode, rho=self.rho)
        self.last = a
        return np.asarray(a.command, dtype=float), np.asarray(a.fin_angle, dtype=float), None
