"""Parameters of the ``simulator`` node: one table, declared up front, validated once.

Every parameter has a description (with units) and, where numeric, a range; :func:`declare`
registers them on an rclpy node (read-only except those marked ``runtime``) and :func:`validate`
turns the values into a :class:`NodeConfig` or raises :class:`ParameterError` naming every bad
parameter and how to fix it.  The validation is ROS-free so it is tested without DDS.

The table is the one source: :class:`NodeConfig` has one field per entry of
:func:`core_specs` (generated from it) plus what :func:`validate` derives, and
:func:`runner_config` fills every :class:`~marine_sim.runtime.runner.RunnerConfig` field of the same
name from it; docs/reference.md is generated from it (``python -m marine_sim.ros.reference``).

Integers are accepted where a float is expected (``-p rate:=500``), since users type them.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields, make_dataclass
from typing import Any, Callable, Mapping

from marine_sim.constants import GRAVITY, WATER_DENSITY
from marine_sim.sensors.config import SENSOR_FIELDS

from marine_sim.actuators.modes import MODES as COMMAND_MODES
from marine_sim.actuators.modes import mode_help

BACKENDS = ("sim", "can", "mavlink")
CONVENTIONS = ("enu", "ned")


class ParameterError(ValueError):
    """One or more invalid parameters; ``problems`` lists one message per parameter."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("invalid parameter" + ("s" if len(problems) > 1 else "") + ":\n  "
                         + "\n  ".join(problems))


@dataclass(frozen=True)
class Spec:
    name: str
    default: Any
    description: str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple | None = None
    length: int | None = None          # for double arrays
    runtime: bool = False              # may be changed while running (validated by callback)
    nan_ok: tuple = ()                 # list entries that may be NaN ("not given")
    parse: Callable[[Any], Any] | None = None   # checked value -> NodeConfig's (else as is)


def comma_list(text: str) -> tuple:
    """'a, b,,c' -> ('a', 'b', 'c')."""
    return tuple(x.strip() for x in text.split(",") if x.strip())


def core_specs() -> list[Spec]:
    # one table of every node parameter: long because it is the list, not logic
    return [
        Spec("vehicle", "uris", "vehicle file: a shipped name (config/<name>.yaml) or a path"),
        Spec("world", "", "world file (config/worlds/<name>.yaml or a path): every vehicle "
             "in it on one clock, each under its name (/<name>/odom, frames <name>/...); "
             "'' = the one `vehicle`"),
        Spec("rate", 500.0, "physics step rate [Hz] on sim time", 1.0, 20000.0),
        Spec("integration_step", 0.0, "RK4 step h [s]; 0 = one RK4 step per physics step "
             "(1/rate); rounded down so that 1/rate is a whole number of steps", 0.0, 1.0),
        Spec("real_time_factor", 1.0, "sim seconds per wall second: 1 = wall clock, >1 faster, "
             "0 = as fast as possible (/clock keeps use_sim_time subscribers in step)", 0.0,
             1000.0, runtime=True),
        Spec("command_mode", "thrust", "unit of thrusters/cmd: " + mode_help(),
             choices=COMMAND_MODES),
        Spec("command_qos", "reliable", "QoS reliability of the command subscriptions: "
             "reliable (no command is lost) | best_effort", choices=("reliable", "best_effort")),
        Spec("command_timeout", 0.5, "commands older than this [s, sim time] decay to zero/"
             "neutral (on a hardware backend's wire also after as many wall seconds); "
             "0 = never time out", 0.0, 3600.0, runtime=True),
        Spec("frame_convention", "enu", "enu: REP-103 frames odom (ENU) / base_link (FLU); "
             "ned: odom_ned (NED) / base_link_frd (FRD)", choices=CONVENTIONS),
        Spec("frame_prefix", "auto", "prefix of every published frame id: 'auto' = the "
             "node's namespace ('uris/' under /uris, none at the root), '' = none, or e.g. "
             "'uris/'"),
        Spec("current", [0.0, 0.0, 0.0], "constant water current (north, east, down) [m/s]",
             -20.0, 20.0, length=3),
        Spec("initial_pose", [0.0, 0.0, math.nan, 0.0, 0.0, 0.0], "initial pose in NED/FRD: "
             "north, east, down [m], roll, pitch, yaw [rad] (whatever frame_convention); down "
             "NaN (the default) = where the vehicle can start at rest: a surface craft at 0, a "
             "positively buoyant one at its floating depth, else 1 m below the depth where its "
             "hull is fully submerged", -1e6, 1e6, length=6, nan_ok=(2,)),
        Spec("seabed_depth", 0.0, "depth of a flat seabed [m] (NED z, positive down): a "
             "vehicle stops on it, the DVL and altimeter see it; 0 = no seabed", 0.0, 12000.0),
        Spec("seabed_slope", [0.0, 0.0], "seabed slope dz/dnorth, dz/deast [-] (positive: "
             "deeper towards north / east; the depth is at the origin)", -10.0, 10.0, length=2),
        Spec("seabed_friction", 1.0, "contact friction rate of a vehicle sliding on the "
             "seabed [1/s] (1/friction: the time to lose 63 % of its speed; 0 = none)",
             0.0, 1000.0),
        Spec("water_density", WATER_DENSITY, "water density [kg/m^3]", 900.0, 1100.0),
        Spec("gravity", GRAVITY, "gravitational acceleration [m/s^2]", 9.7, 9.9),
        *sea_specs(),
        Spec("seed", -1, "noise seed (>= 0: deterministic sensor noise; -1: random)", -1,
             2 ** 31 - 1),
        Spec("backend", "sim", "where thruster setpoints go besides this node's physics: sim "
             "(nowhere) | can (DroneCAN / VESC ESCs) | mavlink (an ArduSub flight controller); "
             "can/mavlink need `hardware` and start disarmed (service `arm`)", choices=BACKENDS),
        Spec("autopilot", "none", "autopilot in the loop, which then drives the thrusters: "
             "none | px4 (PX4 simulator_mavlink: TCP server, PX4 connects) | ardupilot "
             "(ArduPilot SITL JSON over UDP); lockstep with the autopilot's frames",
             choices=("none", "px4", "ardupilot")),
        Spec("autopilot_port", 0, "port on 127.0.0.1 for the autopilot link; 0 = the "
             "autopilot's default (4560 px4, 9002 ardupilot)", 0, 65535),
        Spec("autopilot_map", "", "channel-map YAML for the autopilot (its outputs -> the "
             "thrusters; schema marine_sim/autopilot/channel_map.py); empty = the vehicle's "
             "shipped map for that autopilot"),
        Spec("px4_pressure", "air_equivalent", "HIL_SENSOR abs_pressure to PX4: air_equivalent "
             "(the air pressure whose standard-atmosphere altitude is -depth: PX4 converts "
             "abs_pressure with the standard atmosphere) | water (the physical pressure)",
             choices=("air_equivalent", "water")),
        Spec("px4_odometry_rate", 0.0, "ODOMETRY to PX4 (its external-vision input, which the "
             "UUV defaults fuse instead of GPS) [Hz]; 0 = not sent", 0.0, 250.0),
        Spec("hardware", "", "hardware file (config/hardware/<name>.yaml or a path) for backend "
             "can | mavlink: the bus or link and each thruster's address on it"),
        Spec("record", "", "path of an MCAP file recording every published and received topic "
             "(ros2 profile) with its QoS; its directory becomes a rosbag2 bag (metadata.yaml "
             "beside the file: `ros2 bag info DIR`), one per directory; empty = off. Log "
             "times are sim time from 0. The directory must exist (directories are not "
             "created); an existing file is overwritten. A crash loses at most the last 1 s "
             "(wall clock) of messages; a killed node's file lacks its index: read it "
             "linearly or `mcap recover` it"),
        Spec("publish_clock", True, "publish /clock (rosgraph_msgs/Clock) from sim time"),
        Spec("clock_rate", 100.0, "/clock publication rate [Hz, sim time]; an integer divisor "
             "of rate", 0.1, 20000.0),
        Spec("diagnostics_rate", 1.0, "/diagnostics publication rate [Hz, sim time]", 0.01,
             100.0),
        Spec("lockstep", False, "deterministic SIL: wait for the controller before time starts "
             "and, after each lockstep period, for its reply (see lockstep_inputs)"),
        Spec("lockstep_inputs", "", "comma-separated command topics that make up one lockstep "
             "reply (each must have a message for the period; cmd_wrench stamped with the "
             "period's sim time); empty = any one command message", parse=comma_list),
        Spec("lockstep_rate", 50.0, "lockstep control rate [Hz, sim time]; an integer divisor "
             "of rate", 0.1, 20000.0),
        Spec("lockstep_timeout", 1.0, "longest wall-clock wait for a command in lockstep [s]",
             0.0, 60.0),
        Spec("duration", 0.0, "stop after this much sim time [s]; 0 = run until shut down",
             0.0, 1e7),
        Spec("sensor_qos", "sensor_data", "QoS of imu/data, pressure, depth: sensor_data (best "
             "effort) | reliable", choices=("sensor_data", "reliable")),
    ]


#: The sea parameters (used with ``sea:=parameters``): name -> the group it belongs to; a
#: group's parameters other than its switch act only when the switch is on.
SEA_GROUPS = {"waves": "waves_spectrum", "wind": "wind_speed",
              "current": "current_time_constant"}


def sea_specs() -> list[Spec]:
    """The node's sea state (docs/environment.md): waves, wind, the current's variation."""
    return [
        Spec("sea", "vehicle", "where the waves, wind and current variation come from: "
             "vehicle (the vehicle file's `environment:` section; none without one) | "
             "parameters (the waves_*, wind_* and current_* parameters below)",
             choices=("vehicle", "parameters")),
        Spec("waves_spectrum", "none", "sea:=parameters: wave spectrum: none | jonswap | "
             "pierson_moskowitz (DNV-RP-C205 3.5.5) | regular (one Airy wave)",
             choices=("none", "jonswap", "pierson_moskowitz", "regular")),
        Spec("waves_hs", 1.0, "significant wave height Hs [m] (regular: the wave height H)",
             0.01, 30.0),
        Spec("waves_tp", 8.0, "peak period Tp [s] (regular: the period)", 0.5, 40.0),
        Spec("waves_gamma", 3.3, "JONSWAP peak enhancement gamma [-]", 1.0, 10.0),
        Spec("waves_direction", 0.0, "direction the waves travel towards [rad, clockwise "
             "from north]", -math.tau, math.tau),
        Spec("waves_spreading", 0.0, "cos^n directional spreading exponent n; 0 = "
             "long-crested", 0.0, 100.0),
        Spec("waves_directions", 9, "directions of a spread sea (with waves_spreading > 0)",
             1, 72),
        Spec("waves_components", 100, "frequencies the spectrum is realised with", 1, 2000),
        Spec("waves_seed", 0, "seed of the wave phases and frequencies (the same seed, the "
             "same sea)", 0, 2 ** 31 - 1),
        Spec("wind_speed", 0.0, "sea:=parameters: mean wind speed U10 [m/s]; 0 = no wind "
             "(loads on a craft whose vehicle file gives wind_loads)", 0.0, 80.0),
        Spec("wind_direction", 0.0, "direction the wind blows FROM [rad, clockwise from "
             "north]", -math.tau, math.tau),
        Spec("wind_gusts", "harris", "gust spectrum: harris (Harris 1971) | none",
             choices=("harris", "none")),
        Spec("wind_seed", 0, "seed of the gusts' phases and frequencies", 0, 2 ** 31 - 1),
        Spec("current_time_constant", 0.0, "sea:=parameters: time constant [s] of the "
             "current's speed and direction Gauss-Markov variation about `current`; 0 = "
             "constant", 0.0, 1e6),
        Spec("current_speed_sigma", 0.05, "stationary sigma of the current speed [m/s]",
             0.0, 5.0),
        Spec("current_direction_sigma", 0.1, "stationary sigma of the current direction "
             "[rad]", 0.0, 3.2),
        Spec("current_speed_max", 3.0, "upper bound of the current speed [m/s] (reflected)",
             0.01, 20.0),
    ]


def sea_override(v: Mapping[str, Any], problems: list[str]):
    """The :class:`~marine_sim.core.environment.SeaOverride` of checked values ``v`` (None
    with ``sea:=vehicle``); a sea parameter given where it cannot act is a problem."""
    from marine_sim.core.environment import CurrentVariation, SeaOverride
    from marine_sim.core.waves import SeaState
    from marine_sim.core.wind import Wind

    defaults = {s.name: s.default for s in sea_specs()}
    on = {"waves": v["waves_spectrum"] != "none", "wind": v["wind_speed"] > 0,
          "current": v["current_time_constant"] > 0}
    for name, default in defaults.items():
        group = name.partition("_")[0]
        if name == "sea" or group not in SEA_GROUPS or v[name] == default:
            continue
        if v["sea"] != "parameters":
            problems.append(f"`{name}` is set but `sea` is {v['sea']}: set sea:=parameters "
                            "for the node's parameters to give the sea")
        elif name != SEA_GROUPS[group] and not on[group]:
            problems.append(f"`{name}` is set but `{SEA_GROUPS[group]}` leaves the {group} "
                            "off")
    if v["sea"] != "parameters":
        return None
    if v["world"]:
        problems.append("`sea` parameters and a `world` exclude each other: the world file's "
                        "environment section gives its sea")
    waves = wind = variation = None
    try:
        if on["waves"]:
            spread = v["waves_spreading"] > 0
            waves = SeaState(hs=v["waves_hs"], tp=v["waves_tp"], spectrum=v["waves_spectrum"],
                             gamma=v["waves_gamma"], direction=v["waves_direction"],
                             spreading=v["waves_spreading"] if spread else None,
                             components=v["waves_components"],
                             directions=v["waves_directions"] if spread else 1,
                             seed=v["waves_seed"])
        if on["wind"]:
            wind = Wind(speed=v["wind_speed"], direction=v["wind_direction"],
                        gusts=None if v["wind_gusts"] == "none" else v["wind_gusts"],
                        seed=v["wind_seed"])
        if on["current"]:
            variation = CurrentVariation(
                time_constant=v["current_time_constant"], speed_sigma=v["current_speed_sigma"],
                direction_sigma=v["current_direction_sigma"],
                speed_limits=(0.0, v["current_speed_max"]))
    except ValueError as e:
        problems.append(f"the sea parameters: {e}")
        return None
    return SeaOverride(waves=waves, wind=wind, current_variation=variation)


def sensor_specs(defaults: Mapping[str, Mapping[str, float]] | None = None) -> list[Spec]:
    """One parameter per sensor field, ``<sensor>.<key>``; defaults from the vehicle file."""
    out = []
    for sensor, sensor_fields in SENSOR_FIELDS.items():
        for f in sensor_fields:
            d = defaults[sensor][f.key] if defaults else f.default
            out.append(Spec(f"{sensor}.{f.key}", float(d), f"{f.description} [{f.unit}]",
                            f.minimum, f.maximum))
    return out


def all_specs(sensor_defaults=None) -> list[Spec]:
    return core_specs() + sensor_specs(sensor_defaults)


def _as_float(spec: Spec, v: Any, problems: list[str]) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        problems.append(f"`{spec.name}` must be a number ({spec.description}); got {v!r}")
        return None
    v = float(v)
    if not math.isfinite(v):
        problems.append(f"`{spec.name}` must be finite; got {v!r}")
        return None
    return v


def check_value(spec: Spec, v: Any) -> tuple[Any, list[str]]:
    """Coerce and range-check one value; returns (value, problems)."""
    problems: list[str] = []
    d = spec.default
    if isinstance(d, bool):
        if not isinstance(v, bool):
            problems.append(f"`{spec.name}` must be true or false; got {v!r}")
        return v, problems
    if isinstance(d, str):
        if not isinstance(v, str):
            problems.append(f"`{spec.name}` must be a string ({spec.description}); got {v!r}")
        elif spec.choices and v not in spec.choices:
            problems.append(f"`{spec.name}` must be one of {', '.join(spec.choices)}; got {v!r}")
        return v, problems
    if isinstance(d, list):
        if not isinstance(v, (list, tuple)) or len(v) != spec.length:
            problems.append(f"`{spec.name}` must be a list of {spec.length} numbers "
                            f"({spec.description}); got {v!r}")
            return v, problems
        out = []
        for i, x in enumerate(v):
            if i in spec.nan_ok and isinstance(x, float) and math.isnan(x):
                out.append(x)
                continue
            x = _as_float(spec, x, problems)
            if x is None:
                return v, problems
            if not spec.minimum <= x <= spec.maximum:
                problems.append(f"`{spec.name}` entries must be in [{spec.minimum:g}, "
                                f"{spec.maximum:g}]; got {list(v)}")
                return v, problems
            out.append(x)
        return tuple(out), problems
    if isinstance(d, int):
        if isinstance(v, bool) or not isinstance(v, int):
            problems.append(f"`{spec.name}` must be an integer ({spec.description}); got {v!r}")
            return v, problems
    else:
        v = _as_float(spec, v, problems)
        if v is None:
            return v, problems
    if spec.minimum is not None and not spec.minimum <= v <= spec.maximum:
        problems.append(f"`{spec.name}` must be in [{spec.minimum:g}, {spec.maximum:g}] "
                        f"({spec.description}); got {v!r}")
    return v, problems


def _config_type(spec: Spec) -> type:
    """The type of ``spec``'s value in NodeConfig: that of its checked, parsed default."""
    value = check_value(spec, spec.default)[0]
    return type(spec.parse(value) if spec.parse else value)


@dataclass(frozen=True)
class NodeConfig(make_dataclass("NodeParameters",
                                [(s.name, _config_type(s)) for s in core_specs()],
                                frozen=True)):
    """The validated node: one field per :func:`core_specs` entry (generated from the table,
    in its order and under its name; ``integration_step`` is the RK4 step used, 1/rate divided
    by ``substeps``), then what :func:`validate` derives: ``substeps`` RK4 steps per physics
    step; ``clock_every``, ``diagnostics_every``, ``lockstep_every`` [physics steps] (1 when
    lockstep is off); ``sensors`` {sensor: {key: value}} and ``sensor_every`` {sensor: steps}
    from the ``<sensor>.<key>`` parameters; ``sea_override`` the
    :class:`~marine_sim.core.environment.SeaOverride` of ``sea:=parameters`` (else None)."""

    substeps: int
    clock_every: int
    diagnostics_every: int
    lockstep_every: int
    sensors: Mapping[str, Mapping[str, float]]
    sensor_every: Mapping[str, int]
    sea_override: Any = None

    @property
    def dt(self) -> float:
        return 1.0 / self.rate


def _divisor(name: str, rate: float, r: float, problems: list[str]) -> int:
    k = rate / r
    n = max(1, round(k))
    if abs(k - n) > 1e-6 * k or r > rate:
        ok = [rate / i for i in range(1, 11) if abs(rate / i - round(rate / i)) < 1e-9]
        problems.append(f"`{name}` = {r:g} Hz must be the physics `rate` ({rate:g} Hz) divided "
                        f"by a whole number, e.g. {', '.join(f'{x:g}' for x in ok[:6])} Hz")
    return n


def hardware_timeout_problem(backend: str, command_timeout: float) -> str | None:
    """Real thrusters must stop when the commands stop: a hardware backend needs a timeout."""
    if backend != "sim" and command_timeout <= 0:
        return (f"`command_timeout` must be > 0 with backend {backend}: real thrusters must "
                "stop when the commands stop")
    return None


def runtime_problems(spec: Spec, value: Any, backend: str) -> list[str]:
    """Problems with setting run-time parameter ``spec`` to ``value``: its own range, and the
    rules that tie it to the start-up parameters (``backend``)."""
    problems = check_value(spec, value)[1]
    if not problems and spec.name == "command_timeout":
        problem = hardware_timeout_problem(backend, float(value))
        problems = [problem] if problem else []
    return problems


def validate(values: Mapping[str, Any], specs: list[Spec] | None = None) -> NodeConfig:
    """All parameter values -> NodeConfig, or ParameterError listing every problem."""
    specs = specs or all_specs()
    problems: list[str] = []
    v: dict[str, Any] = {}
    for s in specs:
        val, p = check_value(s, values.get(s.name, s.default))
        problems += p
        v[s.name] = val
    if problems:
        raise ParameterError(problems)
    rate = v["rate"]
    dt = 1.0 / rate
    h = v["integration_step"] or dt
    if h > dt * (1 + 1e-9):
        problems.append(f"`integration_step` = {h:g} s must be <= 1/rate = {dt:g} s (or 0)")
    substeps = max(1, math.ceil(dt / h - 1e-9))
    every = {}
    for sensor in SENSOR_FIELDS:
        every[sensor] = _divisor(f"{sensor}.rate", rate, v[f"{sensor}.rate"], problems)
    clock_every = _divisor("clock_rate", rate, v["clock_rate"], problems)
    lock_every = _divisor("lockstep_rate", rate, v["lockstep_rate"], problems) \
        if v["lockstep"] else 1
    diag_every = max(1, round(rate / v["diagnostics_rate"]))
    if v["backend"] != "sim" and not v["hardware"]:
        problems.append(f"`hardware` must name a hardware file for backend {v['backend']} "
                        "(e.g. bluerov2_heavy_dronecan; see config/hardware/)")
    if (timeout_problem := hardware_timeout_problem(v["backend"], v["command_timeout"])):
        problems.append(timeout_problem)
    if v["backend"] != "sim" and v["autopilot"] != "none":
        problems.append(f"`autopilot` ({v['autopilot']}) and backend {v['backend']} exclude "
                        "each other: the autopilot drives the simulated thrusters only")
    if v["autopilot_map"] and v["autopilot"] == "none":
        problems.append("`autopilot_map` is set but `autopilot` is none: the map is for an "
                        "autopilot's outputs (set autopilot:=px4 or ardupilot)")
    if v["autopilot"] != "none" and v["lockstep"]:
        problems.append("`lockstep` and `autopilot` exclude each other: the autopilot link is "
                        "the lockstep (each of its frames advances the physics by one frame)")
    if v["seed"] < -1:
        problems.append("`seed` must be >= 0 (deterministic) or -1 (random)")
    from marine_sim.ros.recorder import check_record_path   # ROS-free; creates nothing
    if (record_problem := check_record_path(v["record"])) is not None:
        problems.append(record_problem)
    sea = sea_override(v, problems)
    if problems:
        raise ParameterError(problems)
    sensors = {sensor: {f.key: v[f"{sensor}.{f.key}"] for f in sensor_fields}
               for sensor, sensor_fields in SENSOR_FIELDS.items()}
    v["integration_step"] = dt / substeps          # the step used, not the 0 = "1/rate"
    for s in specs:
        if s.parse is not None:
            v[s.name] = s.parse(v[s.name])
    return NodeConfig(
        **{f.name: v[f.name] for f in fields(NodeConfig) if f.name in v},
        substeps=substeps, clock_every=clock_every, diagnostics_every=diag_every,
        lockstep_every=lock_every, sensors=sensors, sensor_every=every, sea_override=sea)


# ------------------------------------------------------------------------------- rclpy side
def declare(node, specs: list[Spec]) -> dict[str, Any]:
    """Declare every spec on ``node`` (descriptions, ranges, read-only); return the values,
    or raise ParameterError naming every bad one.

    Public rclpy API only, in two passes: each parameter is first declared writable, with
    dynamic typing and without its range, so that a wrong type or an out-of-range value given
    on the command line is read and reported by :func:`check_value` (one clear message)
    instead of refused by an rclpy exception; once every value passed, ``set_descriptor``
    gives each its range and read-only flag (what ``ros2 param describe`` shows).
    """
    from rcl_interfaces.msg import ParameterDescriptor

    values, problems = {}, []
    for s in specs:
        p = node.declare_parameter(s.name, s.default, ParameterDescriptor(
            description=s.description, dynamic_typing=True))
        val = p.value
        if isinstance(val, (list, tuple)) or hasattr(val, "tolist"):
            val = list(val.tolist() if hasattr(val, "tolist") else val)
        values[s.name] = val
        problems += check_value(s, val)[1]
    if problems:
        raise ParameterError(problems)
    for s in specs:
        node.set_descriptor(s.name, descriptor(s))
    return values


def descriptor(s: Spec):
    """The rcl ParameterDescriptor of ``s``: description, choices, range, read-only."""
    from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                    ParameterType)

    desc = ParameterDescriptor(description=s.description, read_only=not s.runtime,
                               dynamic_typing=True)
    if s.choices:
        desc.additional_constraints = "one of: " + ", ".join(s.choices)
    d = s.default
    if isinstance(d, float) and s.minimum is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=float(s.minimum),
                                                        to_value=float(s.maximum))]
    elif isinstance(d, int) and not isinstance(d, bool) and s.minimum is not None:
        desc.integer_range = [IntegerRange(from_value=int(s.minimum),
                                           to_value=int(s.maximum), step=1)]
    desc.type = {bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
                 int: ParameterType.PARAMETER_INTEGER, float: ParameterType.PARAMETER_DOUBLE,
                 list: ParameterType.PARAMETER_DOUBLE_ARRAY}[type(d)]
    return desc


def runner_config(cfg: NodeConfig):
    """The ROS-free runner's configuration from the validated node parameters: every
    RunnerConfig field is the NodeConfig field of the same name except the few below, whose
    units or "off" values differ (a RunnerConfig field the node lacks is an AttributeError
    here, not a silent default)."""
    from marine_sim.runtime.runner import RunnerConfig

    events = dict(cfg.sensor_every)
    events["diagnostics"] = cfg.diagnostics_every
    if cfg.publish_clock:
        events["clock"] = cfg.clock_every
    translated = {
        "events": events,
        "lockstep_every": cfg.lockstep_every if cfg.lockstep else 0,
        "seed": None if cfg.seed < 0 else cfg.seed,
        "seabed_depth": cfg.seabed_depth if cfg.seabed_depth > 0 else math.inf,
        "sea": cfg.sea_override,
    }
    return RunnerConfig(**{f.name: translated[f.name] if f.name in translated
                           else getattr(cfg, f.name) for f in fields(RunnerConfig)})


# ------------------------------------------------------------- what the user gave, checked
#: Parameters rclpy (not this table) declares on every node, and the prefix of its QoS
#: overrides (``qos_overrides./topic.publisher.depth``): given by name, never unknown.
RCLPY_PARAMETERS = ("use_sim_time", "start_type_description_service")
RCLPY_PREFIXES = ("qos_overrides.",)

#: The parameters file shipped for the two nodes (commented; ``make reference`` writes it).
PARAMS_FILE = "config/ros/params.yaml"


def unknown_parameter_problems(given, known) -> list[str]:
    """One problem per name in ``given`` (the parameters set by ``-p`` or a ``--params-file``)
    that is not in ``known`` (nor rclpy's own), with the nearest known name."""
    from marine_sim.schema import closest

    known = set(known) | set(RCLPY_PARAMETERS)
    out = []
    for name in sorted(given):
        if name in known or name.startswith(RCLPY_PREFIXES):
            continue
        out.append(f"unknown parameter `{name}`{closest(name, known)}: this node has no such "
                   f"parameter (every one, described: docs/reference.md or {PARAMS_FILE})")
    return out


def check_given(node, known) -> None:
    """Raise ParameterError naming each parameter given to ``node`` (``-p``, a
    ``--params-file`` entry for it) that it does not declare: a typo would else be silently
    ignored. rclpy keeps what was given for this node in ``Node._parameter_overrides`` (the
    overrides of its global and node-specific arguments, no public accessor)."""
    problems = unknown_parameter_problems(getattr(node, "_parameter_overrides", {}), known)
    if problems:
        raise ParameterError(problems)


def params_file_problems(argv) -> list[str]:
    """Problems with each ``--params-file PATH`` in the ROS arguments of ``argv``, found
    before rcl parses them (which fails with "Failed to parse global arguments" and a
    traceback): a missing or unreadable file, YAML that is not a ROS 2 parameters file
    (``<node name>: {ros__parameters: {...}}``), e.g. a vehicle or hardware file."""
    import yaml

    args, problems, ros = list(argv or []), [], False
    for i, a in enumerate(args):
        if a == "--ros-args":
            ros = True
        elif a == "--":
            ros = False
        if not (ros and a == "--params-file") or i + 1 >= len(args):
            continue
        path = args[i + 1]
        where = f"--params-file {path}"
        try:
            with open(path) as f:
                doc = yaml.safe_load(f)
        except OSError as e:
            problems.append(f"{where}: {e.strerror}")
            continue
        except yaml.YAMLError as e:
            problems.append(f"{where}: not valid YAML: {e}")
            continue
        if isinstance(doc, dict) and doc and all(
                isinstance(v, dict) and "ros__parameters" in v for v in doc.values()):
            continue
        kind, keys = "", set(doc) if isinstance(doc, dict) else set()
        if {"backend", "stale_timeout"} <= keys:
            kind = (f" It is a hardware file: name it with `-p hardware:={path}` instead "
                    "(docs/hardware.md).")
        elif {"rigid_body", "hydrostatics"} & keys:
            kind = (f" It is a vehicle file: name it with `-p vehicle:={path}` instead "
                    "(the vehicle files: config/*.yaml, docs/vehicles.md).")
        problems.append(f"{where} is not a ROS 2 parameters file (a mapping of node names to "
                        "`ros__parameters:` mappings, e.g. `/**/simulator: {ros__parameters: "
                        f"{{rate: 500.0}}}}`; the shipped one: {PARAMS_FILE}).{kind}")
    return problems


def init_ros(rclpy, argv, signal_handler_options, prog: str) -> bool:
    """rclpy.init with ``argv`` (our own signal handling), False after saying why it cannot
    be: a ``--params-file`` that is not a ROS 2 parameters file (a vehicle file, say) is
    named before rcl reads it, and rcl's own refusal of the ROS arguments is one line, not a
    traceback."""
    problems = params_file_problems(argv)
    if not problems:
        try:
            rclpy.init(args=argv, signal_handler_options=signal_handler_options)
            return True
        except Exception as e:  # noqa: BLE001 - rclpy's RCLError: the arguments were refused
            problems = [f"the ROS arguments were refused by rcl: {str(e).splitlines()[0]}"]
    print("\n".join(f"{prog}: {p}" for p in problems) + f"\n{prog}: refusing to start",
          file=sys.stderr, flush=True)
    return False
