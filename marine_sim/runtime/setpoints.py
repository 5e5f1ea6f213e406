"""Thruster commands (any command mode) -> :class:`~marine_sim.runtime.sink.Setpoints`.

The backward chain the sinks put on the wire: the command settles to a steady propeller speed
n at the thruster's advance speed Va (the forward steady state of the same actuator
description the kernels step), which gives the force on the hull, and the motor voltage,
armature current, ESC pulse and normalised ESC output that hold n. One function, used by the
runner for every sink and by ``marine-sim thruster-test``.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.constants import WATER_DENSITY
from marine_sim.runtime.sink import Setpoints
from marine_sim.actuators import inverse

def neutral_setpoints(act) -> Setpoints:
    """Every thruster stopped: zeros, the ESC neutral pulse (NaN without an ESC)."""
    m = act.n_thrusters
    z = np.zeros(m)
    pwm = np.array([inverse.esc_neutral(act, i) for i in range(m)], dtype=float)
    return Setpoints(thrust=z, speed=z.copy(), voltage=z.copy(), current=z.copy(), pwm=pwm,
                     unit=z.copy(), duty=z.copy(), armed=False)


def setpoints_for_commands(act, commands, mode: str, va=None, rho: float = WATER_DENSITY,
                           armed: bool = True, expires=None) -> Setpoints:
    """Setpoints of every thruster for ``commands`` (one per thruster, unit of ``mode``) at
    advance speeds ``va`` [m/s] (default 0: bollard), each neutral on the wire after its
    ``expires`` [s, monotonic] (None: never). ``armed`` False gives neutral."""
    if not armed:
        return neutral_setpoints(act)
    m = act.n_thrusters
    cmd = np.asarray(commands, dtype=float).reshape(m)
    va = np.zeros(m) if va is None else np.asarray(va, dtype=float).reshape(m)
    out = {k: np.full(m, math.nan) for k in ("thrust", "speed", "voltage", "current", "pwm",
                                             "unit", "duty")}
    for i in range(m):
        force, _q, n = inverse.steady_output(act, i, cmd[i], mode, va[i], rho)
        if inverse.is_idle(act, i, n):       # a zero demand is exactly neutral
            force, n = 0.0, 0.0
        out["thrust"][i], out["speed"][i] = force, n
        modes = act.thrusters[i].modes
        if "voltage" in modes:
            volt, cur = inverse.motor_at_speed(act, i, n, va[i], rho)
            out["voltage"][i], out["current"][i] = volt if n != 0.0 else 0.0, cur
            supply = inverse.esc_supply_voltage(act, i)
            if supply > 0:
                out["duty"][i] = max(-1.0, min(1.0, out["voltage"][i] / supply))
        if "pwm" in modes:
            # the ESC output that holds n, and its pulse through the vehicle's one ESC map
            u = inverse.command_for_speed(act, i, n, "normalized", va[i], rho) if n != 0.0 \
                else 0.0
            out["unit"][i] = u = max(-1.0, min(1.0, u))
            out["pwm"][i] = act.thrusters[i].esc.pulse(u)
    return Setpoints(armed=True, expires=None if expires is None
                     else np.asarray(expires, dtype=float).reshape(m), **out)
