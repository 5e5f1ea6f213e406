"""Commands into the vehicle: limits, the neutral command, validation and the command buffer.

* :func:`thruster_limits` -> :class:`CommandLimits` per thruster in the unit of a mode
  (:mod:`marine_sim.actuators.modes`), in thrust mode at the thrusters' advance speeds.
* The rule for a command outside them: *malformed* (not numbers, wrong length, NaN/inf, or
  farther outside the range than the range is wide: :data:`MALFORMED_SPAN`) is rejected by
  :func:`check_command`; anything else over the limit is *clamped* to it by
  :func:`clamp_command` (as a real thruster saturates), and the caller counts it. pwm takes
  [pwm_min, pwm_max] and the single "no pulse" value 0 (the ESC stops), never clamped.
* :func:`neutral_command`: the command that stops every thruster (0, the ESC neutral pulse).
* :func:`check_command`: a vector or one entry -> (array, None) or (None, problem text).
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
from marine_sim.constants import WATER_DENSITY
from marine_sim.runtime.sink import stale, stale_deadline
from marine_sim.schema import counted

NO_PULSE = 0.0            # pwm: "no pulse" is the one valid value outside the ESC range
# A command farther outside its range than the range is wide (URIS thrust [-21.3, 20.6] N:
# below -63.2 N or above 62.5 N; pwm [1100, 1900] us: below 300 or above 2700 us) is not a
# saturating controller but a wrong unit or garbage: rejected, not clamped.
MALFORMED_SPAN = 1.0


@dataclass(frozen=True)
class CommandLimits:
    """Valid commands per channel: lo <= v <= hi, or v == ``also`` (NaN = none); ``unit``."""

    names: tuple
    lo: np.ndarray
    hi: np.ndarray
    unit: str
    also: float = math.nan

    def bounds(self) -> tuple:
        """(lowest, highest) command that is not malformed: the range widened by
        MALFORMED_SPAN times its width on either side (+-inf where unbounded)."""
        with np.errstate(invalid="ignore"):
            w = np.where(np.isfinite(self.hi - self.lo), self.hi - self.lo, np.inf)
        return self.lo - MALFORMED_SPAN * w, self.hi + MALFORMED_SPAN * w


def thruster_limits(act, mode: str, rho: float = WATER_DENSITY, va=None) -> CommandLimits:
    """Per-thruster range of commands in ``mode`` (+-inf where the file sets none); in thrust
    mode the force range at the advance speeds ``va`` (m,) [m/s] (None: at rest), since what a
    propeller can push depends on the water flowing into it."""
    m = act.n_thrusters
    lo, hi = np.full(m, -math.inf), np.full(m, math.inf)
    for i in range(m):
        if mode == "thrust":
            v = 0.0 if va is None else float(va[i])
            lo[i], hi[i] = inverse.force_range(act, i, "thrust", v, rho)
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
    """(array, None) for a well-formed command, else (None, problem text): the values as sent,
    possibly over the limits (:func:`clamp_command` makes them valid). ``index`` checks a
    single entry of the vector (one thruster's own topic)."""
    (lo, hi), names = limits.bounds(), limits.names
    if index is not None:
        lo, hi, names = lo[index:index + 1], hi[index:index + 1], names[index:index + 1]
    try:
        a = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return None, "not a list of numbers"
    if a.shape != (len(names),):
        return None, (f"expected {counted(len(names), 'value')} (one per entry of "
                      f"[{', '.join(names)}], "
                      f"vehicle-file order), got {a.size}")
    if not np.all(np.isfinite(a)):
        return None, f"non-finite value in {a.tolist()}"
    bad = np.flatnonzero(((a < lo) | (a > hi)) & (a != limits.also))
    if bad.size:
        i = bad[0]
        extra = (f" (or {limits.also:g} {limits.unit}: no pulse)"
                 if math.isfinite(limits.also) else "")
        j = i if index is None else index
        return None, (f"{names[i]} = {a[i]:g} {limits.unit} outside [{lo[i]:g}, {hi[i]:g}] "
                      f"{limits.unit}{extra}: not a command beyond the limit (those are clamped "
                      f"to [{limits.lo[j]:g}, {limits.hi[j]:g}] {limits.unit}) but a wrong "
                      "unit or garbage")
    return a, None


def clamp_command(a, limits: CommandLimits, index: int | None = None) -> tuple:
    """(``a`` clamped into the limits, bool mask of the entries that were clamped) for a
    command :func:`check_command` passed; pwm's "no pulse" value stays as it is."""
    lo, hi = limits.lo, limits.hi
    if index is not None:
        lo, hi = lo[index:index + 1], hi[index:index + 1]
    a = np.asarray(a, dtype=float)
    out = np.where(a == limits.also, a, np.clip(a, lo, hi))
    return out, out != a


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

    def set_all(self, values, t: float, received: float | None = None) -> None:
        """Every entry at sim time t; ``received``: when the command reached this process
        [s, the buffer's clock] if earlier than now (a message that waited in a queue)."""
        self.values[:] = values
        self.stamp[:] = t
        self.wall[:] = self._arrival(received)

    def set_one(self, i: int, v: float, t: float, received: float | None = None) -> None:
        self.values[i] = v
        self.stamp[i] = t
        self.wall[i] = self._arrival(received)

    def _arrival(self, received: float | None) -> float:
        now = self.clock()
        return now if received is None else min(now, float(received))

    def clear(self) -> None:
        self.values[:] = self.neutral
        self.stamp[:] = -math.inf
        self.wall[:] = -math.inf

    def wall_stale(self, timeout: float) -> np.ndarray:
        """Mask of the entries that arrived more than ``timeout`` [s] of wall-clock time ago
        (never-set entries included); none when timeout is 0 (never)."""
        return stale(self.wall_deadline(timeout), self.clock())

    def wall_deadline(self, timeout: float) -> np.ndarray:
        """Per entry the wall-clock time [s] after which :meth:`wall_stale` counts it stale
        (inf for every entry when timeout is 0: never)."""
        return stale_deadline(self.wall, timeout)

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


def saturated_thrusters(act, commands, mode: str, va, rho: float = WATER_DENSITY) -> list:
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
