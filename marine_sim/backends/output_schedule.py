"""When a hardware sink's output thread runs a cycle, without I/O or threads
(:class:`~marine_sim.backends.sink_core.GuardedSink` waits on it).

* **refresh**: every ``period`` (1 / command_rate) on an absolute schedule, so the time a cycle
  takes (or waits for the CPU) does not lower the rate the far end sees; re-based, not caught
  up in a burst, once it is a whole period behind;
* **fresh setpoints** go out at once, but at most every ``FRESH_MIN_GAP`` periods (from the
  start of one fresh cycle to the next: the time a cycle takes is not added to the gap, else
  writes at the most the gap allows would each wait a whole gap), and the next refresh comes
  ``REFRESH_AFTER_FRESH`` periods after a fresh cycle;
* **deadlines** (the setpoints going stale, the link timing out, a command expiring) wake a
  cycle just after them (``DEADLINE_MARGIN``), so neutral is not late by a refresh period; a
  deadline no later than the last cycle has been served.
"""
from __future__ import annotations

import math

FRESH_MIN_GAP = 0.5            # [periods] between two cycles triggered by new setpoints
REFRESH_AFTER_FRESH = 1.5      # [periods] from a fresh send to the next refresh
DEADLINE_MARGIN = 1e-4         # [s] a deadline's cycle runs this long after it


class OutputSchedule:
    """``OutputSchedule(period [s], now)``: the first refresh is due at ``now`` (monotonic s)."""

    def __init__(self, period: float, now: float):
        self.period = period
        self.next_refresh = now
        self.last_fresh_cycle = -math.inf

    def due(self, fresh: bool, deadlines=(), last_cycle: float = -math.inf) -> float:
        """When the next cycle is due: the refresh, the fresh setpoints' cycle (``fresh``: new
        setpoints wait) and any of ``deadlines`` later than ``last_cycle``, whichever first."""
        due = self.next_refresh
        if fresh:
            due = min(due, self.last_fresh_cycle + FRESH_MIN_GAP * self.period)
        for deadline in deadlines:
            if deadline > last_cycle:
                due = min(due, deadline + DEADLINE_MARGIN)
        return due

    def cycle_done(self, start: float, fresh: bool, now: float) -> None:
        """A cycle that began at ``start`` ended at ``now``; ``fresh``: it sent new setpoints.
        A forced cycle or a deadline's before the refresh was due leaves the schedule as it
        stands."""
        if fresh:
            self.last_fresh_cycle = start
            self.next_refresh = now + REFRESH_AFTER_FRESH * self.period
        elif start >= self.next_refresh:
            self.next_refresh = (self.next_refresh + self.period
                                 if start - self.next_refresh < self.period
                                 else start + self.period)
