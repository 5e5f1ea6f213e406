"""Parsing and validation of a vehicle file's ``thrusters:`` and ``fins:`` into typed parts.

Each section parser returns its typed part (:mod:`marine_sim.actuators.parts`: Limits, Motor,
Propeller, Esc, then the Thruster or Fin); the kernels' tables are computed from those parts
(:mod:`marine_sim.actuators.layout`), never here.

The schema (keys, units, defaults) is the docstring of :mod:`marine_sim.actuators.config`.
Every bad entry raises :class:`~marine_sim.errors.VehicleFileError` naming the file, the dotted
key (``thrusters[2].propeller.diameter``) and the fix.
"""
from __future__ import annotations

import math
import re
from typing import Any, Mapping

import numpy as np

from marine_sim import schema
from marine_sim.actuators.layout import ESC_OUTPUT_CODES, LIFT_ANGLE_CODES, MOTOR_CODES
from marine_sim.actuators.parts import Esc, Fin, Limits, Motor, Propeller, Thruster
from marine_sim.constants import WATER_DENSITY
from marine_sim.errors import VehicleFileError

# the choices are the code tables' names (one declaration of each code: actuators/layout.py)
MOTOR_MODELS = tuple(MOTOR_CODES)
ESC_OUTPUTS = tuple(ESC_OUTPUT_CODES)
LIFT_ANGLES = tuple(LIFT_ANGLE_CODES)
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
DEFAULT_TIME_CONSTANT = 0.05  # s, dc speed loop / static reporting lag

THRUSTER_KEYS = ("name", "position", "direction", "spin", "reaction_torque_scale", "propeller",
                 "motor", "limits", "dead_zone", "esc", "allocation_weight", "thrust_efficiency",
                 "advance_speed")
PROP_ND_KEYS = ("diameter", "kt", "kt_reverse", "kq", "kq_reverse", "wake_fraction",
                "thrust_deduction")
PROP_DIM_KEYS = ("thrust_coefficient", "advance_coefficient", "torque_coefficient",
                 "torque_advance_coefficient", "reference_density", "wake_fraction",
                 "thrust_deduction")
MOTOR_KEYS = {"dc": ("model", "resistance", "motor_constant", "inertia", "friction",
                     "time_constant"),
              "lag": ("model", "time_constant", "speed_per_volt"),
              "static": ("model", "thrust_per_volt_squared", "time_constant")}
LIMIT_KEYS = ("speed", "voltage", "current")
ESC_KEYS = ("pwm_min", "pwm_max", "neutral", "deadband", "output", "supply_voltage")
FIN_KEYS = ("name", "position", "axis", "chord", "area", "cl_alpha", "stall_angle", "cd0",
            "induced_drag", "max_deflection", "max_rate", "time_constant", "lift_angle", "flow_at")


def parse_parts(raw: Mapping[str, Any], source: str) -> tuple[list, list]:
    """([Thruster], [Fin]) from the ``thrusters:`` and ``fins:`` lists of a vehicle mapping."""
    if not isinstance(raw, Mapping):
        raise VehicleFileError(source, "", "must be a mapping (a vehicle file)")
    thr_raw = raw.get("thrusters") or []
    fin_raw = raw.get("fins") or []
    for key, lst in (("thrusters", thr_raw), ("fins", fin_raw)):
        if not isinstance(lst, list):
            raise VehicleFileError(source, key, "must be a list of entries (`- name: ...`)")
    names: dict[str, str] = {}
    thrusters, fins = [], []
    for i, entry in enumerate(thr_raw):
        t = _parse_thruster(entry, f"thrusters[{i}]", source)
        _unique(t.name, f"thrusters[{i}].name", names, source)
        thrusters.append(t)
    for j, entry in enumerate(fin_raw):
        f = _parse_fin(entry, f"fins[{j}]", source)
        _unique(f.name, f"fins[{j}].name", names, source)
        fins.append(f)
    return thrusters, fins


def _unique(name, key, names, source):
    if name in names:
        raise VehicleFileError(source, key, f"duplicate name `{name}` (already used by "
                               f"{names[name]}); give every thruster and fin its own name")
    names[name] = key.rsplit(".", 1)[0]


def _name(entry, key, source):
    nm = schema.string(entry.get("name"), f"{key}.name", source) if "name" in entry else None
    if nm is None:
        raise VehicleFileError(source, f"{key}.name", "missing required key; add a name")
    if not _NAME_RE.match(nm):
        raise VehicleFileError(source, f"{key}.name", f"`{nm}` must match [A-Za-z_][A-Za-z0-9_]* "
                               "(it becomes a CSV column and a ROS name)")
    return nm


def _unit(value, key, source):
    v = schema.vector(value, 3, key, source)
    norm = float(np.linalg.norm(v))
    if norm < 1e-9:
        raise VehicleFileError(source, key, f"direction must not be zero, got {v.tolist()}; give "
                               "the way the force acts, e.g. [1, 0, 0] for forward")
    return v / norm


def _pair(value, key, source, *, positive=False, nonnegative=False):
    """Scalar (both branches) or [forward, reverse]."""
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise VehicleFileError(source, key, f"must be a number or [forward, reverse], got "
                                   f"{len(value)} values")
        vals = [schema.number(v, f"{key}[{n}]", source, strictly_positive=positive,
                              minimum=0.0 if nonnegative else None) for n, v in enumerate(value)]
        return vals[0], vals[1]
    v = schema.number(value, key, source, strictly_positive=positive,
                      minimum=0.0 if nonnegative else None)
    return v, v


def _coeffs(value, key, source, *, first_positive=False):
    """[a, b] of K(J0) = a + b J0."""
    v = schema.vector(value, 2, key, source)
    if first_positive and v[0] <= 0:
        raise VehicleFileError(source, f"{key}[0]", f"K_T(0) must be > 0, got {v[0]!r} (a "
                               "propeller that gives no bollard thrust)")
    return float(v[0]), float(v[1])


def _parse_thruster(entry, key, source) -> Thruster:
    if not isinstance(entry, Mapping):
        raise VehicleFileError(source, key, "must be a mapping (name, position, direction, ...)")
    schema.check_keys(entry, key, source, required=("name", "position", "direction", "motor",
                                                     "limits"),
                      optional=[k for k in THRUSTER_KEYS if k not in
                                ("name", "position", "direction", "motor", "limits")])
    name = _name(entry, key, source)
    pos = schema.vector(entry["position"], 3, f"{key}.position", source)
    d = _unit(entry["direction"], f"{key}.direction", source)
    spin = entry.get("spin", 0)
    if spin not in (-1, 0, 1) or isinstance(spin, bool):
        raise VehicleFileError(source, f"{key}.spin", f"must be +1, -1 or 0, got {spin!r}")
    scale = schema.number(entry.get("reaction_torque_scale", 1.0),
                          f"{key}.reaction_torque_scale", source, minimum=0.0)
    weight = schema.number(entry.get("allocation_weight", 1.0),
                           f"{key}.allocation_weight", source, strictly_positive=True)
    efficiency = _parse_efficiency(entry, key, source)
    over_ground = schema.string(entry.get("advance_speed", "water"), f"{key}.advance_speed",
                                source, choices=("water", "over_ground")) == "over_ground"
    limits = _parse_limits(entry, key, source)
    motor, prop = _parse_motor(entry, key, source, limits)
    if prop is None:        # a static map is its own propeller; dc and lag need one
        if "propeller" not in entry:
            raise VehicleFileError(source, f"{key}.propeller", "missing; give diameter + kt "
                                   "(+ kq), or thrust_coefficient [N/(rev/s)^2]")
        prop = _parse_propeller(entry["propeller"], f"{key}.propeller", source)
    voltage_ok = _takes_voltage(motor, limits)
    esc, modes = _parse_esc(entry, key, source, limits.voltage, voltage_ok)
    return Thruster(name=name, position=pos, direction=d, reaction=spin * scale,
                    propeller=prop, motor=motor, limits=limits, esc=esc,
                    allocation_weight=weight, modes=tuple(modes), efficiency=efficiency,
                    advance_over_ground=over_ground)


def _takes_voltage(motor: Motor, limits: Limits) -> bool:
    """Whether the motor takes a terminal voltage: a dc motor with a voltage limit, or a lag or
    static motor with a speed per volt (given, or n_max / V_max)."""
    if motor.model == "dc":
        return math.isfinite(limits.voltage)
    return motor.speed_per_volt[0] > 0.0


def _parse_efficiency(entry, key, source) -> tuple:
    """``thrust_efficiency``: eta (both directions) or [eta+, eta-], each in (0, 1]; eta+ for
    thrust along ``direction``, eta- against it. Default 1 (no loss)."""
    k = f"{key}.thrust_efficiency"
    value = entry.get("thrust_efficiency", 1.0)
    etas = _pair(value, k, source, positive=True)
    for n, eta in enumerate(etas):
        if eta > 1.0:
            at = f"{k}[{n}]" if isinstance(value, (list, tuple)) else k
            raise VehicleFileError(source, at, f"must be in (0, 1], got {eta!r}: the fraction "
                                   "of the propeller thrust the hull receives "
                                   "([along direction, against it]; 1 = no loss)")
    return etas


def _parse_limits(entry, key, source) -> Limits:
    """The thruster's ``limits:`` (voltage and current inf = none) and ``dead_zone``."""
    lim = schema.check_keys(entry["limits"], f"{key}.limits", source, required=("speed",),
                            optional=("voltage", "current"))
    speed = _pair(lim["speed"], f"{key}.limits.speed", source, positive=True)
    vmax = (schema.number(lim["voltage"], f"{key}.limits.voltage", source,
                          strictly_positive=True) if "voltage" in lim else math.inf)
    imax = (schema.number(lim["current"], f"{key}.limits.current", source,
                          strictly_positive=True) if "current" in lim else math.inf)
    dead_zone = schema.number(entry.get("dead_zone", 0.0), f"{key}.dead_zone", source,
                              minimum=0.0)
    return Limits(speed=speed, voltage=vmax, current=imax, dead_zone=dead_zone)


def _parse_static_map(entry, mot, key, source, limits: Limits, time_constant: float) -> tuple:
    """A ``static`` motor: thrust = C_t V|V| (the propeller included) -> (Motor, Propeller):
    n = kv V with kv = n_max / V_max, and the propeller coefficients that give C_t V|V|."""
    mk = f"{key}.motor"
    vmax = limits.voltage
    if "thrust_per_volt_squared" not in mot:
        raise VehicleFileError(source, f"{mk}.thrust_per_volt_squared", "missing; the static "
                               "map thrust = C_t V|V| needs [C_t, C_t_reverse] [N/V^2]")
    if not math.isfinite(vmax):
        raise VehicleFileError(source, f"{key}.limits.voltage", "missing; a static motor map "
                               "needs the voltage limit [V]")
    if "propeller" in entry:
        raise VehicleFileError(source, f"{key}.propeller", "a static motor map already "
                               "includes the propeller (thrust = C_t V|V|); remove the "
                               "propeller section or use motor model lag/dc")
    ctf, ctr = _pair(mot["thrust_per_volt_squared"], f"{mk}.thrust_per_volt_squared",
                     source, positive=True)
    kvf, kvr = limits.speed[0] / vmax, limits.speed[1] / vmax
    rho_ref = 1025.0  # any value: T = rho (C_t/(kv^2 rho_ref)) n|n| at rho = rho_ref
    prop = Propeller(thrust=(ctf / (kvf * kvf * rho_ref), ctr / (kvr * kvr * rho_ref)),
                     thrust_advance=(0.0, 0.0), torque=(0.0, 0.0), torque_advance=(0.0, 0.0))
    return Motor(model="static", time_constant=time_constant, speed_per_volt=(kvf, kvr)), prop


def _parse_motor(entry, key, source, limits: Limits) -> tuple:
    """The thruster's ``motor:`` section -> (Motor, the Propeller of a static map, else
    None)."""
    mot = entry["motor"]
    if not isinstance(mot, Mapping) or "model" not in mot:
        raise VehicleFileError(source, f"{key}.motor.model", "missing; set model: dc | lag | "
                               "static")
    model = schema.string(mot["model"], f"{key}.motor.model", source,
                          choices=MOTOR_MODELS)
    schema.check_keys(mot, f"{key}.motor", source, required=("model",),
                      optional=MOTOR_KEYS[model][1:])
    mk = f"{key}.motor"
    if "time_constant" in mot:
        tc = schema.number(mot["time_constant"], f"{mk}.time_constant", source,
                           strictly_positive=True)
    elif model == "lag":
        raise VehicleFileError(source, f"{mk}.time_constant", "missing; a lag motor needs its "
                               "time constant [s]")
    else:
        tc = DEFAULT_TIME_CONSTANT
    if model == "static":
        return _parse_static_map(entry, mot, key, source, limits, tc)
    if model == "dc":
        dc = {}
        for k in ("resistance", "motor_constant", "inertia"):
            if k not in mot:
                raise VehicleFileError(source, f"{mk}.{k}", f"missing; a dc motor needs {k}")
            dc[k] = schema.number(mot[k], f"{mk}.{k}", source, strictly_positive=True)
        dc["friction"] = schema.number(mot.get("friction", 0.0), f"{mk}.friction", source,
                                       minimum=0.0)
        return Motor(model="dc", time_constant=tc, **dc), None
    kv = (0.0, 0.0)             # lag: no voltage input without a speed per volt
    if "speed_per_volt" in mot:
        kv = _pair(mot["speed_per_volt"], f"{mk}.speed_per_volt", source, positive=True)
    elif math.isfinite(limits.voltage):
        kv = limits.speed[0] / limits.voltage, limits.speed[1] / limits.voltage
    return Motor(model="lag", time_constant=tc, speed_per_volt=kv), None


def _parse_esc(entry, key, source, vmax, voltage_ok) -> tuple:
    """The thruster's ``esc:`` section -> (Esc, the command modes the thruster accepts)."""
    esc = schema.check_keys(entry.get("esc", {}) or {}, f"{key}.esc", source, optional=ESC_KEYS)
    ek = f"{key}.esc"
    pmin = schema.number(esc.get("pwm_min", 1100), f"{ek}.pwm_min", source)
    pmax = schema.number(esc.get("pwm_max", 1900), f"{ek}.pwm_max", source)
    neut = schema.number(esc.get("neutral", 1500), f"{ek}.neutral", source)
    db = schema.number(esc.get("deadband", 0), f"{ek}.deadband", source, minimum=0.0)
    if not (pmin < neut < pmax):
        raise VehicleFileError(source, ek, f"need pwm_min < neutral < pwm_max, got {pmin}, "
                               f"{neut}, {pmax}")
    if db >= min(neut - pmin, pmax - neut):
        raise VehicleFileError(source, f"{ek}.deadband", f"{db} us leaves no range between "
                               "neutral and the PWM limits; make it smaller")
    out = schema.string(esc.get("output", "voltage" if voltage_ok else "speed"),
                        f"{ek}.output", source, choices=ESC_OUTPUTS)
    supply = vmax
    if "supply_voltage" in esc:
        supply = schema.number(esc["supply_voltage"], f"{ek}.supply_voltage", source,
                               strictly_positive=True)
    if out == "voltage" and not voltage_ok:
        raise VehicleFileError(source, f"{ek}.output", "`voltage` needs a motor that takes a "
                               "voltage (dc, static, or lag with speed_per_volt) and "
                               "limits.voltage; or set output: speed")
    modes = ["thrust", "rpm"]
    if voltage_ok:
        modes.append("voltage")
    if out == "speed" or (voltage_ok and math.isfinite(supply)):
        modes += ["pwm", "normalized"]
    esc_part = Esc(pwm_min=pmin, pwm_max=pmax, neutral=neut, deadband=db, output=out,
                   supply_voltage=supply if math.isfinite(supply) else 0.0)
    return esc_part, modes


def _parse_propeller(prop, key, source) -> Propeller:
    """The ``propeller:`` section, either form, as T/rho and Q/rho coefficients."""
    if not isinstance(prop, Mapping):
        raise VehicleFileError(source, key, "must be a mapping (diameter + kt, or "
                               "thrust_coefficient)")
    if "diameter" in prop or "kt" in prop:
        schema.check_keys(prop, key, source, required=("diameter", "kt"),
                          optional=[k for k in PROP_ND_KEYS if k not in ("diameter", "kt")])
        dia = schema.number(prop["diameter"], f"{key}.diameter", source)
        if dia <= 0:
            raise VehicleFileError(source, f"{key}.diameter", f"must be > 0 m, got {dia!r} "
                                   "(the propeller diameter, a length)")
        a, b = _coeffs(prop["kt"], f"{key}.kt", source, first_positive=True)
        ar, br = (_coeffs(prop["kt_reverse"], f"{key}.kt_reverse", source, first_positive=True)
                  if "kt_reverse" in prop else (a, b))
        qa, qb = _coeffs(prop["kq"], f"{key}.kq", source) if "kq" in prop else (0.0, 0.0)
        qar, qbr = (_coeffs(prop["kq_reverse"], f"{key}.kq_reverse", source)
                    if "kq_reverse" in prop else (qa, qb))
        d4, d3, d5 = dia ** 4, dia ** 3, dia ** 5
        coeffs = dict(thrust=(d4 * a, d4 * ar), thrust_advance=(d3 * b, d3 * br),
                      torque=(d5 * qa, d5 * qar), torque_advance=(d4 * qb, d4 * qbr))
    elif "thrust_coefficient" in prop:
        schema.check_keys(prop, key, source, required=("thrust_coefficient",),
                          optional=[k for k in PROP_DIM_KEYS if k != "thrust_coefficient"])
        dia = None
        rho = schema.number(prop.get("reference_density", WATER_DENSITY), f"{key}.reference_density",
                            source, strictly_positive=True)
        kf, kr = _pair(prop["thrust_coefficient"], f"{key}.thrust_coefficient", source,
                       positive=True)
        cf, cr = _pair(prop.get("advance_coefficient", 0.0), f"{key}.advance_coefficient",
                       source)
        qf, qr = _pair(prop.get("torque_coefficient", 0.0), f"{key}.torque_coefficient",
                       source, nonnegative=True)
        qcf, qcr = _pair(prop.get("torque_advance_coefficient", 0.0),
                         f"{key}.torque_advance_coefficient", source)
        coeffs = dict(thrust=(kf / rho, kr / rho), thrust_advance=(-cf / rho, -cr / rho),
                      torque=(qf / rho, qr / rho), torque_advance=(-qcf / rho, -qcr / rho))
    else:
        unknown = [k for k in prop if k not in PROP_ND_KEYS + PROP_DIM_KEYS]
        if unknown:
            schema.check_keys(prop, key, source, optional=PROP_ND_KEYS + PROP_DIM_KEYS)
        raise VehicleFileError(source, key, "give either diameter + kt [a, b] (K_T = a + b J0) "
                               "or thrust_coefficient [N/(rev/s)^2]")
    wake = schema.number(prop.get("wake_fraction", 0.0), f"{key}.wake_fraction", source,
                         minimum=0.0)
    if wake >= 1.0:
        raise VehicleFileError(source, f"{key}.wake_fraction", "must be in [0, 1)")
    deduction = schema.number(prop.get("thrust_deduction", 0.0), f"{key}.thrust_deduction",
                              source, minimum=0.0)
    if deduction >= 1.0:
        raise VehicleFileError(source, f"{key}.thrust_deduction", "must be in [0, 1)")
    return Propeller(**coeffs, wake_fraction=wake, thrust_deduction=deduction, diameter=dia)


def _parse_fin(entry, key, source) -> Fin:
    if not isinstance(entry, Mapping):
        raise VehicleFileError(source, key, "must be a mapping (name, position, axis, ...)")
    req = ("name", "position", "axis", "area", "cl_alpha", "max_deflection", "time_constant")
    schema.check_keys(entry, key, source, required=req,
                      optional=[k for k in FIN_KEYS if k not in req])
    name = _name(entry, key, source)
    pos = schema.vector(entry["position"], 3, f"{key}.position", source)
    a = _unit(entry["axis"], f"{key}.axis", source)
    c = _unit(entry.get("chord", [-1.0, 0.0, 0.0]), f"{key}.chord", source)
    if abs(float(a @ c)) > 1e-3:
        raise VehicleFileError(source, f"{key}.chord", f"must be perpendicular to the axis "
                               f"{a.tolist()}; got {c.tolist()} (dot {float(a @ c):.3g})")
    c = c - (a @ c) * a
    c /= np.linalg.norm(c)

    def num(k, default=None, **kw):
        value = entry[k] if default is None else entry.get(k, default)
        return schema.number(value, f"{key}.{k}", source, **kw)

    area = num("area", strictly_positive=True)
    cl_alpha = num("cl_alpha", strictly_positive=True)
    stall = num("stall_angle", strictly_positive=True) if "stall_angle" in entry else math.pi / 4
    if stall > math.pi / 4 + 1e-12:
        raise VehicleFileError(source, f"{key}.stall_angle", f"must be <= pi/4 rad (45 deg), got "
                               f"{stall!r}; angles are in radians")
    cd0 = num("cd0", 0.0, minimum=0.0)
    induced_drag = num("induced_drag", 0.0, minimum=0.0)
    dmax = num("max_deflection", strictly_positive=True)
    if dmax > math.pi / 2:
        raise VehicleFileError(source, f"{key}.max_deflection", f"must be <= pi/2 rad, got "
                               f"{dmax!r}; angles are in radians")
    max_rate = num("max_rate", strictly_positive=True) if "max_rate" in entry else math.inf
    servo = num("time_constant", strictly_positive=True)
    lift = schema.string(entry.get("lift_angle", "effective"), f"{key}.lift_angle", source,
                         choices=LIFT_ANGLES)
    at_origin = schema.string(entry.get("flow_at", "fin"), f"{key}.flow_at", source,
                              choices=("fin", "origin")) == "origin"
    return Fin(name=name, position=pos, axis=a, chord=c, area=area, cl_alpha=cl_alpha,
               stall_angle=stall, cd0=cd0, induced_drag=induced_drag, max_deflection=dmax,
               max_rate=max_rate, time_constant=servo, lift_angle=lift,
               flow_at_origin=at_origin)
