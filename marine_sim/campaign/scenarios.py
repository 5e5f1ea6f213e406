"""The standard manoeuvres a campaign runs, each a loop of control steps of ``dt`` seconds.

An *input* is a mapping ``{wrench: [X, Y, Z, K, M, N], thrusters: [...], fins: [...]}`` (body
FRD wrench [N, N m], thruster commands in the scenario's ``mode``, fin deflections [rad]);
omitted parts are zero. ``steer`` is the input per radian of rudder (e.g. ``{fins: [1, 1, 0,
0]}`` or ``{wrench: [0, 0, 0, 0, 0, 40]}``: 40 N m per rad); a rudder of ``rudder_deg``
applies ``approach + radians(rudder_deg) * steer``.

Scenarios (``type``; keys; metrics: see :mod:`marine_sim.campaign.manoeuvres`):

* ``turning_circle``: approach for ``approach_time`` s, then rudder ``rudder_deg`` (35) to
  ``duration``; advance, transfer, tactical_diameter, steady_turn_rate, steady_diameter; with
  ``length`` L [m], imo_pass: advance <= 4.5 L and tactical diameter <= 5 L (MSC.137(76)).
* ``zigzag``: rudder +-``rudder_deg`` (10) reversed each time the heading has changed by
  ``heading_deg`` (10) from the approach heading (IMO MSC.137(76) 10/10, 20/20); overshoots,
  initial_turning_time (first to second execute), time_to_check (second execute to the first
  heading peak, ITTC 7.5-04-02-01), initial_turning_distance (track length to the first
  reversal); with ``length`` [m] the IMO overshoot limits of Annex 5.3.3 (10/10 and 20/20
  only, keyed on both angles) and imo_pass (1/0; 10/10 also needs initial_turning_distance
  <= 2.5 L, Annex 5.3.2).
* ``stopping``: approach, then ``stop`` input (default all zero): track_reach, stopping_time;
  with ``length``, imo_pass: track reach <= 15 L.
* ``pull_out``: rudder for ``turn_time`` s after the approach, then zero rudder.
* ``depth_step``: PID depth controller (stated: Z_cmd = kp e + ki int e + kd de/dt with
  e = z_ref - z [m], through the ``heave`` input per N) stepping z by ``step`` m at
  ``step_time``; overshoot, rise_time, settling_time, steady_error.
* ``station_keeping``: PID on the NED position error rotated into the body frame (surge, sway
  inputs per N), PD on heading (``yaw`` input per N m) and on depth (``heave`` input per N,
  gains kp_depth, kd_depth; 0 = no depth hold), holding the start position.
* ``command_script``: ``steps: [{t: 0, wrench: [...]}, {t: 10, thrusters: [...]}]``, each held
  until the next (zero-order hold).

Every scenario can also report the final state: final_x ... final_r (NED/FRD, SI), max_depth
[m], max_speed [m/s] (named in ``metrics``; the default is the scenario's own metrics, or these
for a command script).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FINAL = tuple(f"final_{n}" for n in ("x", "y", "z", "roll", "pitch", "yaw", "u", "v", "w",
                                     "p", "q", "r")) + ("max_depth", "max_speed")
INPUT_KEYS = ("wrench", "thrusters", "fins")
_COMMON = {"duration": None, "approach": {}, "approach_time": 0.0, "mode": None}
SCENARIOS = {
    "turning_circle": ({"steer": None, "rudder_deg": 35.0, "steady_window": 10.0,
                        "length": None},
                       ("advance", "transfer", "tactical_diameter", "steady_turn_rate",
                        "steady_diameter", "imo_pass")),
    "zigzag": ({"steer": None, "rudder_deg": 10.0, "heading_deg": 10.0, "length": None},
               ("overshoot_1_deg", "overshoot_2_deg", "initial_turning_time", "time_to_check",
                "initial_turning_distance", "imo_overshoot_1_limit_deg",
                "imo_overshoot_2_limit_deg", "imo_pass")),
    "stopping": ({"stop": {}, "stop_speed": 0.05, "length": None},
                 ("track_reach", "lateral_deviation", "stopping_time", "imo_pass")),
    "pull_out": ({"steer": None, "rudder_deg": 20.0, "turn_time": None, "window": 5.0},
                 ("turn_rate_at_release", "residual_turn_rate", "residual_ratio")),
    "depth_step": ({"heave": None, "step": None, "step_time": 0.0, "kp": None, "ki": 0.0,
                    "kd": 0.0, "band": 0.02},
                   ("overshoot", "rise_time", "settling_time", "steady_error")),
    "station_keeping": ({"surge": {"wrench": [1, 0, 0, 0, 0, 0]},
                         "sway": {"wrench": [0, 1, 0, 0, 0, 0]},
                         "yaw": {"wrench": [0, 0, 0, 0, 0, 1]},
                         "heave": {"wrench": [0, 0, 1, 0, 0, 0]}, "kp": None, "ki": 0.0,
                         "kd": 0.0, "kp_yaw": 0.0, "kd_yaw": 0.0, "kp_depth": 0.0,
                         "kd_depth": 0.0, "settle_time": 0.0,
                         "radius": 1.0},
                        ("max_error", "rms_error", "final_error", "time_outside")),
    "command_script": ({"steps": None}, ()),
}


_METRIC_UNITS = {
    "advance": "m", "transfer": "m", "tactical_diameter": "m", "steady_turn_rate": "rad/s",
    "steady_diameter": "m", "imo_pass": "1 = pass", "overshoot_1_deg": "deg",
    "overshoot_2_deg": "deg", "initial_turning_time": "s", "time_to_check": "s",
    "initial_turning_distance": "m", "imo_overshoot_1_limit_deg": "deg",
    "imo_overshoot_2_limit_deg": "deg", "track_reach": "m", "lateral_deviation": "m",
    "stopping_time": "s", "turn_rate_at_release": "rad/s", "residual_turn_rate": "rad/s",
    "residual_ratio": "1", "overshoot": "m", "rise_time": "s", "settling_time": "s",
    "steady_error": "m", "max_error": "m", "rms_error": "m", "final_error": "m",
    "time_outside": "s", "max_depth": "m", "max_speed": "m/s"}
_STATE_UNITS = dict(zip(("x", "y", "z", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r"),
                        ["m"] * 3 + ["rad"] * 3 + ["m/s"] * 3 + ["rad/s"] * 3))


def unit_of(name: str) -> str:
    """The unit of a results column: a metric, ``final_*``, ``init.*``, ``env.*``; a vehicle-file
    key is in the vehicle file's SI unit for that entry."""
    from marine_sim.campaign import autopilot_spec as autopilot

    if name in _METRIC_UNITS:
        return _METRIC_UNITS[name]
    if name in autopilot.UNITS:
        return autopilot.UNITS[name]
    if name.startswith(autopilot.PARAM_PREFIX):
        return "the autopilot parameter's unit"
    for prefix in ("final_", "init."):
        if name.startswith(prefix) and name[len(prefix):] in _STATE_UNITS:
            return _STATE_UNITS[name[len(prefix):]]
    if name.startswith("env.current"):
        return "m/s"
    if name.startswith("env.disturbance"):
        return "N" if int(name[-2]) < 3 else "N m"
    if name == "env.water_density":
        return "kg/m^3"
    return "vehicle-file SI unit"


def check_scenario(raw, metrics, source: str, n_thrusters: int, n_fins: int):
    """(scenario mapping with defaults filled in, metric names) or SpecError naming the key."""
    from marine_sim.campaign.checks import (SpecError, check_mapping, finite, metric_names,
                                            positive)

    if not isinstance(raw, dict) or "type" not in raw:
        raise SpecError(source, "scenario", f"must be a mapping with a `type` (one of "
                        f"{', '.join(SCENARIOS)}), got {raw!r}")
    from marine_sim.campaign import autopilot_spec as autopilot

    kind = raw["type"]
    if kind in autopilot.SCENARIOS:        # a real autopilot flies each sample
        return autopilot.check(raw, metrics, source)
    if kind not in SCENARIOS:
        from marine_sim.schema import closest

        known = list(SCENARIOS) + list(autopilot.SCENARIOS)
        raise SpecError(source, "scenario.type", f"unknown scenario {kind!r}"
                        f"{closest(str(kind), known)}; one of {', '.join(known)}")
    extra, names = SCENARIOS[kind]
    defaults = dict(_COMMON, **extra)
    required = [k for k, v in defaults.items() if v is None and k not in ("mode", "length")]
    check_mapping(raw, "scenario", source, required=["type"] + required,
                   optional=[k for k in defaults if k not in required])
    out = dict(defaults, **raw)
    for key, value in out.items():
        where = f"scenario.{key}"
        if key in ("approach", "stop", "steer", "heave", "surge", "sway", "yaw"):
            out[key] = _input(value, where, source, n_thrusters, n_fins)
        elif key == "steps":
            out[key] = _steps(value, where, source, n_thrusters, n_fins)
        elif key == "mode" and value is not None:
            from marine_sim.actuators.modes import MODES

            if value not in MODES:
                raise SpecError(source, where, f"must be one of {', '.join(MODES)}")
        elif key not in ("type", "mode") and value is not None:
            out[key] = (positive if key in ("duration", "kp", "window", "stop_speed", "band",
                                            "radius") else finite)(value, where, source)
    if out["approach_time"] >= out["duration"] or out.get("turn_time", 0) >= \
            out["duration"] - out["approach_time"]:
        raise SpecError(source, "scenario.duration", "must be longer than approach_time "
                        "(+ turn_time)")
    valid = names + FINAL
    if metrics is None:   # the scenario's own (IMO ones with a length); final state on request
        own = tuple(n for n in names if out.get("length") is not None or not n.startswith("imo_"))
        return out, own or FINAL
    return out, metric_names(metrics, valid, kind, source)


def _input(value, where, source, m, k):
    from marine_sim.campaign.checks import SpecError, check_mapping, finite

    check_mapping(value, where, source, optional=INPUT_KEYS)
    vec = np.zeros(6 + m + k)
    for key, start, size in (("wrench", 0, 6), ("thrusters", 6, m), ("fins", 6 + m, k)):
        if key in value:
            items = value[key]
            if not isinstance(items, list) or len(items) != size:
                raise SpecError(source, f"{where}.{key}", f"must list {size} numbers (the "
                                f"vehicle has {m} thrusters, {k} fins), got {items!r}")
            vec[start:start + size] = [finite(v, f"{where}.{key}[{i}]", source)
                                       for i, v in enumerate(items)]
    return vec.tolist()


def _steps(value, where, source, m, k):
    from marine_sim.campaign.checks import SpecError, finite

    if not isinstance(value, list) or not value:
        raise SpecError(source, where, "must be a list of {t: seconds, wrench/thrusters/fins}")
    out, last = [], -math.inf
    for i, step in enumerate(value):
        if not isinstance(step, dict) or "t" not in step:
            raise SpecError(source, f"{where}[{i}]", "must be a mapping with a time `t` [s]")
        t = finite(step["t"], f"{where}[{i}].t", source)
        if t <= last:
            raise SpecError(source, f"{where}[{i}].t", "times must increase")
        last = t
        out.append((t, _input({a: b for a, b in step.items() if a != "t"}, f"{where}[{i}]",
                              source, m, k)))
    return out


# ------------------------------------------------------------------------------ running
@dataclass
class Trajectory:
    """t (n,) [s]; eta (n, 6) x, y, z [m] NED, roll, pitch, yaw [rad]; nu (n, 6) FRD."""

    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray


class _Run:
    """One sample's loop: holds the simulator, applies input vectors, records each dt."""

    def __init__(self, sim, scenario, dt):
        from marine_sim.core.kinematics import quaternion_to_euler

        self._euler = quaternion_to_euler
        self.sim, self.dt = sim, dt
        self.m = len(sim.thruster_names)
        self.n = int(round(scenario["duration"] / dt))
        self.t = np.round(np.arange(self.n + 1) * dt, 9)
        self.eta = np.empty((self.n + 1, 6))
        self.nu = np.empty((self.n + 1, 6))
        self.mode = scenario["mode"]
        self._record(0)

    def _record(self, i):
        x = self.sim.state_vector
        self.eta[i, :3] = x[0:3]
        self.eta[i, 3:] = self._euler(x[3:7])
        self.nu[i] = x[7:13]

    def apply(self, u):
        u = np.asarray(u, dtype=float)
        self.sim.set_body_wrench(u[:6])
        if self.m:
            self.sim.set_thruster_commands(u[6:6 + self.m], self.mode)
        if u.size > 6 + self.m:
            self.sim.set_fin_commands(u[6 + self.m:])

    def step(self, i):
        """Advance from row i-1 to row i."""
        self.sim.advance(self.dt)
        self._record(i)

    def trajectory(self):
        return Trajectory(self.t, self.eta, self.nu)


def run_scenario(sim, scenario: dict, dt: float):
    """(Trajectory, metrics dict) of one scenario on a reset simulator."""
    run = _Run(sim, scenario, dt)
    metrics = _RUNNERS[scenario["type"]](run, scenario)
    traj = run.trajectory()
    metrics.update(final_state(traj))
    return traj, metrics


def final_state(traj) -> dict:
    """The FINAL metrics of a trajectory."""
    out = {f"final_{n}": float(v) for n, v in zip(("x", "y", "z", "roll", "pitch", "yaw"),
                                                  traj.eta[-1])}
    out.update({f"final_{n}": float(v) for n, v in zip(("u", "v", "w", "p", "q", "r"),
                                                      traj.nu[-1])})
    out["max_depth"] = float(np.max(traj.eta[:, 2]))
    out["max_speed"] = float(np.max(np.linalg.norm(traj.nu[:, :3], axis=1)))
    return out


def _open_loop(run, command_at):
    for i in range(1, run.n + 1):
        run.apply(command_at(run.t[i - 1]))
        run.step(i)


def _open_loop_scenario(run, sc):
    """A scenario whose commands are a function of time only (:mod:`.open_loop`)."""
    from marine_sim.campaign import open_loop

    _open_loop(run, open_loop.command(sc))
    return open_loop.metrics(sc, run.trajectory())


def _closed_loop_scenario(run, sc):
    """A scenario whose controller reads the state (:mod:`.closed_loop`), for one sample."""
    from marine_sim.campaign import closed_loop

    ctrl = closed_loop.controller(sc, run.dt, run.sim.state_vector[None, :13])
    for i in range(1, run.n + 1):
        run.apply(ctrl.command(run.t[i - 1], run.sim.state_vector[None, :13])[0])
        run.step(i)
    return ctrl.metrics(sc, 0, run.trajectory())


_RUNNERS = {"turning_circle": _open_loop_scenario, "zigzag": _closed_loop_scenario,
            "stopping": _open_loop_scenario, "pull_out": _open_loop_scenario,
            "depth_step": _closed_loop_scenario, "station_keeping": _closed_loop_scenario,
            "command_script": _open_loop_scenario}
