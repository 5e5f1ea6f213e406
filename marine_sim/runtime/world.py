"""The ROS-free world runner: every vehicle of a world file on one fixed-step clock.

Each vehicle is a :class:`~marine_sim.runtime.runner.Runner` (its physics, sensors, command
intake, sink and hooks, started at its world start pose, in the world's environment); the
world owns the clock. Per loop the world advances every vehicle by the same n physics steps (n
up to the next event of any vehicle or of the world), the vehicles of one actuator layout in
one compiled call (:class:`~marine_sim.core.batch.SimulatorBatch`), then fires each vehicle's
events and the world's own (``clock``: its hooks get a :class:`Tick` with the world time).
Every stamp is k / rate of the one counter, so all vehicles and /clock agree exactly.

Autopilots (:meth:`WorldRunner.attach_link`, ArduPilot JSON links): the world advances when
every linked autopilot has sent its frame. The links whose vehicle is furthest behind are
answered (stepped by their frame, :meth:`Runner.external_step`); the world time is then the
earliest linked vehicle's step count, and the vehicles without an autopilot are stepped at
the physics rate up to it. So no vehicle runs ahead of another by more than one autopilot
frame, and a silent autopilot holds the whole world (no topics until it answers).

Failures: a vehicle whose state goes non-finite stops the world with
:class:`WorldVehicleError` naming it; every vehicle's sink goes to neutral first.
Pause, reset and the pacing (``real_time_factor``) act on the world.
"""
from __future__ import annotations

import math
import select
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Mapping

from marine_sim.constants import DEFAULT_WORLD_RATE, GRAVITY
from marine_sim.core.batch import SimulatorBatch, batch_key
from marine_sim.errors import MarineSimError, NonFiniteStateError
from marine_sim.runtime.pacing import PAUSE_POLL, PacedLoop
from marine_sim.runtime.runner import Runner, RunnerConfig, Tick

WORLD_EVENTS = ("clock",)     # events the world fires once, not per vehicle


class WorldVehicleError(NonFiniteStateError):
    """One vehicle of a world failed; ``name`` is its world name."""

    def __init__(self, name: str, problem: str):
        self.name = name
        super().__init__(f"world vehicle `{name}`: {problem}")


@dataclass(frozen=True)
class WorldConfig:
    """rate [Hz] physics steps; integration_step [s] (<= 1/rate, None = 1/rate);
    real_time_factor (0 = as fast as possible); events {name: every n steps} for every
    vehicle (``clock`` is the world's; a sensor not named here is sampled at its rate in the
    vehicle's settings, rounded to whole steps); command_timeout [s sim]; duration [s sim] (0 = forever);
    seed (vehicle i draws from seed + i; None = random); gravity [m/s^2]; sensors
    {vehicle name: {sensor: {key: value}}} over each vehicle file's settings."""

    rate: float = DEFAULT_WORLD_RATE
    integration_step: float | None = None
    real_time_factor: float = 1.0
    events: Mapping[str, int] = field(default_factory=dict)
    command_timeout: float = 0.5
    duration: float = 0.0
    seed: int | None = 0
    gravity: float = GRAVITY
    sensors: Mapping[str, Mapping] = field(default_factory=dict)


def runner_config(world, entry, cfg: WorldConfig) -> RunnerConfig:
    """One vehicle's RunnerConfig: the world's clock, environment and start pose."""
    env = world.environment
    sensors = {k: dict(v) for k, v in entry.vehicle.sensor_config.values.items()}
    if env.gnss_origin is not None:
        lat, lon, alt = env.gnss_origin
        sensors["gnss"].update(origin_latitude=lat, origin_longitude=lon, origin_altitude=alt)
    for k, v in (cfg.sensors.get(entry.name) or {}).items():
        sensors.setdefault(k, {}).update(v)
    events = {name: max(1, round(cfg.rate / v["rate"])) for name, v in sensors.items()
              if v.get("rate", 0) > 0}
    events.update({k: v for k, v in cfg.events.items() if k not in WORLD_EVENTS})
    n, e, d, yaw = entry.start
    return RunnerConfig(
        rate=cfg.rate, integration_step=cfg.integration_step or 1.0 / cfg.rate,
        command_mode=entry.mode, command_timeout=cfg.command_timeout, real_time_factor=0.0,
        events=events,
        initial_pose=(n, e, d, 0.0, 0.0, yaw), current=env.current,
        water_density=env.water_density, gravity=cfg.gravity,
        seed=None if cfg.seed is None else cfg.seed + entry.index,
        seabed_depth=env.seabed_depth, sensors=sensors)


class WorldRunner(PacedLoop):
    """``WorldRunner(world, cfg, sinks={name: sink}, sink_every={name: steps})``;
    ``runners[name]``; ``add_hook(f)`` (world events); ``run()``."""

    fine_pacing = False     # always up to the next event of any vehicle

    def __init__(self, world, cfg: WorldConfig | None = None, sinks: Mapping | None = None,
                 sink_every: Mapping | None = None):
        cfg = cfg or WorldConfig()
        super().__init__(1.0 / cfg.rate, cfg.real_time_factor)
        self.world, self.cfg = world, cfg
        sinks, sink_every = sinks or {}, sink_every or {}
        self.runners: dict[str, Runner] = {}
        for entry in world.vehicles:
            rcfg = runner_config(world, entry, cfg)
            if entry.name in sinks:   # the sink's output rate, in physics steps
                rcfg = replace(rcfg, events={**rcfg.events,
                                             "sink": int(sink_every.get(entry.name, 1))})
            self.runners[entry.name] = r = Runner(entry.vehicle, rcfg, sinks.get(entry.name))
            r.real_time_factor = cfg.real_time_factor   # what its diagnostics state; the world paces
        self._every = {k: int(v) for k, v in cfg.events.items() if k in WORLD_EVENTS and v > 0}
        self.hooks: list = []
        self.links: dict = {}          # name -> autopilot link (attach_link)
        self._groups: list = []
        self._regroup()

    # ------------------------------------------------------------------------ set-up
    def _regroup(self) -> None:
        """Vehicles stepped by the world's clock, batched by actuator layout (linked ones
        are stepped by their autopilot)."""
        by_key: dict = {}
        for name, r in self.runners.items():
            if name in self.links:
                continue
            key = batch_key(r.sim)
            by_key.setdefault(key if key is not None else ("alone", name), []).append(name)
        self._groups = []
        for names in by_key.values():
            sims = [self.runners[n].sim for n in names]
            stepper = SimulatorBatch(sims) if len(sims) > 1 else None
            self._groups.append((names, stepper))

    def attach_link(self, name: str, link) -> None:
        """Let an autopilot link (built over ``runners[name]``) drive that vehicle."""
        if name not in self.runners:
            raise KeyError(f"no vehicle `{name}` in {self.world.source}")
        if not hasattr(link, "take_ready"):
            raise MarineSimError(f"vehicle `{name}`: the {type(link).__name__} cannot run in "
                                 "a world's lockstep yet (ArduPilot JSON links can)")
        self.links[name] = link
        self._regroup()

    def add_hook(self, hook: Callable[[Tick], None]) -> None:
        self.hooks.append(hook)

    # ------------------------------------------------------------------------ control
    def set_paused(self, paused: bool) -> None:
        super().set_paused(paused)
        for r in self.runners.values():
            r.paused = self.paused

    def request_reset(self, timeout: float = 5.0) -> bool:
        """Every vehicle back to its start at the next step boundary; True when done. A world
        with autopilots is not reset here (False): it restarts with them (each autopilot's
        restart resets its vehicle)."""
        if self.links:
            return False
        return super().request_reset(timeout)

    def stop(self) -> None:
        super().stop()
        for r in self.runners.values():
            r.stop()

    # ------------------------------------------------------------------------ stepping
    def _advance(self, names_steppers, n: int) -> None:
        """n physics steps of the given groups; a non-finite state stops the world."""
        dt = n * self.dt
        for names, stepper in names_steppers:
            try:
                if stepper is not None:
                    stepper.advance(dt)
                else:
                    self.runners[names[0]].sim.advance(dt)
            except NonFiniteStateError as e:
                self._fail(names[stepper.failed if stepper is not None else 0], str(e))

    def _fail(self, name: str, problem: str) -> None:
        self.neutral_all()
        raise WorldVehicleError(name, problem)

    def neutral_all(self) -> None:
        """Every vehicle's sink to neutral and released (each sink's close)."""
        for r in self.runners.values():
            try:
                r.sink.close()
            except Exception:  # noqa: BLE001 - the others must still go neutral
                pass

    def _steps_to_next_event(self, names) -> int:
        n = min((r._steps_to_next_event() for nm, r in self.runners.items() if nm in names),
                default=1 << 30)
        k = self.k
        return max(1, min([n] + [e - k % e for e in self._every.values()]))

    def _world_tick(self) -> None:
        k = self.k
        due = frozenset(n for n, e in self._every.items() if k % e == 0)
        if due:
            tick = Tick(k, self.t, due, {})
            for hook in self.hooks:
                hook(tick)

    def _step_free(self, k_target: int | None = None) -> None:
        """One stretch of the vehicles on the world's clock (to the next event, or to
        ``k_target``); world events fire at their boundaries."""
        names = {n for g in self._groups for n in g[0]}
        n = self._steps_to_next_event(names)
        if k_target is not None:
            n = min(n, k_target - self.k)
            if n <= 0:
                return
        if not names:
            self.k += n
        else:
            for name in names:
                self.runners[name].before_steps()
            self._advance(self._groups, n)
            for name in names:
                self.runners[name].after_steps(n)
            self.k = self.runners[next(iter(names))].k
        self.t = self.k * self.dt
        self._world_tick()

    def _reset_now(self) -> None:
        for r in self.runners.values():
            r.reset_now()
        self.pacer.rebase_at(self.k)

    def run(self, should_continue: Callable[[], bool] = lambda: True) -> None:
        """Step every vehicle until :meth:`stop`, ``should_continue()`` is False or
        ``duration``; with autopilot links, in lockstep with them (module docstring)."""
        for r in self.runners.values():
            r.begin()
        self._mark_start()
        if self.links:
            return self._run_linked(should_continue)
        self._paced_loop(should_continue, self._loop_step)

    def _loop_step(self, _fine: bool) -> bool:
        """One pass of :meth:`run` (no links): every vehicle to the next event; True once
        ``duration`` is reached."""
        self._step_free()
        duration = self.cfg.duration
        return duration > 0 and self.t >= duration - 1e-12

    def _run_linked(self, should_continue) -> None:
        links = self.links
        socks = {link.sock: name for name, link in links.items()}
        pending: dict = {}
        duration = self.cfg.duration
        while should_continue() and not self._stop:
            if duration > 0 and self.t >= duration - 1e-9:
                break
            waiting = [s for s, name in socks.items() if name not in pending]
            if waiting:
                ready, _, _ = select.select(waiting, [], [], 0.1)
                if not ready:
                    for link in links.values():
                        link.check_silence()
                for s in ready:
                    frame = links[socks[s]].take_ready()
                    if frame is not None:
                        pending[socks[s]] = frame
                if len(pending) < len(links):
                    continue
            if self.paused:        # the autopilots wait for their answers
                time.sleep(PAUSE_POLL)
                continue
            behind = min(links[n].plant.t for n in pending)
            for name in list(pending):
                link = links[name]
                if link.plant.t <= behind + 1e-12:
                    try:
                        link.answer(pending.pop(name))
                    except NonFiniteStateError as e:
                        self._fail(name, str(e))
                    self.runners[name].after_external_step(link.plant.taken)
            k_world = min(self.runners[n].k for n in links)
            while self.k < k_world:
                self._step_free(k_world)

    def close(self) -> None:
        """Every link closed, every sink to neutral and released."""
        for link in self.links.values():
            link.close()
        for r in self.runners.values():
            r.close()
