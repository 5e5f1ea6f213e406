"""The one safety core every hardware sink runs on: each rule that keeps propellers safe, once.

A protocol adapter (:class:`~marine_sim.backends.can_sink.CanSink`,
:class:`~marine_sim.backends.mavlink_sink.MavlinkSink`) subclasses :class:`GuardedSink` and
supplies only the protocol: open / close its link, put one frame of wire fractions (or
neutral) on it, its periodic frames, and read what comes back. Everything else is here:

* **arm gate**: a sink starts disarmed; until ``arm(True)`` (and, where the far end has its own
  arming, until it has acknowledged) only neutral goes out.
* **neutral** while disarmed, without setpoints, for setpoints older than ``stale_timeout``
  (wall clock), before the far end has answered, when it has been silent for
  ``link_timeout`` (link lost), after ``neutral()`` until the next write, after any exception
  in the output path (counted), and ``CLOSE_NEUTRAL_REPEATS`` times on ``close()``. The output
  thread wakes at the stale and link deadlines, so neutral is not late by a refresh period.
* **link loss** closes the link and reopens it with one back-off (``BACKOFF_FIRST`` doubling
  to ``BACKOFF_MAX``); where the far end has arming (an autopilot) our arm is dropped too:
  it may have disarmed in a failsafe, so re-arming is explicit.
* **write errors**: counted, logged once per incident (WARN), neutral sent where the link
  still takes it, then the link is reopened at once (no device settling wait on a reopen).
* **per-thruster shaping in one unit**, the fraction of full scale: sign flip for
  ``reversed``, ``max_magnitude``, ``max_slew`` [full scale / s].
* **reports**: each thruster's speed, current, voltage and temperature is checked against the
  thruster's and supply's limits (:func:`~marine_sim.runtime.sink.plausible_report`); an
  implausible value is dropped (NaN), counted and never shown as truth.
* **one set of health keys** for ``/diagnostics`` (``HEALTH_KEYS`` plus the counters and
  whatever the adapter adds).

Threads: **output** (setpoints -> guard -> adapter frame, at once on a write and refreshed
every 1/command_rate on an absolute schedule) and **receive** (the adapter's ``_receive``).
Both are daemons and survive any exception.
"""
from __future__ import annotations

import logging
import math
import threading
import time
from collections import Counter

import numpy as np

from marine_sim.runtime.sink import (OutputSink, ReportLimits, Setpoints, ThrusterReport,
                                       plausible_report)
from marine_sim.backends.shaping import describe, limit_fractions, wire_fractions

LOG = logging.getLogger("marine_sim.backends")

CLOSE_NEUTRAL_REPEATS = 5
FRESH_MIN_GAP = 0.5            # [periods] between two cycles triggered by new setpoints
REFRESH_AFTER_FRESH = 1.5      # [periods] from a fresh send to the next refresh
BACKOFF_FIRST, BACKOFF_MAX = 0.1, 2.0   # [s] reopen back-off, every sink
HEALTH_KEYS = ("ok", "link", "protocol", "armed", "neutral_reason", "disarm_reason",
               "arm_failure", "silent", "alive", "last_error")


class GuardedSink(OutputSink):
    """An output sink whose safety rules live here; subclasses implement the protocol hooks
    (``_open_link``, ``_close_link``, ``_frames``, ``_transmit``, ``_receive``, optionally
    ``_last_heard``, ``_periodic``, ``_far_end_arm``, ``_before_close``, ``_extra_health``)."""

    protocol = "sink"
    far_end_arming = False     # True: the far end arms itself (an autopilot); link loss disarms

    def __init__(self, hw, vehicle, channels):
        super().__init__(vehicle.actuators.thruster_names)
        self.hw = hw
        self.channels = tuple(channels)
        self.slots = [self.thruster_names.index(ch.name) for ch in self.channels]
        self._max_mag = np.array([ch.max_magnitude for ch in self.channels])
        self._max_slew = np.array([ch.max_slew for ch in self.channels])
        self._limits = ReportLimits.of(vehicle.actuators)
        self.period = 1.0 / hw.command_rate
        self._cond = threading.Condition()
        self._state = threading.RLock()            # arm state, report, counters
        self._latest: Setpoints | None = None
        self._latest_t = -math.inf
        self._fresh = self._force = False
        self._prev = np.zeros(len(self.channels))
        self._last_cycle = -math.inf
        self.counters: Counter = Counter()
        self.last_error = ""
        self.neutral_reason = "disarmed"
        self.disarm_reason, self.arm_failure = "start", ""
        self._incidents: set = set()
        self._report = ThrusterReport.empty(self.m)
        self._seen = np.full(self.m, -math.inf)
        self.fractions = np.zeros(len(self.channels))   # last fractions on the wire
        self.link_open = False
        self._generation = 0                    # +1 on every open and close of the link
        self._opened_at = -math.inf
        self._reopen_at = 0.0
        self._backoff = BACKOFF_FIRST
        self.link_state = "closed"
        self._stop = threading.Event()          # the output thread
        self._stop_rx = threading.Event()       # the receive thread (runs on through close)
        self._open_error: Exception | None = None
        self._threads: list[threading.Thread] = []

    # ------------------------------------------------------------------ adapter hooks
    def _open_link(self, reopen: bool) -> None:
        """Open the link (``reopen``: after a loss; skip any settling wait). Raise on failure."""
        raise NotImplementedError

    def _close_link(self) -> None:
        """Release the link (never raises)."""
        raise NotImplementedError

    def _frames(self, fractions: np.ndarray | None, now: float) -> list:
        """The frames of one output: per channel the fraction of full scale, or neutral when
        ``fractions`` is None. Encoding only; an exception here is ours (counted, neutral)."""
        raise NotImplementedError

    def _transmit(self, frames: list) -> None:
        """Put ``frames`` on the wire. Raise on a write error."""
        raise NotImplementedError

    def _receive(self, timeout: float) -> None:
        """Read what arrived (block at most ``timeout`` s); ESC reports go to ``_merge``, what
        proves the far end alive to ``_last_heard``. Must not raise for malformed input (count
        it)."""
        raise NotImplementedError

    def _last_heard(self) -> float:
        """Monotonic time of the oldest report the link needs (every ESC; the heartbeat)."""
        return float(np.min(self._seen[self.slots])) if self.slots else -math.inf

    def _periodic(self, now: float) -> list:
        """Protocol frames due now whatever the setpoints (node status, heartbeat)."""
        return []

    def _far_end_arm(self, on: bool) -> str:
        """Arm or disarm the far end; '' when done, else why not."""
        return ""

    def _before_close(self) -> None:
        """Last words on the link after the closing neutral (e.g. an acknowledged disarm)."""

    def _extra_health(self) -> dict:
        return {}

    # ------------------------------------------------------------------ public contract
    def open(self, strict: bool = False) -> None:
        """Open the link and start the threads. ``strict``: raise if the first open fails
        (otherwise it is retried with back-off and reported by health())."""
        if self._threads:
            return
        self._stop.clear()
        self._stop_rx.clear()
        if not self._try_open(time.monotonic(), reopen=False) and strict:
            raise self._open_error
        for target, name in ((self._output_loop, "out"), (self._receive_loop, "rx")):
            t = threading.Thread(target=target, name=f"{self.protocol}-sink-{name}",
                                 daemon=True)
            t.start()
            self._threads.append(t)

    def write(self, setpoints: Setpoints, t: float) -> None:
        with self._cond:
            self._latest, self._latest_t = setpoints, time.monotonic()
            self._fresh = True
            self._cond.notify()

    def neutral(self) -> None:
        with self._cond:
            self._latest, self._latest_t = None, -math.inf
            self._force = True
            self._cond.notify()

    def arm(self, on: bool) -> None:
        """Arm (the far end too, where it has arming: failure in ``arm_failure``) or disarm
        (neutral at once, then the far end)."""
        if not on:
            with self._state:
                self.armed, self.disarm_reason, self.arm_failure = False, "arm(False)", ""
            self.neutral()
            if self.far_end_arming and self.link_open:
                self._far_end_arm(False)
            return
        if self.far_end_arming and self.link_state != "up":
            self.arm_failure = "link not up"
            return
        failure = self._far_end_arm(True)
        with self._state:
            self.arm_failure = failure
            if not failure:
                self.armed, self.disarm_reason = True, ""
                self._prev[:] = 0.0

    def drop_arm(self, reason: str) -> None:
        """Disarm on our side because the far end or the link says so (neutral at once)."""
        with self._state:
            if self.armed:
                self.armed, self.disarm_reason = False, reason
        self.neutral()

    def read(self) -> ThrusterReport:
        now = time.monotonic()
        with self._state:
            r = self._report
            return ThrusterReport(r.speed.copy(), r.current.copy(), r.voltage.copy(),
                                  r.temperature.copy(), r.errors.copy(), now - self._seen)

    def health(self) -> dict:
        now = time.monotonic()
        with self._state:
            silent = [ch.name for ch, i in zip(self.channels, self.slots)
                      if now - self._seen[i] > self.hw.link_timeout]
            out = {"ok": str(self.link_state == "up" and not self.arm_failure).lower(),
                   "link": self.link_state, "protocol": self.protocol,
                   "armed": str(self.armed).lower(), "neutral_reason": self.neutral_reason,
                   "disarm_reason": self.disarm_reason, "arm_failure": self.arm_failure,
                   "silent": ",".join(silent), "alive": str(self.alive).lower(),
                   "last_error": self.last_error}
            out.update({k: str(v) for k, v in sorted(self.counters.items())})
            out.update(self._extra_health())
        return out

    @property
    def alive(self) -> bool:
        return bool(self._threads) and all(t.is_alive() for t in self._threads)

    def close(self) -> None:
        """Stop the output, neutral CLOSE_NEUTRAL_REPEATS times, the adapter's last words
        (e.g. an acknowledged disarm), then release the link (idempotent)."""
        if not self._threads and not self.link_open:
            return
        self._stop.set()
        with self._cond:
            self._cond.notify()
        out = [t for t in self._threads if t.name.endswith("-out")]
        for t in out:
            t.join(timeout=2.0)
        if self.link_open:
            # still armed here, so an armed-only form (ArduSub motor tests) goes to neutral too
            for _ in range(CLOSE_NEUTRAL_REPEATS):
                self._send_neutral(time.monotonic())
                time.sleep(min(self.period, 0.005))
        with self._state:
            self.armed, self.disarm_reason = False, "close"
        if self.link_open:
            try:
                self._before_close()
            except Exception as exc:  # noqa: BLE001 -- closing must finish
                self._incident("close", f"closing: {describe(exc)}")
        self._stop_rx.set()
        for t in self._threads:
            t.join(timeout=2.0)
        self._threads = []
        self._drop_link()
        self.link_state = "closed"

    # ------------------------------------------------------------------ reports (adapters)
    def _merge(self, slot: int, now: float, speed=math.nan, current=math.nan,
               voltage=math.nan, temperature=math.nan, errors=math.nan) -> None:
        """One thruster's report (vehicle-file slot; speed [rev/s] after reversal): values
        outside the thruster's limits are dropped and counted (``implausible_<field>``)."""
        values = plausible_report(self._limits, slot, speed=speed, current=current,
                                  voltage=voltage, temperature=temperature)
        with self._state:
            r = self._report
            for name, value in values.items():
                if value is None:
                    self.counters[f"implausible_{name}"] += 1
                    self._incident(f"implausible_{name}_{slot}",
                                   f"{self.thruster_names[slot]}: implausible {name} report "
                                   "dropped (outside the thruster's limits)")
                elif math.isfinite(value):
                    getattr(r, name)[slot] = value
            if math.isfinite(errors):
                r.errors[slot] = errors
            self._seen[slot] = now

    def _incident(self, key: str, text: str, cause: bool = True) -> None:
        """Log ``text`` once (WARN) until the link is up again; ``cause``: it is also the last
        error (a consequence, like the link loss a write error brings, is not)."""
        if cause:
            self.last_error = text
        if key not in self._incidents:
            self._incidents.add(key)
            LOG.warning("%s sink: %s", self.protocol, text)

    # ------------------------------------------------------------------ output thread
    def _output_loop(self) -> None:
        next_refresh = time.monotonic()
        last_fresh_cycle = -math.inf
        while not self._stop.is_set():
            with self._cond:
                fresh = self._wait_for_cycle(next_refresh, last_fresh_cycle)
                sp, sp_t = self._latest, self._latest_t
            start = time.monotonic()
            if self._stop.is_set():
                break
            try:
                self._cycle(sp, sp_t)
            except Exception as exc:  # noqa: BLE001 -- the thread must survive anything
                with self._state:
                    self.counters["exceptions"] += 1
                    self.neutral_reason = "exception"
                    if self.far_end_arming:
                        self.armed, self.disarm_reason = False, f"exception: {exc}"
                self._incident("exception", f"output: {describe(exc)}")
                self._prev[:] = 0.0
                self._send_neutral(time.monotonic())
            if fresh:
                last_fresh_cycle = now = time.monotonic()
                next_refresh = now + REFRESH_AFTER_FRESH * self.period
            elif start >= next_refresh:
                # an absolute schedule, so the time a cycle takes (or waits for the CPU) does
                # not lower the rate the far end sees; re-based, not caught up in a burst,
                # once it is a whole period behind
                next_refresh = (next_refresh + self.period if start - next_refresh < self.period
                                else start + self.period)
            # else a forced neutral() or a deadline before the refresh was due: schedule stands

    def _wait_for_cycle(self, next_refresh: float, last_fresh_cycle: float) -> bool:
        """Block (holding the condition) until a cycle is due; True if new setpoints are.
        Also due: the moment the setpoints go stale or the link would time out, so neutral
        goes out then and not a refresh period later."""
        while not self._stop.is_set():
            now = time.monotonic()
            if self._force:
                self._force = self._fresh = False
                return False
            due = next_refresh
            if self._fresh:
                due = min(due, last_fresh_cycle + FRESH_MIN_GAP * self.period)
            if self.armed and self.neutral_reason == "none":
                for deadline in (self._latest_t + self.hw.stale_timeout,
                                 self._last_heard() + self.hw.link_timeout):
                    if deadline > self._last_cycle:
                        due = min(due, deadline + 1e-4)
            if now >= due:
                fresh, self._fresh = self._fresh, False
                return fresh
            self._cond.wait(due - now)
        return False

    def _cycle(self, sp: Setpoints | None, sp_t: float) -> None:
        now = time.monotonic()
        dt, self._last_cycle = now - self._last_cycle, now
        if not self.link_open:
            self.neutral_reason = f"link {self.link_state}"
            if now >= self._reopen_at:
                self._try_open(now, reopen=True)
            return
        self._update_link(now)
        reason = self._neutral_reason(sp, sp_t, now)
        self.neutral_reason = reason or "none"
        fractions = None
        if not reason:
            f = wire_fractions(sp, self.channels, self.slots)
            bad = ~np.isfinite(f)
            if bad.any():          # this form is not available for that thruster: stop it
                self.counters["nan_setpoints"] += int(bad.sum())
                f[bad] = 0.0
            fractions = limit_fractions(f, self._prev, self._max_mag, self._max_slew, dt)
        frames = self._frames(fractions, now) + self._periodic(now)
        self._prev = np.zeros(len(self.channels)) if fractions is None else fractions
        self.counters["cycles"] += 1
        if self._send_safely(frames, fractions is None, now):
            self.fractions = self._prev.copy()
        if self.link_state == "lost":
            self._drop_link(reopen_in=self._backoff)
            self._backoff = min(max(BACKOFF_FIRST, 2 * self._backoff), BACKOFF_MAX)

    def _neutral_reason(self, sp, sp_t, now) -> str:
        if not self.armed:
            return "disarmed"
        if sp is None or not sp.armed:
            return "no setpoints"
        if now - sp_t > self.hw.stale_timeout:
            return "stale"
        if self.link_state != "up":
            return f"link {self.link_state}"
        return ""

    def _send_neutral(self, now: float) -> bool:
        """Neutral frames on the wire (never raises: an encoding failure is counted)."""
        try:
            frames = self._frames(None, now)
        except Exception as exc:  # noqa: BLE001
            self.counters["exceptions"] += 1
            self._incident("neutral", f"neutral: {describe(exc)}")
            return False
        return self._send_safely(frames, True, now)

    def _send_safely(self, frames: list, neutral: bool, now: float) -> bool:
        """Transmit; on a write error: counted, logged once, neutral tried once where the link
        still takes it, the link marked lost and reopened at once. True if it went out."""
        try:
            self._transmit(frames)
            return True
        except Exception as exc:  # noqa: BLE001 -- CanError, OSError, SerialException, ...
            self.counters["tx_errors"] += 1
            self._incident("tx", f"send: {describe(exc)}")
        if not neutral:
            try:
                self._transmit(self._frames(None, now))
                self.counters["neutral_after_tx_error"] += 1
            except Exception:  # noqa: BLE001 -- the link takes nothing: nothing more to do
                pass
        if self.link_state in ("up", "waiting", "reconnecting"):
            self._lose_link("write error")
        self._backoff = 0.0             # a write error is not the far end gone: reopen now
        return False

    def _update_link(self, now: float) -> None:
        if now - self._last_heard() <= self.hw.link_timeout:
            if self.link_state != "up":
                self._backoff = BACKOFF_FIRST
                self._incidents.clear()
                if self.link_state in ("lost", "reconnecting"):
                    LOG.warning("%s sink: link up again", self.protocol)
            self.link_state = "up"
        elif now - self._opened_at <= self.hw.link_timeout \
                and self.link_state in ("waiting", "reconnecting"):
            pass                   # just opened: give the far end link_timeout to answer
        elif self.link_state != "lost":
            self._lose_link("silent")

    def _lose_link(self, why: str) -> None:
        if self.link_state in ("up", "waiting", "reconnecting"):
            self.counters["link_losses"] += 1
            self._incident("link", f"link lost ({why}): neutral, reopening",
                           cause=why == "silent")
        self.link_state = "lost"
        if self.far_end_arming:
            with self._state:
                if self.armed:
                    self.armed, self.disarm_reason = False, "link lost"

    # ------------------------------------------------------------------ link handling
    def _try_open(self, now: float, reopen: bool) -> bool:
        try:
            self._open_link(reopen)
        except Exception as exc:  # noqa: BLE001 -- OSError, CanError, ImportError, ...
            self._open_error = exc
            self.counters["open_errors"] += 1
            self._incident("open", f"open: {describe(exc)}")
            self.link_state = "no link"
            self._reopen_at = now + self._backoff
            self._backoff = min(max(BACKOFF_FIRST, 2 * self._backoff), BACKOFF_MAX)
            return False
        self.counters["opens"] += 1
        self._opened_at = time.monotonic()
        self._generation += 1
        self.link_open = True
        self.link_state = "reconnecting" if self.counters["opens"] > 1 else "waiting"
        return True

    def _drop_link(self, reopen_in: float | None = None) -> None:
        if self.link_open:
            self.link_open = False
            self._generation += 1
            try:
                self._close_link()
            except Exception as exc:  # noqa: BLE001
                self.last_error = f"close: {describe(exc)}"
        if reopen_in is not None:
            self._reopen_at = time.monotonic() + reopen_in

    # ------------------------------------------------------------------ receive thread
    def _receive_loop(self) -> None:
        while not self._stop_rx.is_set():
            if not self.link_open:
                self._stop_rx.wait(0.01)
                continue
            generation = self._generation
            try:
                self._receive(0.05)
            except Exception as exc:  # noqa: BLE001 -- closed under us, adapter gone, ...
                if self.link_open and generation == self._generation:   # not a closed one
                    self.counters["rx_errors"] += 1
                    self._incident("rx", f"receive: {describe(exc)}")
                self._stop_rx.wait(0.01)
