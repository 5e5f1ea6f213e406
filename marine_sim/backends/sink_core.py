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
  in the output path (counted), and ``CLOSE_NEUTRAL_REPEATS`` times on ``close()``; per
  thruster after its setpoint's ``expires`` (the runner's command timeout on the wall clock,
  counted in ``command_timeouts``), whatever the real-time factor and whenever the next write
  comes. The output thread wakes at the stale, link and command deadlines, so neutral is not
  late by a refresh period.
* **link loss** closes the link and reopens it with one back-off; where the far end has arming
  (an autopilot) our arm is dropped too: it may have disarmed in a failsafe, so re-arming is
  explicit. The link's states, the back-off and **an outage** (counted once, one WARN when it
  begins, one INFO when it ends) are :class:`~marine_sim.backends.link_monitor.LinkMonitor`'s.
* **write errors**: counted, neutral sent where the link still takes it, then the link is
  reopened at once (no device settling wait on a reopen); the first one of an outage is its
  WARN, the rest are counted.
* **per-thruster shaping in one unit**, the fraction of full scale: sign flip for
  ``reversed``, ``max_magnitude``, ``max_slew`` [full scale / s].
* **reports**: each thruster's speed, current, voltage and temperature is checked against the
  thruster's and supply's limits (:func:`~marine_sim.runtime.sink.plausible_report`, the one
  plausibility rule); an implausible value is dropped (NaN), counted (``implausible_<field>``)
  and never shown as truth. A thruster whose last report held an implausible value is named
  in ``implausible`` and makes ``ok`` false; it stays driven (a report still proves the ESC
  alive, and stopping a vehicle for a broken sensor is not safer than telling the operator).
* **clipping**: a channel whose setpoint asks more than its ``max_magnitude`` of full scale is
  clipped there and counted per output cycle (``clipped_<thruster>``).
* **close**: how many of the closing neutral frames went out (``close_neutral`` "k/5"), so a
  caller can say whether the last thing on the wire was neutral.
* **one set of health keys** for ``/diagnostics`` (``HEALTH_KEYS`` plus the counters and
  whatever the adapter adds).

Threads: **output** (setpoints -> guard -> adapter frame, at once on a write and refreshed
every 1/command_rate on an absolute schedule:
:class:`~marine_sim.backends.output_schedule.OutputSchedule`) and **receive** (the adapter's
``_receive``). Both are daemons and survive any exception.
"""
from __future__ import annotations

import math
import threading
import time
from collections import Counter

import numpy as np

from marine_sim.runtime.sink import (OutputSink, ReportLimits, Setpoints, ThrusterReport,
                                       plausible_report, stale, stale_deadline)
from marine_sim.backends.link_monitor import LOG, LinkMonitor
from marine_sim.backends.output_schedule import OutputSchedule
from marine_sim.backends.shaping import describe, limit_fractions, wire_fractions

CLOSE_NEUTRAL_REPEATS = 5
HEALTH_KEYS = ("ok", "link", "protocol", "armed", "neutral_reason", "disarm_reason",
               "arm_failure", "silent", "implausible", "conflict", "close_neutral", "alive",
               "last_error")


class GuardedSink(OutputSink):
    """An output sink whose safety rules live here; subclasses implement the protocol hooks
    (``_open_link``, ``_close_link``, ``_frames``, ``_transmit``, ``_receive``, optionally
    ``_last_heard``, ``_periodic``, ``_far_end_arm``, ``_before_close``, ``_extra_health``)."""

    protocol = "sink"
    far_end_arming = False     # True: the far end arms itself (an autopilot); link loss disarms
    # True: a read that raises is the adapter failing (malformed input is counted by the
    # adapter, never raised), so the link is lost and reopened, with the outage's one WARN
    read_error_loses_link = False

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
        self.monitor = LinkMonitor(hw.link_timeout, self.counters, lambda: self.protocol)
        self.neutral_reason = "disarmed"
        self.disarm_reason, self.arm_failure = "start", ""
        self.conflicts: dict = {}               # another node on our bus / id: key -> text
        self._implausible: set = set()          # slots whose last report held a wild value
        self.last_sent = -math.inf              # monotonic time of the last frame that went out
        self.close_neutral_sent = 0             # closing neutral frames that went out
        self._report = ThrusterReport.empty(self.m)
        self._seen = np.full(self.m, -math.inf)
        self.fractions = np.zeros(len(self.channels))   # last fractions on the wire
        self._stop = threading.Event()          # the output thread
        self._stop_rx = threading.Event()       # the receive thread (runs on through close)
        self._open_error: Exception | None = None
        self._threads: list[threading.Thread] = []

    # ------------------------------------------------------------------ the link's state
    @property
    def link_state(self) -> str:
        """closed | no link | waiting | reconnecting | up | lost (LinkMonitor)."""
        return self.monitor.state

    @property
    def link_open(self) -> bool:
        return self.monitor.open

    @property
    def last_error(self) -> str:
        return self.monitor.last_error

    @last_error.setter
    def last_error(self, text: str) -> None:
        self.monitor.last_error = text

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
            wild = [self.thruster_names[i] for i in sorted(self._implausible)
                    if now - self._seen[i] <= self.hw.link_timeout]
            ok = self.link_state == "up" and not (self.arm_failure or wild or self.conflicts)
            out = {"ok": str(ok).lower(),
                   "link": self.link_state, "protocol": self.protocol,
                   "armed": str(self.armed).lower(), "neutral_reason": self.neutral_reason,
                   "disarm_reason": self.disarm_reason, "arm_failure": self.arm_failure,
                   "silent": ",".join(silent), "implausible": ",".join(wild),
                   "conflict": "; ".join(self.conflicts.values()),
                   "close_neutral": f"{self.close_neutral_sent}/{CLOSE_NEUTRAL_REPEATS}",
                   "alive": str(self.alive).lower(), "last_error": self.last_error}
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
        self.close_neutral_sent = 0
        if self.link_open:
            # still armed here, so an armed-only form (ArduSub motor tests) goes to neutral too
            for _ in range(CLOSE_NEUTRAL_REPEATS):
                self.close_neutral_sent += self._send_neutral(time.monotonic())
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
        self.monitor.state = "closed"

    # ------------------------------------------------------------------ reports (adapters)
    def _merge(self, slot: int, now: float, speed=math.nan, current=math.nan,
               voltage=math.nan, temperature=math.nan, errors=math.nan) -> None:
        """One thruster's report (vehicle-file slot; speed [rev/s] after reversal): a value
        outside the thruster's limits is withheld (NaN), counted (``implausible_<field>``),
        the thruster named in ``implausible`` until a report of it is plausible again."""
        values = plausible_report(self._limits, slot, speed=speed, current=current,
                                  voltage=voltage, temperature=temperature)
        with self._state:
            r = self._report
            wild = [name for name, value in values.items() if value is None]
            for name, value in values.items():
                if value is None:
                    # withheld: the field's earlier value would read as fresh beside this age
                    getattr(r, name)[slot] = math.nan
                    self.counters[f"implausible_{name}"] += 1
                elif math.isfinite(value):
                    getattr(r, name)[slot] = value
            if wild:
                self._implausible.add(slot)
                self._incident(f"implausible_{slot}",
                               f"{self.thruster_names[slot]}: implausible {', '.join(wild)} "
                               "withheld (outside the thruster's limits)")
            elif any(math.isfinite(v) for v in values.values()):
                self._implausible.discard(slot)
            if math.isfinite(errors):
                r.errors[slot] = errors
            self._seen[slot] = now

    def _incident(self, key: str, text: str, log: bool = True) -> None:
        """``text`` is the last error, logged once until the link is up again
        (:meth:`LinkMonitor.incident`)."""
        self.monitor.incident(key, text, log)

    def _conflict(self, key: str, text: str) -> None:
        """Another node on our bus or with our identity: logged once for the sink's life as
        an ERROR (two controllers fight over the thrusters: a person must act), kept in
        health()'s ``conflict`` and ``ok`` false from then on."""
        with self._state:
            if key in self.conflicts:
                return
            self.conflicts[key] = text
        LOG.error("%s sink: %s", self.protocol, text)

    # ------------------------------------------------------------------ output thread
    def _output_loop(self) -> None:
        schedule = OutputSchedule(self.period, time.monotonic())
        while not self._stop.is_set():
            with self._cond:
                fresh = self._wait_for_cycle(schedule)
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
            schedule.cycle_done(start, fresh, time.monotonic())

    def _wait_for_cycle(self, schedule: OutputSchedule) -> bool:
        """Block (holding the condition) until a cycle is due; True if new setpoints are.
        Also due while driving: the moment the setpoints go stale, the link would time out
        or a command expires, so neutral goes out then and not a refresh period later."""
        while not self._stop.is_set():
            now = time.monotonic()
            if self._force:
                self._force = self._fresh = False
                return False
            deadlines = ()
            if self.armed and self.neutral_reason == "none":
                deadlines = (stale_deadline(self._latest_t, self.hw.stale_timeout),
                             self._last_heard() + self.hw.link_timeout,
                             self._command_deadline())
            due = schedule.due(self._fresh, deadlines, self._last_cycle)
            if now >= due:
                fresh, self._fresh = self._fresh, False
                return fresh
            self._cond.wait(due - now)
        return False

    def _command_deadline(self) -> float:
        """The next ``expires`` of a channel still driven (inf: none)."""
        sp = self._latest
        if sp is None or sp.expires is None:
            return math.inf
        e = sp.expires[self.slots][self.fractions != 0.0]
        e = e[e > self._last_cycle]
        return float(e.min()) if e.size else math.inf

    def _cycle(self, sp: Setpoints | None, sp_t: float) -> None:
        now = time.monotonic()
        dt, self._last_cycle = now - self._last_cycle, now
        if not self.link_open:
            self.neutral_reason = f"link {self.link_state}"
            if now >= self.monitor.reopen_at:
                self._try_open(now, reopen=True)
            return
        if self.link_state == "lost":
            # lost by the receive thread (a read error): neutral where the link still takes
            # it, then reopened at once; the link is up again only on a reopened link
            self.neutral_reason = "link lost"
            self._prev = np.zeros(len(self.channels))
            self._send_neutral(now)
            self._drop_link(reopen_in=0.0)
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
            self._count_clipped(f)
            fractions = limit_fractions(f, self._prev, self._max_mag, self._max_slew, dt)
            if sp.expires is not None:       # the command timeout: neutral at once, no slew
                timed_out = stale(sp.expires[self.slots], now)   # the one stale rule
                self.counters["command_timeouts"] += int(np.count_nonzero(
                    timed_out & (self.fractions != 0.0)))
                fractions[timed_out] = 0.0
                if timed_out.all():
                    self.neutral_reason = "command timeout"
        frames = self._frames(fractions, now) + self._periodic(now)
        self._prev = np.zeros(len(self.channels)) if fractions is None else fractions
        self.counters["cycles"] += 1
        if self._send_safely(frames, fractions is None, now):
            self.fractions = self._prev.copy()
            self._update_link(time.monotonic())     # a frame went out: the link may be up now
        if self.link_state == "lost":
            self._drop_link(reopen_in=self.monitor.backoff)
            self.monitor.grow_backoff()

    def _count_clipped(self, f: np.ndarray) -> None:
        """Count, per thruster, an output cycle whose setpoint asks more than the channel's
        max_magnitude (the wire gets max_magnitude; limit_fractions clips it)."""
        over = np.flatnonzero(np.abs(f) > self._max_mag * (1.0 + 1e-9))
        for k in over:
            name = self.channels[k].name
            self.counters[f"clipped_{name}"] += 1
            if f"clipped_{name}" not in self.monitor.incidents:
                self.monitor.incidents.add(f"clipped_{name}")
                LOG.info("%s sink: %s clipped: the setpoint asks %.3f of full scale, "
                         "max_magnitude %g", self.protocol, name, abs(f[k]), self._max_mag[k])

    def _neutral_reason(self, sp, sp_t, now) -> str:
        if not self.armed:
            return "disarmed"
        if sp is None or not sp.armed:
            return "no setpoints"
        if stale(stale_deadline(sp_t, self.hw.stale_timeout), now):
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
        """Transmit; on a write error: counted, neutral tried once where the link still takes
        it, the link marked lost (its WARN, once an outage) and reopened at once. True if it
        went out."""
        try:
            self._transmit(frames)
        except Exception as exc:  # noqa: BLE001 -- CanError, OSError, SerialException, ...
            self.counters["tx_errors"] += 1
            text = f"write error: {describe(exc)}"
        else:
            self.last_sent = time.monotonic()
            self.monitor.sent()
            return True
        if not neutral:
            try:
                self._transmit(self._frames(None, now))
                self.counters["neutral_after_tx_error"] += 1
                self.last_sent = time.monotonic()
            except Exception:  # noqa: BLE001 -- the link takes nothing: nothing more to do
                pass
        self.monitor.write_failed(text)
        self._lose_link(text)
        self.monitor.reopen_at_once()
        return False

    def _update_link(self, now: float) -> None:
        """Up or lost by what was heard and sent (:meth:`LinkMonitor.update`)."""
        why = self.monitor.update(now, self._last_heard())
        if why:
            self._lose_link(why)

    def _lose_link(self, why: str) -> None:
        """The link is lost (or never came up): neutral, reopen (:meth:`LinkMonitor.lose`);
        where the far end has arming, our arm is dropped. Either thread may call it (a write
        error, a read error)."""
        with self._state:
            self.monitor.lose(why, time.monotonic())
            if self.far_end_arming and self.armed:
                self.armed, self.disarm_reason = False, "link lost"

    # ------------------------------------------------------------------ link handling
    def _try_open(self, now: float, reopen: bool) -> bool:
        try:
            self._open_link(reopen)
        except Exception as exc:  # noqa: BLE001 -- OSError, CanError, ImportError, ...
            self._open_error = exc
            self.monitor.open_failed(now, describe(exc))
            return False
        self.monitor.opened(time.monotonic())
        return True

    def _drop_link(self, reopen_in: float | None = None) -> None:
        if self.monitor.closing():
            try:
                self._close_link()
            except Exception as exc:  # noqa: BLE001
                self.last_error = f"close: {describe(exc)}"
        if reopen_in is not None:
            self.monitor.reopen_at = time.monotonic() + reopen_in

    # ------------------------------------------------------------------ receive thread
    def _receive_loop(self) -> None:
        while not self._stop_rx.is_set():
            if not self.link_open:
                self._stop_rx.wait(0.01)
                continue
            generation = self.monitor.generation
            try:
                self._receive(0.05)
            except Exception as exc:  # noqa: BLE001 -- closed under us, adapter gone, ...
                if self.link_open and generation == self.monitor.generation:   # not a closed one
                    self.counters["rx_errors"] += 1
                    if self.read_error_loses_link:
                        self._lose_link(f"read error: {describe(exc)}")
                    else:
                        self._incident("rx", f"receive: {describe(exc)}",
                                       log=not self.monitor.in_outage)
                self._stop_rx.wait(0.01)
