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
  initial_turning_time, time_to_check, initial_turning_distance (track length to the first
  reversal); with ``length`` [m] the IMO overshoot limits and imo_pass (1/0; 10/10 also
  needs initial_turning_distance <= 2.5 L).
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


def check_scenario(raw, metrics, source: str, n_thrusters: int, n_fins: int):
    """(scenario mapping with defaults filled in, metric names) or SpecError naming the key."""
    from marine_sim.campaign.checks import SpecError, check_mapping, finite

    if not isinstance(raw, dict) or "type" not in raw:
        raise SpecError(source, "scenario", f"must be a mapping with a `type` (one of "
                        f"{', '.join(SCENARIOS)}), got {raw!r}")
    kind = raw["type"]
    if kind not in SCENARIOS:
        from marine_sim.schema import closest

        raise SpecError(source, "scenario.type", f"unknown scenario {kind!r}"
                        f"{closest(str(kind), SCENARIOS)}; one of {', '.join(SCENARIOS)}")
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
            out[key] = finite(value, where, source)
            if key in ("duration", "kp", "window", "stop_speed", "band", "radius") and \
                    out[key] <= 0:
                raise SpecError(source, where, f"must be > 0, got {value!r}")
    if out["approach_time"] >= out["duration"] or out.get("turn_time", 0) >= \
            out["duration"] - out["approach_time"]:
        raise SpecError(source, "scenario.duration", "must be longer than approach_time "
                        "(+ turn_time)")
    valid = names + FINAL
    if metrics is None:   # the scenario's own (IMO ones with a length); final state on request
        own = tuple(n for n in names if out.get("length") is not None or not n.startswith("imo_"))
        return out, own or FINAL
    if not isinstance(metrics, list) or not metrics:
        raise SpecError(source, "metrics", "must be a non-empty list of metric names")
    for i, m in enumerate(metrics):
        if m not in valid:
            from marine_sim.schema import closest

            raise SpecError(source, f"metrics[{i}]", f"{m!r} is not a metric of {kind}"
                            f"{closest(str(m), valid)}; valid: {', '.join(valid)}")
    return out, tuple(metrics)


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


def _rudder(sc, sign=1.0):
    return np.asarray(sc["approach"]) + sign * math.radians(sc["rudder_deg"]) * \
        np.asarray(sc["steer"])


def _open_loop_scenario(run, sc):
    """A scenario whose commands are a function of time only (:mod:`.open_loop`)."""
    from marine_sim.campaign import open_loop

    _open_loop(run, open_loop.command(sc))
    return open_loop.metrics(sc, run.trajectory())


def _zigzag(run, sc):
    from marine_sim.campaign import manoeuvres

    t0, limit = sc["approach_time"], math.radians(sc["heading_deg"])
    sign, switches, psi0, heading = 1.0, [], None, float(run.eta[0, 5])
    for i in range(1, run.n + 1):
        t = run.t[i - 1]
        if i > 1:   # unwrapped heading, one step at a time
            heading += math.remainder(run.eta[i - 1, 5] - run.eta[i - 2, 5], 2 * math.pi)
        if t >= t0 - 1e-9:
            if psi0 is None:
                psi0 = heading
            if sign * (heading - psi0) >= limit:
                sign = -sign
                switches.append(float(t))
        run.apply(_rudder(sc, sign) if psi0 is not None else sc["approach"])
        run.step(i)
    out = manoeuvres.zigzag(run.t, run.eta[:, 5], t0, switches, limit)
    first, second = math.nan, math.nan
    if sc["length"] is not None:
        i0 = int(np.searchsorted(run.t, t0 - 1e-9))
        first, second = manoeuvres.imo_zigzag_limits(sc["length"],
                                                     float(np.hypot(*run.nu[i0, :2])),
                                                     sc["rudder_deg"])
    i0 = int(np.searchsorted(run.t, t0 - 1e-9))
    upto = run.t <= (switches[0] if switches else -1.0)
    steps = np.hypot(np.diff(run.eta[:, 0]), np.diff(run.eta[:, 1]))
    out["initial_turning_distance"] = (float(np.sum(steps[i0:][upto[i0 + 1:]]))
                                       if switches else math.nan)
    checks = [(out["overshoot_1_deg"], first), (out["overshoot_2_deg"], second)]
    if sc["length"] is not None and sc["rudder_deg"] == 10:
        checks.append((out["initial_turning_distance"], 2.5 * sc["length"]))
    checked = [(o, lim) for o, lim in checks if math.isfinite(lim)]
    out.update(imo_overshoot_1_limit_deg=first, imo_overshoot_2_limit_deg=second,
               imo_pass=float(all(o <= lim for o, lim in checked)) if checked else math.nan)
    return out


def _depth_step(run, sc):
    from marine_sim.campaign import manoeuvres

    z0 = float(run.eta[0, 2])
    z1, integral, prev = z0 + sc["step"], 0.0, None
    base, heave = np.asarray(sc["approach"]), np.asarray(sc["heave"])
    for i in range(1, run.n + 1):
        t = run.t[i - 1]
        ref = z1 if t >= sc["step_time"] - 1e-9 else z0
        err = ref - run.eta[i - 1, 2]
        integral += err * run.dt
        deriv = 0.0 if prev is None else (err - prev) / run.dt
        prev = err
        run.apply(base + (sc["kp"] * err + sc["ki"] * integral + sc["kd"] * deriv) * heave)
        run.step(i)
    return manoeuvres.step_response(run.t, run.eta[:, 2], sc["step_time"], z0, z1, sc["band"])


def _station_keeping(run, sc):
    from marine_sim.campaign import manoeuvres

    target = run.eta[0, :2].copy()
    psi_ref, z_ref = float(run.eta[0, 5]), float(run.eta[0, 2])
    integral = np.zeros(2)
    base = np.asarray(sc["approach"])
    surge, sway, yaw, heave = (np.asarray(sc[k]) for k in ("surge", "sway", "yaw", "heave"))
    for i in range(1, run.n + 1):
        e, nu = run.eta[i - 1], run.nu[i - 1]
        err_ned = target - e[:2]
        c, s = math.cos(e[5]), math.sin(e[5])
        err_body = np.array([c * err_ned[0] + s * err_ned[1], -s * err_ned[0] + c * err_ned[1]])
        integral += err_ned * run.dt
        int_body = np.array([c * integral[0] + s * integral[1], -s * integral[0] + c * integral[1]])
        force = sc["kp"] * err_body + sc["ki"] * int_body - sc["kd"] * nu[:2]
        yaw_err = math.remainder(psi_ref - e[5], 2 * math.pi)
        moment = sc["kp_yaw"] * yaw_err - sc["kd_yaw"] * nu[5]
        lift = sc["kp_depth"] * (z_ref - e[2]) - sc["kd_depth"] * nu[2]
        run.apply(base + force[0] * surge + force[1] * sway + moment * yaw + lift * heave)
        run.step(i)
    e = run.eta
    return manoeuvres.station_error(run.t, e[:, 0], e[:, 1], target, sc["settle_time"],
                                    sc["radius"])


_RUNNERS = {"turning_circle": _open_loop_scenario, "zigzag": _zigzag,
            "stopping": _open_loop_scenario, "pull_out": _open_loop_scenario,
            "depth_step": _depth_step, "station_keeping": _station_keeping,
            "command_script": _open_loop_scenario}
