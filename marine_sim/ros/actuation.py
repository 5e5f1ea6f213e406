"""The node's view of a vehicle's actuators: command limits, neutral commands, and cmd_wrench
allocation.  The one small place to switch over to :mod:`marine_sim.actuators`' own API.

* ``command_limits(act, mode, rho)`` -> (lo, hi) arrays per thruster in the unit of ``mode``
  (thrust N | rpm rev/min | voltage V | pwm us), read from the actuator tables.
* ``neutral_command(act, mode)`` -> the "stop" command (0, or the ESC neutral pulse in pwm).
* :class:`WrenchAllocator`: body wrench FRD -> thruster commands; uses
  ``marine_sim.actuators.allocate`` when it exists, else the least-squares pseudo-inverse of the
  configuration matrix with direction-preserving scaling into the thrust limits (thrust mode).
  Vehicles without thrusters (or when no inverse exists for the mode) get the wrench applied
  directly to the hull (``Simulator.set_body_wrench``: ideal actuation).
"""
from __future__ import annotations

import math

import numpy as np


def _kernel():
    try:
        from marine_sim.actuators import kernel as K
        return K
    except ImportError:  # pragma: no cover
        return None


def command_limits(act, mode: str, rho: float = 1025.0):
    m = act.n_thrusters
    lo, hi = np.full(m, -math.inf), np.full(m, math.inf)
    K = _kernel()
    tab = np.asarray(act.thr_table, dtype=float)
    for i in range(m):
        try:
            from marine_sim.actuators import inverse as inv
            if mode == "thrust":
                lo[i], hi[i] = inv.force_range(act, i, "thrust", 0.0, rho)
            elif mode == "rpm":
                lo[i], hi[i] = (x * 60.0 for x in inv.speed_range(act, i, "rpm", 0.0, rho))
            elif mode == "voltage":
                lo[i], hi[i] = -tab[i, K.T_VMAX], tab[i, K.T_VMAX]
            elif mode == "pwm":   # 0 = no pulse (ESC stops) is valid too
                lo[i], hi[i] = 0.0, tab[i, K.T_PWM_MAX]
        except Exception:  # noqa: BLE001 - table layout not what we expect: no range check
            lo[i], hi[i] = -math.inf, math.inf
        if not (lo[i] < hi[i]):
            lo[i], hi[i] = -math.inf, math.inf
    return lo, hi


def neutral_command(act, mode: str) -> np.ndarray:
    m = act.n_thrusters
    if mode != "pwm":
        return np.zeros(m)
    K = _kernel()
    out = np.full(m, 1500.0)
    try:
        out[:] = np.asarray(act.thr_table, dtype=float)[:, K.T_PWM_NEUTRAL]
    except Exception:  # noqa: BLE001
        pass
    return out


def fin_limits(act):
    k = act.n_fins
    try:
        d = np.array([f.max_deflection for f in act.fins], dtype=float)
        if d.shape == (k,):
            return -d, d
    except Exception:  # noqa: BLE001
        pass
    return np.full(k, -math.inf), np.full(k, math.inf)


class WrenchAllocator:
    """tau (6, FRD) -> (thruster commands or None, fin angles or None, hull wrench or None).

    Uses :func:`marine_sim.actuators.allocate` (weighted, saturation-aware; the same allocation
    as the ``allocator`` node and ``marine-sim allocate``) at the vehicle's current surge speed.
    ``direct`` is True when the wrench goes straight onto the hull (no thrusters).
    """

    def __init__(self, act, mode: str, rho: float = 1025.0):
        self.act, self.mode, self.rho = act, mode, rho
        self.m = act.n_thrusters
        self._external = None
        try:
            from marine_sim.actuators import allocate  # noqa: F401
            self._external = allocate
        except ImportError:
            pass
        self.B = (np.asarray(act.configuration_matrix, dtype=float) if self.m
                  else np.zeros((6, 0)))
        self.last = None
        self.direct = self.m == 0 or (self._external is None and mode != "thrust")
        self.reason = ("the vehicle has no thrusters" if self.m == 0 else
                       f"no thrust->{mode} inverse available" if self.direct else "")
        if not self.direct:
            self.Bp = np.linalg.pinv(self.B)
            self.lo, self.hi = command_limits(act, "thrust", rho)

    def __call__(self, tau, speed: float = 0.0):
        tau = np.asarray(tau, dtype=float)
        if self.direct:
            return None, None, tau
        if self._external is not None:
            a = self._external(self.act, tau, speed=float(speed), mode=self.mode, rho=self.rho)
            self.last = a
            return (np.asarray(a.command, dtype=float), np.asarray(a.fin_angle, dtype=float),
                    None)
        t = self.Bp @ tau
        # direction-preserving scaling into [lo, hi]
        s = 1.0
        for i in range(self.m):
            if t[i] > self.hi[i] > 0:
                s = min(s, self.hi[i] / t[i])
            elif t[i] < self.lo[i] < 0:
                s = min(s, self.lo[i] / t[i])
        return t * s, None, None
