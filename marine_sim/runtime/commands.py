"""Commands into the vehicle: limits, the neutral command, validation and the command buffer.

* :func:`thruster_limits` -> :class:`CommandLimits` per thruster in the unit of a mode
  (:mod:`marine_sim.actuators.modes`); a command outside them is *rejected* (counted and
  warned), never clamped silently here. The actuator kernels' own clamps (ESC pulse window,
  +-V_max, speed limits) model the hardware's saturation of what is let through. pwm accepts [pwm_min, pwm_max] and the single "no pulse" value 0 (the ESC stops).
* :func:`neutral_command`: the command that stops every thruster (0, the ESC neutral pulse).
* :func:`check_command`: a vector or one entry -> problem text or None.
* :class:`CommandBuffer`: latest valid value per channel with its sim-time stamp (and its
  monotonic wall-clock arrival); entries older than the timeout read as neutral.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from marine_sim.actuators import inverse
from marine_sim.actuators.allocation import check_wrench as wrench_problem
from marine_sim.actuators.modes import UNITS

NO_PULSE = 0.0            # pwm: "no pulse" is the one valid value outside the ESC range


@dataclass(frozen=True)
class CommandLimits:
    """Valid commands per channel: lo <= v <= hi, or v == ``also`` (NaN = none); ``unit``."""

    names: tuple
    lo: np.ndarray
    hi: np.ndarray
    unit: str
    also: float = math.nan


def thruster_limits(act, mode: str, rho: float = 1025.0) -> CommandLimits:
    """Per-thruster range of valid commands in ``mode`` (+-inf where the file sets none)."""
    m = act.n_thrusters
    lo, hi = np.full(m, -math.inf), np.full(m, math.inf)
    for i in range(m):
        if mode == "thrust":
            lo[i], hi[i] = inverse.force_range(act, i, "thrust", 0.0, rho)
        elif mode == "rpm":
            lo[i], hi[i] = (x * 60.0 for x in inverse.speed_range(act, i, "rpm", 0.0, rho))
        elif mode == "voltage":
            lo[i], hi[i] = -inverse.voltage_limit(act, i), inverse.voltage_limit(act, i)
        elif mode == "pwm":
            lo[i], hi[i] = inverse.esc_pwm_range(act, i)
        elif mode == "normalized":
            lo[i], hi[i] = -1.0, 1.0
        if not lo[i] < hi[i]:  # no bound for this mode in the file: check finiteness only
            lo[i], hi[i] = -math.inf, math.inf
    return CommandLimits(tuple(act.thruster_names), lo, hi, UNITS[mode],
                         NO_PULSE if mode == "pwm" else math.nan)


def fin_limits(act) -> CommandLimits:
    """Fin deflection commands [rad]: +-max_deflection."""
    d = np.array([f.max_deflection for f in act.fins], dtype=float).reshape(act.n_fins)
    return CommandLimits(tuple(act.fin_names), -d, d, "rad")


def neutral_command(act, mode: str) -> np.ndarray:
    """The command that stops every thruster: 0, or each ESC's neutral pulse in pwm mode."""
    if mode != "pwm":
        return np.zeros(act.n_thrusters)
    return np.array([inverse.esc_neutral(act, i) for i in range(act.n_thrusters)])


def check_command(values, limits: CommandLimits, index: int | None = None):
    """(array, None) for a valid command, else (None, problem text). ``index`` checks a single
    entry of the vector (one thruster's own topic)."""
    lo, hi, names = limits.lo, limits.hi, limits.names
    if index is not None:
        lo, hi, names = lo[index:index + 1], hi[index:index + 1], names[index:index + 1]
    try:
        a = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return None, "not a list of numbers"
    if a.shape != (len(names),):
        return None, (f"expected {len(names)} values (one per entry of [{', '.join(names)}], "
                      f"vehicle-file order), got {a.size}")
    if not np.all(np.isfinite(a)):
        return None, f"non-finite value in {a.tolist()}"
    bad = np.flatnonzero(((a < lo) | (a > hi)) & (a != limits.also))
    if bad.size:
        i = bad[0]
        extra = (f" (or {limits.also:g} {limits.unit}: no pulse)"
                 if math.isfinite(limits.also) else "")
        return None, (f"{names[i]} = {a[i]:g} {limits.unit} outside [{lo[i]:g}, {hi[i]:g}] "
                      f"{limits.unit}{extra}")
    return a, None


def check_wrench(values):
    """(array, None) for an acceptable body wrench, else (None, problem): the allocator's own
    check (:func:`marine_sim.actuators.allocation.check_wrench`: finite, +-MAX_WRENCH), made
    once, by ``Runner.submit_wrench`` where a wrench enters the runtime."""
    problem = wrench_problem(values)
    if problem is not None:
        return None, problem
    return np.asarray(values, dtype=float).reshape(6), None


class CommandBuffer:
    """Last valid command per channel with its sim-time stamp; timed-out entries -> neutral.

    ``wall`` keeps each entry's arrival on the monotonic clock [s] as well: the physics times
    commands out in sim time (deterministic), the wire to real thrusters in wall time too
    (:meth:`wall_stale`), so a simulator running behind the clock cannot stretch how long an
    old command keeps a propeller turning. ``clock`` () -> s: the wall clock (monotonic)."""

    def __init__(self, neutral, clock=time.monotonic):
        self.clock = clock
        self.neutral = np.asarray(neutral, dtype=float).copy()
        self.values = self.neutral.copy()
        self.stamp = np.full(self.values.size, -math.inf)
        self.wall = np.full(self.values.size, -math.inf)

    def set_all(self, values, t: float) -> None:
        self.values[:] = values
        self.stamp[:] = t
        self.wall[:] = self.clock()

    def set_one(self, i: int, v: float, t: float) -> None:
        self.values[i] = v
        self.stamp[i] = t
        self.wall[i] = self.clock()

    def clear(self) -> None:
        self.values[:] = self.neutral
        self.stamp[:] = -math.inf
        self.wall[:] = -math.inf

    def wall_stale(self, timeout: float) -> np.ndarray:
        """Mask of the entries that arrived more than ``timeout`` [s] of wall-clock time ago
        (never-set entries included); none when timeout is 0 (never)."""
        if timeout <= 0:
            return np.zeros(self.values.size, dtype=bool)
        return (self.clock() - self.wall) > timeout

    def age(self, t: float) -> float:
        """Sim seconds since the newest entry (inf = never set)."""
        s = self.stamp
        return t - float(s.max()) if s.size and np.isfinite(s).any() else math.inf

    def effective(self, t: float, timeout: float):
        """(values to apply, live mask, earliest future expiry time); timeout 0 = never."""
        if timeout <= 0:
            live = np.isfinite(self.stamp)
            return np.where(live, self.values, self.neutral), live, math.inf
        live = (t - self.stamp) <= timeout
        exp = self.stamp[live] + timeout
        return (np.where(live, self.values, self.neutral), live,
                float(exp.min()) if exp.size else math.inf)


def saturated_thrusters(act, commands, mode: str, va, rho: float = 1025.0) -> list:
    """Names of the thrusters at a limit of what they can give: the steady force of their
    command at advance speed ``va`` (m,) is at either end of the force range of ``mode``."""
    out = []
    for i, name in enumerate(act.thruster_names):
        f = inverse.steady_output(act, i, float(commands[i]), mode, float(va[i]), rho)[0]
        lo, hi = inverse.force_range(act, i, mode, float(va[i]), rho)
        tol = 1e-3 * max(abs(lo), abs(hi), 1e-9)
        if (f != 0.0) and (f >= hi - tol or f <= lo + tol):
            out.append(name)
    return out
