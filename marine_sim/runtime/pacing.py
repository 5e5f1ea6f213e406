"""Pacing and lockstep for the runner: wall-clock scheduling and the controller reply gate.

* :class:`Pacer`: holds physics step k to wall time t0 + k dt / r (absolute schedule, no
  drift) and records the step-period error for diagnostics.
* :class:`LockstepGate`: counts the controller's reply for the current lockstep boundary: one
  message on every awaited input (or any one), a stamped one only with the boundary's stamp
  (the rule is stated in :mod:`marine_sim.runtime.runner`).
"""
from __future__ import annotations

import threading
import time
from typing import Callable

import numpy as np

TIMING_WINDOW = 2000    # step-period errors kept for the p99 statistic


class LockstepGate:
    """Counts the controller's reply for the current lockstep boundary (see module doc)."""

    def __init__(self, inputs: tuple):
        self.inputs = frozenset(inputs)
        self._cond = threading.Condition()
        self._stamp_ns = None
        self._got: set = set()
        self.released = False

    def begin(self, t_ns: int) -> None:
        with self._cond:
            self._stamp_ns, self._got, self.released = t_ns, set(), False

    def awaits(self, stamp_ns: int) -> bool:
        """Whether a message stamped ``stamp_ns`` is a reply for the current boundary."""
        return stamp_ns == self._stamp_ns

    def arrive(self, name: str, stamp_ns: int | None = None) -> None:
        with self._cond:
            if self._stamp_ns is None or (stamp_ns is not None and stamp_ns != self._stamp_ns):
                return
            if self.inputs and name not in self.inputs:
                return
            self._got.add(name)
            if not self.inputs or self.inputs <= self._got:
                self.released = True
                self._cond.notify_all()

    def wait(self, timeout: float, stop: Callable[[], bool]) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: self.released or stop(), timeout=timeout) \
                and self.released

    def wake(self) -> None:
        with self._cond:
            self._cond.notify_all()


class Pacer:
    """Holds step k to wall time t0 + k dt / r; records the step-period error."""

    def __init__(self, dt: float):
        self.dt = dt
        self.errors = np.zeros(TIMING_WINDOW)
        self.n_errors = 0
        self.rebase_at(0)

    def rebase_at(self, k: int) -> None:
        self.wall0, self.k0, self.prev = time.perf_counter(), k, None

    def fine(self, rtf: float) -> bool:
        """One physics step per loop iteration (the schedule is coarse enough to hold)?"""
        return rtf > 0 and self.dt / rtf >= 2e-4

    def hold(self, k: int, rtf: float, fine: bool) -> None:
        target = self.wall0 + (k - self.k0) * self.dt / rtf
        now = time.perf_counter()
        if target - now > 3e-4:
            time.sleep(target - now - 2e-4)
        if fine:
            while time.perf_counter() < target:
                pass
            now = time.perf_counter()
            if self.prev is not None:
                self.errors[self.n_errors % TIMING_WINDOW] = (now - self.prev) - self.dt / rtf
                self.n_errors += 1
            self.prev = now

    def p99_ms(self) -> float:
        n = min(self.n_errors, TIMING_WINDOW)
        return float(np.percentile(np.abs(self.errors[:n]), 99)) * 1e3 if n else 0.0
