"""The output-sink interface: where the runner's thruster setpoints go besides the simulated hull.

A *sink* takes one setpoint per thruster to real hardware (a DroneCAN or VESC bus, an ArduSub
flight controller over MAVLink) while the simulated vehicle keeps running; ``SimSink`` is the
no-hardware case. An *autopilot link* is a different thing (it drives the physics): see
:mod:`marine_sim.autopilot`.

Contract (every sink):

* ``open()`` before the first ``write``; ``close()`` puts neutral on the wire first and is
  idempotent. A sink starts **disarmed**: until ``arm(True)``, ``write`` sends neutral.
* ``write(setpoints, t)`` is called by the runner at the sink's output rate with the whole
  vector (one :class:`Setpoints` for all thrusters, vehicle-file order). It never raises for a
  bus problem: errors are counted and reported by ``health()``; the sink reopens its link with
  back-off and sends neutral meanwhile.
* ``neutral()`` puts neutral/zero on the wire now (stale commands, link loss, shutdown,
  exception); the runner calls it and so does ``close()``.
* ``read()`` returns what the hardware reported, each value with its age; NaN where a
  thruster reports nothing, and NaN for a value :func:`plausible_report` refuses (the sink
  checks and counts it, once: the runner feeds what it reads to the hull unchecked).
* ``health()`` is a flat ``{key: str}`` dictionary for ``/diagnostics``; ``ok`` is False while
  the link is lost.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Setpoints:
    """One setpoint per thruster in every form a wire protocol may want (vehicle-file order).

    All come from one backward chain (wanted force -> steady propeller speed at the current
    advance speed -> motor voltage / current -> ESC pulse), so a sink only picks and scales:

    thrust [N] force on the hull along the thruster direction; speed [rev/s] steady propeller
    speed; voltage [V] motor terminal voltage; current [A] steady armature current (dc motors,
    else NaN); pwm [us] ESC pulse (ESC neutral when stopped); unit [-1, 1] normalised ESC
    output (what DroneCAN RawCommand / 8191 and PX4/ArduSub mixers speak); duty [-1, 1]
    voltage / supply voltage. ``armed`` False means every field is neutral. ``expires`` (m,)
    or None: per thruster the monotonic wall-clock time [s] (``time.monotonic``) after which
    its setpoint must be neutral on the wire, whenever the next write comes (the command
    timeout; inf or None = never).
    """

    thrust: np.ndarray
    speed: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    pwm: np.ndarray
    unit: np.ndarray
    duty: np.ndarray
    armed: bool = False
    expires: np.ndarray | None = None


@dataclass
class ThrusterReport:
    """What the hardware reported, per thruster (vehicle-file order); NaN = not reported.

    speed [rev/s] (signed, after direction reversal), current [A], voltage [V],
    temperature [K], errors (count), and ``age`` [s] of the newest report per thruster
    (inf = never) measured on the monotonic clock when :meth:`OutputSink.read` was called.
    """

    speed: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    temperature: np.ndarray
    errors: np.ndarray
    age: np.ndarray

    @classmethod
    def empty(cls, m: int) -> "ThrusterReport":
        nan = np.full(m, math.nan)
        return cls(nan.copy(), nan.copy(), nan.copy(), nan.copy(), np.zeros(m),
                   np.full(m, math.inf))


# A report beyond these is a corrupt frame or a broken sensor, not a measurement (VESC frames
# carry no CRC; a CRC-valid DroneCAN status can still carry a sensor's nonsense).
PLAUSIBLE_MARGIN = 1.5                      # x the thruster's speed / current / voltage limit
TEMPERATURE_RANGE_K = (233.15, 423.15)      # -40 .. 150 degC: outside, an ESC has shut down


@dataclass(frozen=True)
class ReportLimits:
    """Per thruster (vehicle-file order) the largest plausible |speed| [rev/s], |current| [A]
    and voltage [V] of a hardware report: PLAUSIBLE_MARGIN x the thruster's speed limit, its
    current limit and its supply (ESC supply, else the voltage limit); inf where the vehicle
    file gives none. Temperatures [K] must lie in TEMPERATURE_RANGE_K."""

    speed: np.ndarray
    current: np.ndarray
    voltage: np.ndarray

    @classmethod
    def of(cls, act) -> "ReportLimits":
        speed, current, voltage = [], [], []
        for t in act.thrusters:
            speed.append(PLAUSIBLE_MARGIN * max(t.limits.speed))
            current.append(PLAUSIBLE_MARGIN * t.limits.current)
            supply = t.esc.supply_voltage if t.esc.supply_voltage > 0 else t.limits.voltage
            voltage.append(PLAUSIBLE_MARGIN * supply)
        return cls(np.array(speed, float), np.array(current, float), np.array(voltage, float))


def plausible_report(limits: ReportLimits, i: int, **values) -> dict:
    """``values`` (speed [rev/s], current [A], voltage [V], temperature [K] of thruster ``i``)
    with each implausible one replaced by None (NaN stays NaN: not reported)."""
    bound = {"speed": limits.speed[i], "current": limits.current[i],
             "voltage": limits.voltage[i]}
    out = {}
    for name, v in values.items():
        v = float(v)
        if not math.isfinite(v):
            out[name] = math.nan
        elif name == "temperature":
            lo, hi = TEMPERATURE_RANGE_K
            out[name] = v if lo <= v <= hi else None
        elif name == "voltage":
            out[name] = v if 0.0 <= v <= bound[name] else None
        else:
            out[name] = v if abs(v) <= bound[name] else None
    return out


def stale_deadline(arrived, timeout: float):
    """The one wall-clock stale rule for what may reach a hardware wire, as its deadline: a
    command or setpoint that arrived at ``arrived`` [s, monotonic; an array or a number] is
    stale once the clock is past ``arrived + timeout``; never (inf) when timeout <= 0. The
    command buffer applies it to each command's arrival (the node's command_timeout: the
    setpoints' ``expires``), the sinks' safety core to the runner's last write (the hardware
    file's stale_timeout); both compare with :func:`stale`, neither has a copy."""
    if timeout <= 0:
        return np.full(np.shape(arrived), math.inf) if np.ndim(arrived) else math.inf
    return np.asarray(arrived, dtype=float) + timeout if np.ndim(arrived) else arrived + timeout


def stale(deadline, now: float):
    """Whether ``now`` [s, monotonic] is past ``deadline`` (:func:`stale_deadline`); an array
    of deadlines gives a mask."""
    return np.asarray(now) > deadline if np.ndim(deadline) else now > deadline


class OutputSink(ABC):
    """Base class of every output sink (see the module docstring for the contract)."""

    name: str = "sink"

    def __init__(self, thruster_names):
        self.thruster_names = tuple(thruster_names)
        self.armed = False

    @property
    def m(self) -> int:
        return len(self.thruster_names)

    def open(self, strict: bool = False) -> None:
        """Open the link (default: nothing to open). ``strict``: raise if it cannot be opened
        now, instead of retrying with back-off and reporting it in health()."""

    def arm(self, on: bool) -> None:
        """Arm (non-neutral setpoints may reach the wire) or disarm (neutral at once)."""
        self.armed = bool(on)
        if not self.armed:
            self.neutral()

    @abstractmethod
    def write(self, setpoints: Setpoints, t: float) -> None:
        """Send one setpoint per thruster (neutral while disarmed)."""

    @abstractmethod
    def neutral(self) -> None:
        """Put neutral / zero on the wire now."""

    def read(self) -> ThrusterReport:
        """What the hardware reported (default: nothing)."""
        return ThrusterReport.empty(self.m)

    def health(self) -> dict:
        """``{key: str}`` for /diagnostics; must include ``ok``."""
        return {"ok": "true"}

    def close(self) -> None:
        """Neutral on the wire, then release the link (idempotent)."""
        self.neutral()


@dataclass
class SimSink(OutputSink):
    """No hardware: the simulated hull is the only output. Counts what it was given."""

    thruster_names: tuple = ()
    writes: int = 0
    last: Setpoints | None = field(default=None, repr=False)
    name = "sim"

    def __post_init__(self):
        OutputSink.__init__(self, self.thruster_names)

    def write(self, setpoints: Setpoints, t: float) -> None:
        self.writes += 1
        self.last = setpoints

    def neutral(self) -> None:
        pass
