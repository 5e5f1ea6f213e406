"""The campaign spec (``marine-sim sweep SPEC.yaml``): parsed and validated into typed parts.

A bad spec raises :class:`SpecError` naming the spec file and the dotted key, as vehicle files
do. Layout (docs/usage.md, "Sweeps")::

    vehicle: uris                  # shipped name, or a path relative to the spec file
    samples: 1000                  # N random draws (per grid point when there are grids)
    seed: 7
    integration_step: 0.001        # RK4 step [s]
    dt: 0.1                        # control (and output) step [s]; zigzag default 0.01
    parameters:                    # dotted vehicle-file keys; list entries as key[i]
      damping.linear[0]: {dist: normal, std: 1.5}        # mean: the file's value by default
      added_mass[5]: {dist: uniform, low: 1.2, high: 1.8}
      rigid_body.mass: {dist: list, values: [29, 30, 31]} # one of the values, equally likely
      thrusters[0].limits.speed: {dist: grid, values: [15, 20]}
    identified: [{file: surge.json, dof: surge}]  # `identify --json`: correlated draws
    environment: {current: [{dist: normal, mean: 0, std: 0.1}, 0, 0], water_density: 1025,
                  waves: {hs: {dist: uniform, low: 0.5, high: 2}, tp: 6},   # JONSWAP
                  wind: {speed: {dist: normal, mean: 8, std: 2}, direction: 0}}
    initial: {u: 1.0, z: 2.0}      # x y z roll pitch yaw u v w p q r (NED/FRD; m, rad, m/s)
    scenario: {type: turning_circle, ...}   # see marine_sim.campaign.scenarios
    metrics: [advance, transfer]   # default: every metric of the scenario
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from marine_sim.campaign.checks import (  # noqa: F401 (SpecError: public)
    SpecError, check_mapping, finite, positive)
from marine_sim.constants import DEFAULT_INTEGRATION_STEP

DISTRIBUTIONS = {"normal": ("std",), "uniform": ("low", "high"), "list": ("values",),
                 "grid": ("values",)}
INITIAL_KEYS = ("x", "y", "z", "roll", "pitch", "yaw", "u", "v", "w", "p", "q", "r")
ENVIRONMENT_KEYS = ("current", "disturbance", "water_density", "waves", "wind")
# the drawable numbers of the sea state and the wind (marine_sim.core.waves.SeaState, a JONSWAP
# sea whose phases follow the sample's seed; marine_sim.core.wind.Wind with Harris gusts)
WAVE_DRAWS = ("hs", "tp", "gamma", "direction")
WIND_DRAWS = ("speed", "direction")
TOP_KEYS = ("vehicle", "samples", "seed", "integration_step", "dt", "parameters", "identified",
            "environment", "initial", "scenario", "metrics", "trajectories")
# The control step's default [s]: a zig-zag's reversal comes up to one step late, so its
# overshoots change with dt (REMUS 100 10/10: up to 20 % from 0.1 s to 0.01 s, <= 4 % from
# 0.01 s to 0.005 s; docs/usage.md); the open-loop scenarios' commands change only at set times.
DEFAULT_DT = {"zigzag": 0.01}
_KEY_PART = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?P<idx>(\[\d+\])*)$")


@dataclass(frozen=True)
class Draw:
    """One scalar to draw per sample. ``dist``: fixed | normal | uniform | list | grid;
    ``args``: mean, std | low, high | values. ``name``: the column name in the results."""

    name: str
    dist: str
    args: dict

    @property
    def varies(self) -> bool:
        if self.dist == "fixed":
            return False
        if self.dist == "normal":
            return self.args["std"] > 0
        if self.dist == "uniform":
            return self.args["high"] > self.args["low"]
        return len(set(self.args["values"])) > 1


@dataclass(frozen=True)
class CorrelatedDraw:
    """Jointly normal draws (an identification's covariance): vehicle keys, means, covariance."""

    names: tuple
    mean: tuple
    covariance: tuple       # rows


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign. ``vehicle_raw``: the vehicle file's mapping (parameters are set in
    a copy of it per sample); ``draws``: vehicle parameters, ``env:``/``init:`` columns."""

    source: str
    vehicle: str
    vehicle_raw: dict
    samples: int
    seed: int
    integration_step: float
    dt: float
    draws: tuple
    correlated: tuple
    scenario: dict
    metrics: tuple
    trajectories: int = 0
    raw: dict = field(default_factory=dict, repr=False)

    @property
    def grid_size(self) -> int:
        return math.prod(len(d.args["values"]) for d in self.draws if d.dist == "grid")

    @property
    def total(self) -> int:
        """Samples in the campaign: ``samples`` per grid point."""
        return self.samples * self.grid_size

    @functools.cached_property      # (set in the instance dict: works on a frozen dataclass)
    def digest(self) -> str:
        """A hash of everything that decides the numbers (``--resume`` checks it)."""
        text = json.dumps([self.raw, self.vehicle_raw, self.dt, self.integration_step],
                          sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_spec(path) -> CampaignSpec:
    """Read and validate a spec file (raises SpecError naming the key)."""
    from marine_sim.errors import VehicleFileError
    from marine_sim.schema import load_yaml

    try:
        raw = load_yaml(path)
    except VehicleFileError as exc:
        raise SpecError(str(path), "", exc.problem) from None
    return parse_spec(raw, str(path), base=Path(path).parent)


def parse_spec(raw: Any, source: str = "<spec>", base: Path | None = None) -> CampaignSpec:
    """Validate an already-parsed spec mapping (``base``: the folder relative paths start in)."""
    from marine_sim.campaign.autopilot_spec import check_vehicle as check_autopilot_vehicle
    from marine_sim.campaign.scenarios import check_scenario

    base = Path(".") if base is None else Path(base)
    check_mapping(raw, "", source, required=("vehicle", "scenario"),
                  optional=[k for k in TOP_KEYS if k not in ("vehicle", "scenario")])
    vehicle, vehicle_raw, act = _vehicle(raw["vehicle"], source, base)
    draws = [_param_draw(key, value, vehicle_raw, source)
             for key, value in (_mapping(raw.get("parameters", {}), "parameters",
                                         source)).items()]
    draws += _environment(raw.get("environment", {}), source)
    draws += _initial(raw.get("initial", {}), source)
    draws += _autopilot_draws(raw["scenario"], source)     # ap.NAME: the autopilot's own
    correlated = tuple(_identified(item, f"identified[{i}]", vehicle_raw, source, base)
                       for i, item in enumerate(_list(raw.get("identified", []), "identified",
                                                      source)))
    names = [d.name for d in draws] + [n for c in correlated for n in c.names]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SpecError(source, dup[0], "drawn twice (in parameters and identified); keep one")
    scenario, metrics = check_scenario(raw["scenario"], raw.get("metrics"), source,
                                       act.n_thrusters, act.n_fins)
    check_autopilot_vehicle(scenario, vehicle, source)
    return CampaignSpec(
        source=source, vehicle=vehicle, vehicle_raw=vehicle_raw,
        samples=_int(raw.get("samples", 1), "samples", source, minimum=1),
        seed=_int(raw.get("seed", 0), "seed", source, minimum=0),
        integration_step=positive(raw.get("integration_step", DEFAULT_INTEGRATION_STEP),
                                  "integration_step", source),
        dt=positive(raw.get("dt", DEFAULT_DT.get(scenario["type"], 0.1)), "dt", source),
        draws=tuple(draws),
        correlated=correlated, scenario=scenario, metrics=metrics,
        trajectories=_int(raw.get("trajectories", 0), "trajectories", source, minimum=0),
        raw=raw)


# ------------------------------------------------------------------------------ vehicle keys
def split_key(key: str, source: str) -> list:
    """``thrusters[0].limits.speed`` -> ['thrusters', 0, 'limits', 'speed']."""
    parts: list = []
    for piece in key.split("."):
        m = _KEY_PART.match(piece)
        if not m:
            raise SpecError(source, f"parameters.{key}", "not a dotted vehicle-file key "
                            "(e.g. damping.linear[0], thrusters[1].limits.speed)")
        parts.append(m.group("name"))
        parts += [int(i) for i in re.findall(r"\[(\d+)\]", m.group("idx"))]
    return parts


def lookup(raw: Any, parts: list, key: str, source: str) -> float:
    """The number at ``parts`` in the vehicle mapping (SpecError naming the key otherwise)."""
    node = raw
    for depth, part in enumerate(parts):
        where = ".".join(str(p) for p in parts[:depth + 1])
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                have = len(node) if isinstance(node, list) else 0
                raise SpecError(source, f"parameters.{key}", f"`{where}`: no entry {part} in the "
                                f"vehicle file (it has {have})")
        elif not isinstance(node, dict) or part not in node:
            from marine_sim.schema import closest

            valid = list(node) if isinstance(node, dict) else []
            raise SpecError(source, f"parameters.{key}", f"`{part}` is not in the vehicle file"
                            f"{closest(str(part), valid)}; keys there: "
                            + ", ".join(map(str, valid)))
        node = node[part]
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise SpecError(source, f"parameters.{key}", f"the vehicle file's value is {node!r}, "
                        "not a number; give an index (e.g. `[0]`) down to one number")
    return float(node)


def assign(raw: Any, parts: list, value: float) -> None:
    """Set the number at ``parts`` in the (copied) vehicle mapping."""
    node = raw
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = float(value)


# ------------------------------------------------------------------------------ sections
def _vehicle(value: Any, source: str, base: Path):
    from marine_sim.errors import VehicleFileError
    from marine_sim.schema import load_yaml
    from marine_sim.vehicle.file import load_vehicle, resolve_vehicle_path

    if not isinstance(value, str) or not value:
        raise SpecError(source, "vehicle", f"must be a vehicle name or file, got {value!r}")
    candidate = base / value
    name = str(candidate) if candidate.suffix in (".yaml", ".yml") or candidate.is_file() else value
    try:
        path = resolve_vehicle_path(name)
        vehicle = load_vehicle(path)
    except VehicleFileError as exc:
        raise SpecError(source, "vehicle", str(exc)) from None
    return str(path), load_yaml(path), vehicle.actuators


def _param_draw(key: str, value: Any, vehicle_raw: dict, source: str) -> Draw:
    parts = split_key(str(key), source)
    nominal = lookup(vehicle_raw, parts, str(key), source)
    return _draw(value, f"parameters.{key}", str(key), source, default_mean=nominal)


def _draw(value: Any, where: str, name: str, source: str, default_mean=None) -> Draw:
    """A number (fixed) or ``{dist: ..., ...}``."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return Draw(name, "fixed", {"value": finite(value, where, source)})
    if not isinstance(value, dict) or "dist" not in value:
        raise SpecError(source, where, "must be a number or {dist: normal|uniform|list|grid, "
                        f"...}}, got {value!r}")
    dist = value["dist"]
    if dist not in DISTRIBUTIONS:
        from marine_sim.schema import closest

        raise SpecError(source, f"{where}.dist", f"unknown distribution {dist!r}"
                        f"{closest(str(dist), DISTRIBUTIONS)}; one of {', '.join(DISTRIBUTIONS)}")
    optional = ("mean",) if dist == "normal" else ()
    check_mapping(value, where, source, required=("dist",) + DISTRIBUTIONS[dist],
                   optional=optional)
    if dist == "normal":
        mean = value.get("mean", default_mean)
        if mean is None:
            raise SpecError(source, f"{where}.mean", "missing; give the mean")
        std = finite(value["std"], f"{where}.std", source)
        if std < 0:
            raise SpecError(source, f"{where}.std", f"must be >= 0, got {std}")
        return Draw(name, dist, {"mean": finite(mean, f"{where}.mean", source), "std": std})
    if dist == "uniform":
        low = finite(value["low"], f"{where}.low", source)
        high = finite(value["high"], f"{where}.high", source)
        if high < low:
            raise SpecError(source, f"{where}.high", f"must be >= low ({low}), got {high}")
        return Draw(name, dist, {"low": low, "high": high})
    values = _list(value["values"], f"{where}.values", source)
    if not values:
        raise SpecError(source, f"{where}.values", "must list at least one number")
    return Draw(name, dist, {"values": tuple(finite(v, f"{where}.values[{i}]", source)
                                             for i, v in enumerate(values))})


def _autopilot_draws(scenario: Any, source: str) -> list:
    """An autopilot scenario's parameter draws (``ap.NAME`` columns), in spec order."""
    from marine_sim.campaign.autopilot_spec import PARAM_PREFIX, is_autopilot

    params = scenario.get("parameters") if is_autopilot(scenario) else None
    if not isinstance(params, dict):
        return []         # none, or not a mapping: check_scenario names the key
    return [_draw(v, f"scenario.parameters.{k}", f"{PARAM_PREFIX}{k}", source)
            for k, v in params.items()]


def _environment(value: Any, source: str) -> list:
    env = check_mapping(value, "environment", source, optional=ENVIRONMENT_KEYS)
    draws = []
    for key, size in (("current", 3), ("disturbance", 6)):
        if key in env:
            items = _list(env[key], f"environment.{key}", source)
            if len(items) != size:
                what = ("N, E, D [m/s]" if size == 3
                        else "F_N, F_E, F_D [N], M_N, M_E, M_D [N m]")
                raise SpecError(source, f"environment.{key}", f"must list {size} entries "
                                f"({what}), got {len(items)}")
            draws += [_draw(v, f"environment.{key}[{i}]", f"env.{key}[{i}]", source)
                      for i, v in enumerate(items)]
    if "water_density" in env:
        draws.append(_draw(env["water_density"], "environment.water_density",
                           "env.water_density", source))
    for key, fields, required in (("waves", WAVE_DRAWS, ("hs", "tp")),
                                  ("wind", WIND_DRAWS, ("speed",))):
        if key in env:
            sect = check_mapping(env[key], f"environment.{key}", source, required=required,
                                 optional=[f for f in fields if f not in required])
            draws += [_draw(sect[f], f"environment.{key}.{f}", f"env.{key}.{f}", source)
                      for f in fields if f in sect]
    return draws


def _initial(value: Any, source: str) -> list:
    init = check_mapping(value, "initial", source, optional=INITIAL_KEYS)
    return [_draw(init[k], f"initial.{k}", f"init.{k}", source) for k in INITIAL_KEYS if k in init]


# identify --json keys -> vehicle-file entries (index = the DOF's)
_IDENTIFIED = {"mass_eff": "added_mass", "linear_damping": "damping.linear",
               "quadratic_damping": "damping.quadratic"}
_CORE = {"mass_eff": "gamma", "linear_damping": "alpha", "quadratic_damping": "beta"}
DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _identified(item: Any, where: str, vehicle_raw: dict, source: str, base: Path):
    """Jointly normal added mass and damping of one DOF from an ``identify --json`` result:
    its ``covariance`` (names, matrix) when present, else independent with the ``_std``s.
    mass_eff is m_eff = M_RB,ii + M_A,ii, so the drawn added mass is m_eff - M_RB,ii. Default
    terms: those the identification found significant (gamma, alpha, beta)."""
    from marine_sim.errors import VehicleFileError
    from marine_sim.vehicle.file import parse_vehicle

    cfg = check_mapping(item, where, source, required=("file", "dof"),
                         optional=("method", "terms"))
    dof = cfg["dof"]
    if dof not in DOFS:
        raise SpecError(source, f"{where}.dof", f"must be one of {', '.join(DOFS)}, got {dof!r}")
    i = DOFS.index(dof)
    path = base / str(cfg["file"])
    try:
        result = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise SpecError(source, f"{where}.file", f"cannot read an identify --json result "
                        f"from {path}: {exc}") from None
    if "method" in cfg or ("mass_eff" not in result and len(result) == 2):
        result = result.get(cfg.get("method", "integral"), result)
    significant = result.get("significant", {})
    terms = cfg.get("terms", [k for k in _IDENTIFIED if isinstance(result.get(k), (int, float))
                              and significant.get(_CORE[k], True)])
    for t in terms:
        if t not in _IDENTIFIED or not isinstance(result.get(t), (int, float)):
            raise SpecError(source, f"{where}.terms", f"{t!r} is not a number in {path} "
                            f"(terms: {', '.join(_IDENTIFIED)})")
    try:
        rigid = parse_vehicle(vehicle_raw, "vehicle").hull.rigid_body_mass[i, i]
    except VehicleFileError as exc:
        raise SpecError(source, "vehicle", str(exc)) from None
    names, mean = [], []
    for t in terms:
        key = f"{_IDENTIFIED[t]}[{i}]"
        lookup(vehicle_raw, split_key(key, source), key, source)   # the file has the entry
        names.append(key)
        mean.append(float(result[t]) - (float(rigid) if t == "mass_eff" else 0.0))
    cov = _covariance(result, terms, where, source)
    return CorrelatedDraw(tuple(names), tuple(mean), tuple(tuple(r) for r in cov))


def _covariance(result: dict, terms: list, where: str, source: str) -> list:
    import numpy as np

    cov = result.get("covariance")
    if cov is None:
        stds = [float(result.get(f"{t}_std") or 0.0) for t in terms]
        return np.diag(np.square(stds)).tolist()
    names = list(cov.get("names", []))
    missing = [t for t in terms if t not in names]
    if missing:
        raise SpecError(source, f"{where}.file", f"its covariance has no {missing[0]!r}")
    idx = [names.index(t) for t in terms]
    mat = np.asarray(cov["matrix"], dtype=float)[np.ix_(idx, idx)]
    if not np.all(np.isfinite(mat)) or np.linalg.eigvalsh(0.5 * (mat + mat.T)).min() < \
            -1e-12 * max(1.0, float(np.abs(mat).max())):
        raise SpecError(source, f"{where}.file", "its covariance is not positive semi-definite")
    return mat.tolist()


# ------------------------------------------------------------------------------ small checks
def _mapping(value, key, source) -> dict:
    return check_mapping(value, key, source, optional=list(value) if isinstance(value, dict)
                          else ())


def _list(value, key, source) -> list:
    if not isinstance(value, list):
        raise SpecError(source, key, f"must be a list, got {value!r}")
    return value


def _int(value, key, source, minimum=0) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise SpecError(source, key, f"must be an integer >= {minimum}, got {value!r}")
    return value
