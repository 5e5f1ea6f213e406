"""Pacing and lockstep for the runner: wall-clock scheduling and the controller reply gate.

* :class:`Pacer`: holds physics step k to wall time t0 + k dt / r (absolute schedule, no
  drift) and records the step-period error for diagnostics.
* :class:`PacedLoop`: the loop the runner and the world share: stop, pause and reset asked
  from any thread and taken at a step boundary, the pacing, the achieved real-time factor.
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
PAUSE_POLL = 0.02       # s (wall) between looks at the pause flag while paused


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


class PacedLoop:
    """Stop, pause, reset and pacing of a fixed-step loop (the runner's, the world's).

    ``k`` physics steps of ``dt`` [s] so far, ``t`` [s] sim time; ``real_time_factor`` r > 0
    holds step k to wall time t0 + k dt / r (:class:`Pacer`), 0 runs as fast as possible. A
    subclass implements :meth:`_reset_now` (back to the start, at a step boundary) and hands
    :meth:`_paced_loop` its step. :meth:`stop`, :meth:`set_paused` and
    :meth:`request_reset` may be called from any thread."""

    # one physics step per loop where the wall schedule is coarse enough to hold it exactly
    # (Pacer.fine); False: always up to the next event, the pacer holding event boundaries
    fine_pacing = True

    def __init__(self, dt: float, real_time_factor: float):
        self.dt = dt
        self.pacer = Pacer(dt)
        self.real_time_factor = real_time_factor
        self.k, self.t = 0, 0.0
        self.paused = False
        self._stop = False
        self._reset_done: threading.Event | None = None    # a reset asked for, not yet done
        self._mark_start()

    def _reset_now(self) -> None:
        """Back to the initial state (at a step boundary)."""
        raise NotImplementedError

    def _wake(self) -> None:
        """Wake whatever the loop may be blocked on (a lockstep wait)."""

    def set_paused(self, paused: bool) -> None:
        self.paused = bool(paused)
        self._wake()

    def request_reset(self, timeout: float = 5.0) -> bool:
        """Back to the initial state at the next step boundary; True when done."""
        done = threading.Event()
        self._reset_done = done
        self._wake()
        return done.wait(timeout)

    def _take_reset(self) -> None:
        """Do the reset asked for (the caller has seen ``_reset_done`` set) and say so."""
        done, self._reset_done = self._reset_done, None
        self._reset_now()
        done.set()

    def stop(self) -> None:
        self._stop = True
        self._wake()

    @property
    def stopped(self) -> bool:
        return self._stop

    def _mark_start(self) -> None:
        """The achieved real-time factor is measured from here."""
        self._t_start, self._wall_start = self.t, time.perf_counter()

    def achieved_rtf(self) -> float:
        """Sim seconds per wall second since the run began."""
        w = time.perf_counter() - self._wall_start
        return (self.t - self._t_start) / w if w > 0 else 0.0

    def _paced_loop(self, should_continue: Callable[[], bool],
                    step: Callable[[bool], bool]) -> None:
        """Until :meth:`stop` or ``should_continue()`` is False: a pending reset, the pause
        (the schedule re-based when it ends), the wall schedule held, then ``step(fine)``
        (``fine``: advance one physics step; else up to the next event), which returns True
        to end the run (its duration reached)."""
        pacer = self.pacer
        pacer.rebase_at(self.k)
        while should_continue() and not self._stop:
            if self._reset_done is not None:
                self._take_reset()
            if self.paused:
                time.sleep(PAUSE_POLL)
                pacer.rebase_at(self.k)
                continue
            rtf = self.real_time_factor
            fine = self.fine_pacing and pacer.fine(rtf)
            if rtf > 0:
                pacer.hold(self.k, rtf, fine)
            if step(fine):
                break
