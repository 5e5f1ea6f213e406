"""The ROS-free runner: one vehicle's physics, sensors, commands, pacing and lockstep.

Time is t = k / rate (k the physics step counter, monotonic across ``reset``). Between events
(a sensor, /clock, diagnostics, a sink update or a lockstep boundary: each ``every`` physics
steps) the simulator is advanced in one in-kernel call of n steps; at each event the runner
samples the due sensors and calls every hook with a :class:`Tick`. Commands come in from any
thread through :meth:`Runner.submit_thrusters` / ``submit_fins`` / ``submit_wrench`` (validated;
a problem comes back as text and the previous command stays until it times out) and are
applied at step boundaries.

Pacing: ``real_time_factor`` r > 0 runs step k at wall time t0 + k/(rate r) (absolute schedule,
no drift); r = 0 runs as fast as possible.

Lockstep (``lockstep_every`` > 0), the rule: the runner waits before time starts and at every
lockstep boundary t_k. A period ends, and the next one starts, only when the controller's
*reply for t_k* has arrived: one message on every input named in ``lockstep_inputs`` (or on
any input when it is empty) received after t_k was published, and, for a stamped input
(``cmd_wrench``), stamped exactly t_k; a stamped message for another period is not applied
at all (counted in ``late_replies``). Commands are taken into the physics only at that
release, so extra or early messages never buy extra steps and never land mid-period. Before
time starts the t = 0 outputs are repeated every ``START_REPEAT`` wall seconds (marked
``repeat``, not to be recorded) until the first reply; later waits are bounded by
``lockstep_timeout`` (counted).
"""
from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Callable, Mapping

import numpy as np

from marine_sim.constants import GRAVITY, WATER_DENSITY
from marine_sim.runtime.commands import check_wrench, saturated_thrusters
from marine_sim.runtime.intake import CommandIntake
from marine_sim.runtime.setpoints import setpoints_for_commands
from marine_sim.runtime.sink import SimSink
from marine_sim.core.environment import Environment, SeaOverride
from marine_sim.core.restoring import rest_depth
from marine_sim.core.seabed import Seabed
from marine_sim.core.simulator import Simulator
from marine_sim.runtime.pacing import LockstepGate, PacedLoop
from marine_sim.sensors.suite import NAV_SENSORS, SensorSuite

START_REPEAT = 0.5      # s (wall) between repeats of the t = 0 outputs while waiting to start


@dataclass(frozen=True)
class RunnerConfig:
    """rate [Hz] physics steps; integration_step [s] (<= 1/rate); command_mode (a name of
    :mod:`marine_sim.actuators.modes`); command_timeout [s sim] (0 = never; what goes to a sink's
    wire also times out after as many wall seconds); real_time_factor
    (0 = as fast as possible); events {name: every n steps}; lockstep_every [steps] (0 = off);
    lockstep_timeout [s wall]; lockstep_inputs (input names); duration [s sim] (0 = forever);
    initial_pose (N, E, D [m], roll, pitch, yaw [rad]; D NaN = the rest depth,
    :func:`~marine_sim.core.restoring.rest_depth`); current (N, E, D) [m/s]; seed (None =
    random); seabed_depth [m] (NED z of the seabed at the origin, inf = none), seabed_slope
    (dz/dnorth, dz/deast), seabed_friction [1/s] (:class:`~marine_sim.core.seabed.Seabed`);
    sensors {sensor: {key: value}} (marine_sim.sensors.config fields); sea (None = the vehicle
    file's waves, wind and current variation, else a
    :class:`~marine_sim.core.environment.SeaOverride` in their place)."""

    rate: float
    integration_step: float
    command_mode: str = "thrust"
    command_timeout: float = 0.5
    real_time_factor: float = 1.0
    events: Mapping[str, int] = field(default_factory=dict)
    lockstep_every: int = 0
    lockstep_timeout: float = 1.0
    lockstep_inputs: tuple = ()
    duration: float = 0.0
    initial_pose: tuple = (0.0, 0.0, math.nan, 0.0, 0.0, 0.0)
    current: tuple = (0.0, 0.0, 0.0)
    water_density: float = WATER_DENSITY
    gravity: float = GRAVITY
    seed: int | None = None
    seabed_depth: float = math.inf
    seabed_slope: tuple = (0.0, 0.0)
    seabed_friction: float = 1.0
    sensors: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    sea: SeaOverride | None = None


@dataclass
class Tick:
    """What a hook sees at an event: step k, sim time t [s], the due event names, the samples
    of the due sensors ({name: sample}, and ``state``: the VehicleState), ``repeat`` True for a
    repeated t = 0 publication while waiting for a lockstep controller."""

    k: int
    t: float
    due: frozenset
    samples: dict
    repeat: bool = False


class Runner(PacedLoop):
    """One vehicle: ``Runner(vehicle, cfg, sink=None)``; ``add_hook(f)``; ``run()``.

    ``clock`` () -> s is the wall clock that times commands out on a sink's wire (monotonic;
    pacing keeps its own)."""

    def __init__(self, vehicle, cfg: RunnerConfig, sink=None, clock=time.monotonic):
        super().__init__(1.0 / cfg.rate, cfg.real_time_factor)
        self.vehicle, self.cfg = vehicle, cfg
        act = vehicle.actuators
        self.act = act
        # the vehicle file's sea (waves, wind, current variation and profile, disturbance,
        # air density) under the run's water density, gravity, mean current and seabed
        env = replace(getattr(vehicle, "environment", None) or Environment(),
                      water_density=cfg.water_density, gravity=cfg.gravity,
                      current_ned=cfg.current,
                      seabed=Seabed(cfg.seabed_depth, *cfg.seabed_slope,
                                    friction=cfg.seabed_friction))
        if cfg.sea is not None:
            env = replace(env, waves=cfg.sea.waves, wind=cfg.sea.wind,
                          current_variation=cfg.sea.current_variation)
        self.sim = Simulator(vehicle, environment=env, integration_step=cfg.integration_step,
                             seed=cfg.seed)
        if act.n_thrusters:
            self.sim.set_thruster_commands(np.zeros(act.n_thrusters), cfg.command_mode)
        pose = list(cfg.initial_pose)
        if math.isnan(pose[2]):   # NaN depth: where the vehicle can be at rest
            pose[2] = rest_depth(vehicle.hull, cfg.gravity, cfg.water_density)
        self._initial = dict(position=tuple(pose[:3]), euler=tuple(pose[3:]))
        self.sim.reset(**self._initial)
        self.sensors = SensorSuite(vehicle.sensor_config, cfg.sensors, cfg.events, cfg.rate,
                                   cfg.seed, cfg.water_density, cfg.gravity)
        self.inputs = CommandIntake(act, cfg.command_mode, cfg.water_density, clock,
                                    self.sim.advance_speeds)
        self.allocator = self.inputs.allocator
        self.sink = sink if sink is not None else SimSink(act.thruster_names)
        self.gate = LockstepGate(cfg.lockstep_inputs) if cfg.lockstep_every else None
        self.hooks: list = []
        self._next_expiry = math.inf
        self.command_timeout = cfg.command_timeout
        self.lockstep_timeouts = 0
        self.wall_timeouts = 0            # sink updates that sent neutral for a wall-stale command
        self.late_replies = 0             # stamped lockstep replies for another period
        self.measured_max_age = 0.5       # s: a hardware speed report older than this is unused
        self.report = self.sink.read()
        self.speed_gap = np.full(act.n_thrusters, math.nan)   # model - measured [rev/s]
        self.applied_thrusters = self.inputs.thrusters.neutral.copy()
        self.applied_wrench = np.zeros(6)
        self._surge = 0.0
        # a navigation sensor the vehicle does not carry is never scheduled
        self._every = {n: int(e) for n, e in cfg.events.items()
                       if e > 0 and (n not in NAV_SENSORS or n in self.sensors.present)}
        if self.gate is not None:
            self._every["lockstep"] = cfg.lockstep_every
        self._ext_k, self._ext_dt = 0, None     # the outside clock's count (external_step)

    # ------------------------------------------------------------------------ inputs
    def submit_thrusters(self, values, index: int | None = None, source: str = "thrusters",
                         stamp_ns: int | None = None,
                         received: float | None = None) -> str | None:
        """All thruster commands (or entry ``index``) in the command mode's unit; the problem
        text (counted) when refused. Counts toward the lockstep reply. ``received`` [s, the
        runner's wall clock]: when the command reached this process, if it waited in a queue
        (None: now): the wire's command timeout runs from then."""
        return self._arrive(source, stamp_ns,
                            self.inputs.take_thrusters(values, index, self.t, source, received))

    def submit_fins(self, values, index: int | None = None, source: str = "fins",
                    stamp_ns: int | None = None, received: float | None = None) -> str | None:
        """All fin deflections (or entry ``index``) [rad]; as submit_thrusters."""
        return self._arrive(source, stamp_ns,
                            self.inputs.take_fins(values, index, self.t, source, received))

    def submit_wrench(self, tau_frd, source: str = "wrench", stamp_ns: int | None = None,
                      received: float | None = None) -> str | None:
        """Body wrench FRD [N, N m] through the allocator at the current surge speed;
        ``received`` as submit_thrusters."""
        tau, problem = check_wrench(tau_frd)
        if problem is not None:
            return self.count_rejected(source, problem)
        if self.gate is not None and stamp_ns is not None and not self.gate.awaits(stamp_ns):
            self.late_replies += 1      # a reply for another lockstep period: not applied
            return None
        return self._arrive(source, stamp_ns,
                            self.inputs.take_wrench(tau, self.t, self._surge, source, received))

    def count_rejected(self, source: str, problem: str | None) -> str | None:
        """Count ``problem`` (if any) against input ``source``; returns it."""
        return self.inputs.count_rejected(source, problem)

    @property
    def rejected(self) -> dict:
        """Input name -> refused messages."""
        return self.inputs.rejected

    def _arrive(self, source, stamp_ns, problem: str | None) -> str | None:
        if problem is None and self.gate is not None:
            self.gate.arrive(source, stamp_ns)
        return problem

    def command_ages(self) -> dict:
        """Sim seconds since each command source last gave a valid command (inf = never)."""
        return self.inputs.ages(self.t)

    def commands_timed_out(self, ages: dict | None = None) -> bool:
        """True when commands were given but none is live any more (the actuators went to
        neutral on the timeout); an old source beside a live one does not count."""
        given = [a for a in (ages or self.command_ages()).values() if math.isfinite(a)]
        return self.command_timeout > 0 and bool(given) and min(given) > self.command_timeout

    # ------------------------------------------------------------------------ control
    def add_hook(self, hook: Callable[[Tick], None]) -> None:
        self.hooks.append(hook)

    @property
    def start_pose(self) -> tuple:
        """(position NED [m], euler roll, pitch, yaw [rad]) the vehicle starts and resets at."""
        return tuple(self._initial["position"]), tuple(self._initial["euler"])

    def _wake(self):
        if self.gate is not None:
            self.gate.wake()

    # ------------------------------------------------------------------------ stepping
    def _apply_commands(self, force: bool = False) -> None:
        if not (force or self.inputs.dirty or self.t >= self._next_expiry):
            return
        thr, fin, wr, self._next_expiry = self.inputs.effective(self.t, self.command_timeout)
        if self.act.n_thrusters:
            self.sim.set_thruster_commands(thr)
        if self.act.n_fins:
            self.sim.set_fin_commands(fin)
        self.sim.set_body_wrench(wr)
        self.applied_thrusters, self.applied_wrench = thr, wr

    def _steps_to_next_event(self) -> int:
        k = self.k
        n = min((e - k % e for e in self._every.values()), default=1)
        if math.isfinite(self._next_expiry) and self.gate is None:
            n = min(n, max(1, math.ceil((self._next_expiry - self.t) * self.cfg.rate - 1e-9)))
        return max(1, n)

    def _run_due_events(self) -> Tick:
        """Run the events whose period divides the step count now (:meth:`_run_events`)."""
        k = self.k
        return self._run_events(frozenset(n for n, e in self._every.items() if k % e == 0))

    def _run_events(self, due, taken=None) -> Tick:
        """The one event path: sample the due sensors (``taken``: samples already drawn at
        this instant), update the sink, call the hooks."""
        samples = self.sensors.sample(due, self.sim, taken) if due else {}
        if "state" in samples:
            self._surge = float(samples["state"].nu[0])
            self.inputs.note_state(samples["state"])   # sets the thrust limits of what comes in
        if "sink" in due:
            self._update_sink(samples)
        tick = Tick(self.k, self.t, due, samples)
        for hook in self.hooks:
            hook(tick)
        return tick

    def _update_sink(self, samples) -> None:
        """Setpoints of the applied commands to the sink; where the hardware reports a fresh
        propeller speed, the model takes it instead of its own motor state (and the gap
        model - measured is kept for diagnostics)."""
        st = samples["state"]          # a "sink" event always samples the state
        # the hull keeps its deterministic sim-time command; the wire also times out in wall time
        cmds, neutralised, deadline = self.inputs.for_the_wire(self.applied_thrusters,
                                                               self.command_timeout)
        self.wall_timeouts += neutralised
        sp = setpoints_for_commands(self.act, cmds, self.cfg.command_mode,
                                    self.sim.advance_speeds(st), self.cfg.water_density,
                                    armed=self.sink.armed, expires=deadline)
        self.sink.write(sp, self.t)
        rep = self.sink.read()
        self.report = rep
        # the sink has checked every report (runtime.sink.plausible_report, counted there):
        # a value beyond what the propeller can turn reads NaN and never reaches the hull
        fresh = np.isfinite(rep.speed) & (rep.age <= self.measured_max_age)
        if fresh.any():
            self.speed_gap = np.where(fresh, st.propeller_speed - rep.speed, math.nan)
            self.sim.set_propeller_speeds(rep.speed, fresh)

    def saturated(self, state=None) -> list:
        """Thrusters at a limit of what they can give (diagnostics), at ``state`` (default:
        now)."""
        if not self.act.n_thrusters:
            return []
        return saturated_thrusters(self.act, self.applied_thrusters, self.cfg.command_mode,
                                   self.sim.advance_speeds(state), self.cfg.water_density)

    def _reset_now(self) -> None:
        self.reset_now()

    def reset_now(self) -> None:
        """Back to the initial state now (commands cleared, sensors reset; k keeps counting):
        called at a step boundary only (by :meth:`run`, or by a world between its steps)."""
        self.inputs.clear()
        self.sim.reset(**self._initial)
        self.sensors.reset()
        self._next_expiry = math.inf
        self._apply_commands(force=True)
        self.pacer.rebase_at(self.k)

    def _lockstep_wait(self, first: bool) -> None:
        gate = self.gate
        t_ns = int(round(self.t * 1e9))
        if first:
            gate.begin(t_ns)
            tick = self._run_due_events()
            tick.repeat = True   # the same samples again: repeats draw no noise
            while not gate.wait(START_REPEAT, lambda: self._stop):
                if self._stop:
                    return
                for hook in self.hooks:
                    hook(tick)
        elif not gate.wait(self.cfg.lockstep_timeout,
                           lambda: self._stop or self._reset_done is not None) \
                and not (self._stop or self._reset_done is not None):
            self.lockstep_timeouts += 1
        self._apply_commands(force=True)
        self.pacer.rebase_at(self.k)

    def begin(self) -> None:
        """Before a run: commands applied, the collector set for a long loop, the rate
        measured from here."""
        self._mark_start()
        self._apply_commands(force=True)
        gc.collect()
        gc.freeze()                      # long-lived objects out of the collector's way
        gc.set_threshold(20000, 20, 20)  # fewer gen-0 pauses inside the paced loop

    def before_steps(self) -> None:
        """At a step boundary, before the physics advances: a pending reset, then (outside
        lockstep, whose commands are taken only at a release) the commands due."""
        if self._reset_done is not None:
            self._take_reset()
        if self.gate is None:
            self._apply_commands()

    def after_steps(self, n: int) -> Tick:
        """The physics advanced n steps (by :meth:`run` or by a world stepping several
        vehicles together): count them and fire the events due now."""
        self.k += n
        self.t = self.k * self.dt
        return self._run_due_events()

    def run(self, should_continue: Callable[[], bool] = lambda: True) -> None:
        """Step until :meth:`stop`, ``should_continue()`` is False or ``duration``."""
        self.begin()
        if self.gate is not None:
            self._lockstep_wait(first=True)
        self._paced_loop(should_continue, self._loop_step)

    def _loop_step(self, fine: bool) -> bool:
        """One pass of :meth:`run`: one physics step (``fine``) or up to the next event, its
        events, a lockstep boundary's wait; True once ``duration`` is reached."""
        cfg, lockstep = self.cfg, self.gate is not None
        n = 1 if fine else self._steps_to_next_event()
        if not lockstep:
            self._apply_commands()
        self.sim.advance(n * self.dt)
        self.k += n
        self.t = self.k * self.dt
        if lockstep and self.k % cfg.lockstep_every == 0:
            self.gate.begin(int(round(self.t * 1e9)))
        self._run_due_events()
        if lockstep and self.k % cfg.lockstep_every == 0:
            self._lockstep_wait(first=False)
        return cfg.duration > 0 and self.t >= cfg.duration - 1e-12

    # ------------------------------------------------------------------ an outside clock
    def external_step(self, dt: float) -> list:
        """The one entry point of a clock outside the runner (an autopilot frame): advance
        the physics by exactly ``dt`` [s] with the commands the autopilot set, and count the
        physics steps it spans. Returns the frame (:meth:`Simulator.advance_frame`). Events
        fire at :meth:`after_external_step`, once the autopilot's samples for this instant
        are drawn.

        The step count is integer arithmetic: frames of one length ``dt`` are counted since
        that length began, at step count k_0, and k = k_0 + floor(frames * dt * rate), with
        dt * rate a fraction (an autopilot's frame is 1/F s, F whole Hz), so no rounding of
        float time ever moves an event (a change of frame length, e.g. at an autopilot's
        start, restarts the count from k_0)."""
        frame = self.sim.advance_frame(dt)
        if dt != self._ext_dt:
            self._ext_dt, self._ext_k0, self._ext_n = dt, self._ext_k, 0
            r = Fraction(dt).limit_denominator(1_000_000) * \
                Fraction(self.cfg.rate).limit_denominator(1_000_000)
            self._ext_num, self._ext_den = r.numerator, r.denominator
        self._ext_n += 1
        self._ext_k = self._ext_k0 + self._ext_n * self._ext_num // self._ext_den
        return frame

    def external_reset(self) -> None:
        """The outside clock restarted (an autopilot rebooted): back to the start pose at
        t = 0, sensors reset, the step count from 0."""
        self.sim.reset(**self._initial)
        self.sensors.reset()
        self.k, self.t = 0, 0.0
        self._ext_k, self._ext_dt = 0, None

    def after_external_step(self, taken=None) -> None:
        """After :meth:`external_step`: fire every event whose boundary the outside clock
        crossed since the last call, through the same path as :meth:`run` (sensors, sink,
        hooks), so /clock and the topics follow the autopilot's time; ``taken`` {sensor:
        sample}: what the autopilot was sent for this instant (its IMU, depth, ...),
        published as it is, so the autopilot and the topics read the same sample. Sim time
        is the simulator's own (the sum of the frames)."""
        k_new = self._ext_k
        self.t = self.sim.time
        if k_new == self.k:      # most autopilot frames: no step boundary crossed, no event
            return
        due = frozenset(n for n, e in self._every.items() if k_new // e > self.k // e)
        self.k = k_new
        if due:
            self._run_events(due, taken)

    def close(self) -> None:
        """Neutral on the sink's wire, then release it."""
        self.sink.close()
