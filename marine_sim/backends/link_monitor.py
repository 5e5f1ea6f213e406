"""The state machine of a hardware sink's link, without I/O or threads: its state, the reopen
back-off and its outages (:class:`~marine_sim.backends.sink_core.GuardedSink` runs it and does
the I/O; the caller holds the sink's lock where two threads may move it).

States (``state``): ``closed`` (never opened, or closed), ``no link`` (an open failed: reopen at
``reopen_at``), ``waiting`` (the first open, the far end not heard yet), ``reconnecting`` (a
reopen, likewise), ``up``, ``lost``. The link is **up** while the far end was heard within
``link_timeout``, once a frame has gone out since the last (re)open; a fresh open gets
``link_timeout`` for the far end to answer; then it is lost.

**An outage** runs from the link leaving "up" (or never coming up) to the link being up again:
counted once in ``link_losses`` when the link had been up, one WARN says why it began (every
later incident of it is only the last error), one INFO line when it ends says how long it
lasted and how many sends and opens failed meanwhile. The reopen back-off starts at
``BACKOFF_FIRST`` and doubles to ``BACKOFF_MAX`` [s]; a write error reopens at once.
"""
from __future__ import annotations

import logging
import math
from collections import Counter
from typing import Callable

LOG = logging.getLogger("marine_sim.backends")

BACKOFF_FIRST, BACKOFF_MAX = 0.1, 2.0   # [s] reopen back-off, every sink


class LinkMonitor:
    """``LinkMonitor(link_timeout [s], counters, label)``: ``label()`` names the sink in the
    log lines; ``counters`` is the sink's (``opens``, ``open_errors``, ``link_losses``).
    Times are monotonic seconds, given by the caller."""

    def __init__(self, link_timeout: float, counters: Counter, label: Callable[[], str]):
        self.link_timeout = link_timeout
        self.counters = counters
        self._label = label
        self.state = "closed"
        self.open = False
        self.generation = 0                 # +1 on every open and close of the link
        self.opened_at = -math.inf
        self.reopen_at = 0.0
        self.backoff = BACKOFF_FIRST
        self.sent_since_open = False        # a frame went out since the last (re)open
        self.outage_since: float | None = None   # start of the outage in progress
        self.outage_failed: Counter = Counter()  # sends / opens failed during it
        self.incidents: set = set()         # keys logged once until the link is up again
        self.last_error = ""

    @property
    def in_outage(self) -> bool:
        return self.outage_since is not None

    def incident(self, key: str, text: str, log: bool = True) -> None:
        """``text`` is the last error; logged once (WARN) until the link is up again, and not
        at all when ``log`` is False (it belongs to an outage whose WARN has been given)."""
        self.last_error = text
        if key not in self.incidents:
            self.incidents.add(key)
            if log:
                LOG.warning("%s sink: %s", self._label(), text)

    # ------------------------------------------------------------------ opening, closing
    def opened(self, now: float) -> None:
        """The link opened at ``now``: waiting for the far end (reconnecting after the first)."""
        self.counters["opens"] += 1
        self.opened_at = now
        self.generation += 1
        self.sent_since_open = False
        self.open = True
        self.state = "reconnecting" if self.counters["opens"] > 1 else "waiting"

    def open_failed(self, now: float, text: str) -> None:
        """An open failed at ``now`` (``text`` says why): retried after the back-off, which
        grows; during an outage counted with it (its WARN given)."""
        self.counters["open_errors"] += 1
        if self.outage_since is not None:
            self.outage_failed["opens"] += 1
        self.incident("open", f"open: {text}", log=self.outage_since is None)
        self.state = "no link"
        self.reopen_at = now + self.backoff
        self.grow_backoff()

    def grow_backoff(self) -> None:
        self.backoff = min(max(BACKOFF_FIRST, 2 * self.backoff), BACKOFF_MAX)

    def closing(self) -> bool:
        """The link is being released: True if it was open (the caller closes it)."""
        if not self.open:
            return False
        self.open = False
        self.generation += 1
        return True

    # ------------------------------------------------------------------ up and lost
    def sent(self) -> None:
        """A frame went out on the link."""
        self.sent_since_open = True

    def update(self, now: float, last_heard: float) -> str:
        """Up while the far end was heard within link_timeout (``last_heard``), once a frame
        has gone out since the last (re)open. Returns why the link is lost now ('' while it
        is not): the caller then calls :meth:`lose` (under its lock, with what else a loss
        does)."""
        if now - last_heard <= self.link_timeout:
            if self.state != "up" and self.sent_since_open:
                self.backoff = BACKOFF_FIRST
                self.incidents.clear()
                self._end_outage(now)
                self.state = "up"
        elif now - self.opened_at <= self.link_timeout \
                and self.state in ("waiting", "reconnecting"):
            pass                   # just opened: give the far end link_timeout to answer
        elif self.state != "lost":
            return "silent: nothing heard for link_timeout"
        return ""

    def lose(self, why: str, now: float) -> None:
        """The link is lost (or never came up) at ``now``. The first loss of an outage is
        counted (``link_losses``, when the link was up) and is its one WARN."""
        if self.outage_since is None:
            self.outage_since = now
            self.outage_failed.clear()
            if self.state == "up":
                self.counters["link_losses"] += 1
                self.incident("link", f"link lost ({why}): neutral, reopening")
            else:
                self.incident("link", f"link not up ({why}): neutral, retrying")
        else:
            self.last_error = f"link down ({why})"
        self.state = "lost"
        self.sent_since_open = False

    def write_failed(self, text: str) -> None:
        """A write error (``text``): during an outage counted with it. The caller then loses
        the link and reopens it at once (:meth:`reopen_at_once`)."""
        if self.outage_since is not None:
            self.outage_failed["sends"] += 1
            self.incident("tx", text, log=False)

    def reopen_at_once(self) -> None:
        """No back-off before the next open (a write error is not the far end gone)."""
        self.backoff = 0.0

    def _end_outage(self, now: float) -> None:
        if self.outage_since is None:
            return
        failed, self.outage_failed = self.outage_failed, Counter()
        LOG.info("%s sink: link up again after %.3f s (%d more sends and %d opens failed "
                 "meanwhile)", self._label(), now - self.outage_since, failed["sends"],
                 failed["opens"])
        self.outage_since = None
