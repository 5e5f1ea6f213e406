"""One vehicle's command intake: what the runner was told to apply, validated and timed.

:class:`CommandIntake` holds the latest valid thruster, fin and direct-wrench commands
(:class:`~marine_sim.runtime.commands.CommandBuffer`), refuses and counts malformed ones per
input name, clamps over-limit ones to the limit (counted per thruster and fin:
``clamped_thrusters``, ``clamped_fins``; in thrust mode the limit at the advance speed of the
latest state the runner noted, :meth:`CommandIntake.note_state`), allocates a body wrench
to the thrusters and fins, and answers three questions:
which commands are live at sim time t (:meth:`CommandIntake.effective`), how old each source
is (:meth:`CommandIntake.ages`) and which thruster commands may still go to a hardware wire
on the wall clock (:meth:`CommandIntake.for_the_wire`). Safe to feed from any thread.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np

from marine_sim.constants import WATER_DENSITY
from marine_sim.runtime.commands import (CommandBuffer, check_command, clamp_command,
                                           fin_limits, neutral_command, thruster_limits)
from marine_sim.runtime.wrench import WrenchAllocator


class CommandIntake:
    """``CommandIntake(actuators, command_mode, rho, clock, advance_speeds)``; ``clock`` () -> s
    is the wall clock (monotonic) that times commands out on a hardware wire;
    ``advance_speeds`` (state) -> (m,) [m/s] gives the thrust-mode limits at a noted state
    (None: the limits at rest)."""

    def __init__(self, act, mode: str, rho: float = WATER_DENSITY, clock=time.monotonic,
                 advance_speeds=None):
        self.act, self.mode, self.rho = act, mode, rho
        self.thr_limits = thruster_limits(act, mode, rho)     # at rest: what is malformed
        self.fin_limits = fin_limits(act)
        self._advance_speeds = advance_speeds if mode == "thrust" else None
        self._state = None                 # the latest state noted by the physics thread
        self._limits_of = (None, self.thr_limits)   # (state, thruster limits at it)
        self.clamped_thrusters = np.zeros(act.n_thrusters, dtype=int)
        self.clamped_fins = np.zeros(act.n_fins, dtype=int)
        self.thrusters = CommandBuffer(neutral_command(act, mode), clock)
        self.fins = CommandBuffer(np.zeros(act.n_fins), clock)
        self.wrench = CommandBuffer(np.zeros(6), clock)
        self.allocator = WrenchAllocator(act, mode, rho)
        self.rejected: dict = {}          # input name -> refused messages
        self.wrench_stamp = -math.inf     # sim time of the last allocated wrench
        self.dirty = True                 # something new since the last effective()
        self._lock = threading.Lock()

    def note_state(self, state) -> None:
        """The physics' latest state sample (its advance speeds set the thrust limits)."""
        self._state = state

    def thruster_limits_now(self):
        """The thruster command limits at the latest noted state (thrust mode), else at rest."""
        state, lim = self._limits_of
        if self._advance_speeds is None or self._state is None or self._state is state:
            return lim
        state = self._state
        lim = thruster_limits(self.act, self.mode, self.rho, self._advance_speeds(state))
        self._limits_of = (state, lim)
        return lim

    def take_thrusters(self, values, index: int | None, t: float, source: str,
                       received: float | None = None) -> str | None:
        """All thruster commands (or entry ``index``) at sim time t, clamped to the limits;
        the problem text (counted against ``source``) when malformed and refused.
        ``received`` [s, the wall clock]: when the command reached this process, if it waited
        (None: now); its wall timeout runs from then."""
        return self._take(self.thrusters, self.thr_limits, self.thruster_limits_now,
                          self.clamped_thrusters, values, index, t, source, received)

    def take_fins(self, values, index: int | None, t: float, source: str,
                  received: float | None = None) -> str | None:
        """All fin deflections [rad] (or entry ``index``) at sim time t; as take_thrusters."""
        return self._take(self.fins, self.fin_limits, lambda: self.fin_limits,
                          self.clamped_fins, values, index, t, source, received)

    def _take(self, buf, limits, limits_now, counts, values, index, t, source,
              received) -> str | None:
        a, problem = check_command(values, limits, index)
        if problem is None:
            a, clamped = clamp_command(a, limits_now(), index)
            with self._lock:
                if clamped.any():
                    if index is None:
                        counts += clamped
                    else:
                        counts[index] += 1
                if index is None:
                    buf.set_all(a, t, received)
                else:
                    buf.set_one(index, a[0], t, received)
                self.dirty = True
        return self.count_rejected(source, problem)

    def take_wrench(self, tau, t: float, speed: float, source: str,
                    received: float | None = None) -> str | None:
        """A checked body wrench FRD [N, N m] allocated at surge speed ``speed`` [m/s] (or
        applied directly when the allocator says so); the problem text when it fails;
        ``received`` as take_thrusters."""
        try:
            thr, fins, direct = self.allocator(tau, speed=speed)
        except ValueError as e:
            return self.count_rejected(source, f"allocation failed: {e}")
        with self._lock:
            if direct is not None:
                self.wrench.set_all(direct, t, received)
            else:
                self.thrusters.set_all(thr, t, received)
                if fins is not None and fins.size == self.act.n_fins and fins.size:
                    self.fins.set_all(fins, t, received)
            self.wrench_stamp = t
            self.dirty = True
        return None

    def count_rejected(self, source: str, problem: str | None) -> str | None:
        """Count ``problem`` (if any) against input ``source``; returns it."""
        if problem is not None:
            self.rejected[source] = self.rejected.get(source, 0) + 1
        return problem

    def ages(self, t: float) -> dict:
        """Sim seconds at t since each source last gave a valid command (inf = never)."""
        with self._lock:
            return {"thrusters": self.thrusters.age(t), "fins": self.fins.age(t),
                    "wrench": t - self.wrench_stamp}

    def thruster_ages(self, t: float) -> np.ndarray:
        """Sim seconds at t since each thruster's own entry was set (inf = never): a silent
        ``thrusters/<name>/cmd`` shows here, not in the newest-entry age of :meth:`ages`."""
        with self._lock:
            return t - self.thrusters.stamp

    def effective(self, t: float, timeout: float) -> tuple:
        """(thrusters, fins, direct wrench, earliest future expiry [s sim]) live at sim time t
        with ``timeout`` [s sim] (0 = never); clears ``dirty``."""
        with self._lock:
            thr, _, e1 = self.thrusters.effective(t, timeout)
            fin, _, e2 = self.fins.effective(t, timeout)
            wr, _, e3 = self.wrench.effective(t, timeout)
            self.dirty = False
        return thr, fin, wr, min(e1, e2, e3)

    def for_the_wire(self, applied, timeout: float) -> tuple:
        """(thruster commands for a hardware wire, True if any was neutralised, per thruster
        the wall-clock deadline [s, the intake's clock] after which its command is stale):
        ``applied`` (live in sim time) with neutral where the command arrived more than
        ``timeout`` wall-clock seconds ago, so a simulator running behind real time cannot
        stretch how long an old command keeps a propeller turning. The deadlines go down
        with the setpoints (:attr:`~marine_sim.runtime.sink.Setpoints.expires`): a sink puts
        neutral on the wire at the deadline, not at the next write (inf: timeout 0, never)."""
        with self._lock:
            old = self.thrusters.wall_stale(timeout)
            deadline = self.thrusters.wall_deadline(timeout)
        neutral = self.thrusters.neutral
        if not old.any() or np.array_equal(applied[old], neutral[old]):
            return applied, False, deadline
        return np.where(old, neutral, applied), True, deadline

    def clear(self) -> None:
        """Forget every command (reset)."""
        with self._lock:
            for buf in (self.thrusters, self.fins, self.wrench):
                buf.clear()
            self.wrench_stamp = -math.inf
            self.dirty = True
