"""Vehicle files: YAML -> validated, immutable :class:`Vehicle` (a vehicle is data, not code).

Load by shipped name (``config/<name>.yaml``, e.g. ``uris``) or by path. Everything is
validated once, here; a problem raises :class:`VehicleFileError` naming the file, the dotted key,
what is wrong and the fix. Units SI, body frame FRD (x forward, y starboard, z down) with the
body origin where the file says; coefficients are positive magnitudes (SNAME derivatives
without their minus sign: ``added_mass: [X_udot, ...]`` means M_A = diag(|X_udot|, ...)).

Sections (see docs/vehicles.md): ``name``, ``type`` (submerged | surface),
``description``, ``rigid_body``, ``hydrostatics``, ``added_mass``, ``damping``, optional
``cross_flow_drag``, ``lift_drag``, ``added_mass_coriolis``, ``wind_loads`` and
``wave_excitation`` (surface craft: :func:`_parse_wind_loads`, :func:`_parse_wave_excitation`),
``environment`` (the sea the vehicle runs in unless the run says otherwise:
:func:`marine_sim.core.environment.parse_environment`), and ``thrusters``, ``fins``
(parsed by :mod:`marine_sim.actuators`), ``sensors`` (read by the ROS node), and
``pvs_compatibility`` (Fossen's PythonVehicleSimulator choices, each switchable on its own:
:func:`_parse_pvs`).
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from marine_sim import schema
from marine_sim.actuators import ActuatorSet, parse_actuators
from marine_sim.core.environment import Environment, parse_environment
from marine_sim.core.hydrodynamics import hoerner_drag_coefficient, wing_lift_slope
from marine_sim.core.model import (CrossFlowDrag, HullLiftDrag, HullParams, PvsCompatibility,
                                   SurfaceHydrostatics)
from marine_sim.core.waves import ForceRao, WaveBox
from marine_sim.core.wind import WindLoads
from marine_sim.errors import VehicleFileError
from marine_sim.sensors.config import SensorConfig, parse_sensors

TOP_LEVEL_KEYS = ("name", "type", "description", "rigid_body", "hydrostatics", "added_mass",
                  "damping", "cross_flow_drag", "lift_drag", "added_mass_coriolis",
                  "thrusters", "fins", "sensors", "pvs_compatibility", "wind_loads",
                  "wave_excitation", "environment")
#: pvs_compatibility: switch -> (section, per-part key, value it sets) for the actuator ones
PVS_PART_SWITCHES = {"fin_lift_from_deflection": ("fins", "lift_angle", "deflection"),
                     "fin_flow_at_origin": ("fins", "flow_at", "origin"),
                     "advance_speed_over_ground": ("thrusters", "advance_speed", "over_ground")}
PVS_HULL_SWITCHES = ("cross_flow_end_strips", "rigid_body_coriolis_relative",
                     "restoring_angles_linear")


def config_dir() -> Path:
    """Directory of the shipped vehicle files: $MARINE_SIM_CONFIG_DIR, else the source tree's
    config/, else the ROS share directory (share/marine_sim/config, colcon or pip install)."""
    env = os.environ.get("MARINE_SIM_CONFIG_DIR")
    if env:
        return Path(env)
    source_tree = Path(__file__).resolve().parents[2] / "config"
    if source_tree.is_dir():
        return source_tree
    try:  # installed by colcon: found through the ament index
        from ament_index_python.packages import (PackageNotFoundError,
                                                 get_package_share_directory)

        try:
            share = Path(get_package_share_directory("marine_sim")) / "config"
            if share.is_dir():
                return share
        except PackageNotFoundError:
            pass
    except ImportError:  # no ROS 2 on this Python
        pass
    return Path(sys.prefix) / "share" / "marine_sim" / "config"


def shipped_vehicles() -> list[str]:
    """Names of the vehicle files shipped in ``config/``."""
    return sorted(p.stem for p in config_dir().glob("*.yaml"))


@dataclass(frozen=True)
class Vehicle:
    """A validated vehicle: hull parameters, actuators, sensor mounting and the raw file."""

    name: str
    source: Path
    hull: HullParams
    actuators: ActuatorSet
    sensors: Mapping[str, Any] = field(default_factory=dict)
    raw: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""
    sensor_config: SensorConfig | None = None  # the validated ``sensors:`` section
    environment: Environment | None = None     # the file's ``environment:`` section, if any

    @property
    def surface(self) -> bool:
        return self.hull.surface is not None


def resolve_data_file(name_or_path: str | os.PathLike, directory: Path, error, missing,
                      unknown) -> Path:
    """The path of a data file given as a path (ends in .yaml/.yml, has a separator, or
    exists) or as the name of a file shipped in ``directory``. Raises ``error(text, "",
    message)``: ``missing(names)`` for a path that is not a file, ``unknown(names, closest)``
    for a name that is not shipped (names: the shipped stems; closest: schema.closest's hint)."""
    text = str(name_or_path)
    path = Path(text).expanduser()
    if path.suffix in (".yaml", ".yml") or os.sep in text or path.exists():
        if not path.is_file():
            raise error(text, "", missing(sorted(p.stem for p in directory.glob("*.yaml"))))
        return path
    candidate = directory / f"{text}.yaml"
    if not candidate.is_file():
        names = sorted(p.stem for p in directory.glob("*.yaml"))
        raise error(text, "", unknown(names, schema.closest(text, names)))
    return candidate


def resolve_vehicle_path(name_or_path: str | os.PathLike) -> Path:
    return resolve_data_file(
        name_or_path, config_dir(), VehicleFileError,
        lambda names: "no such vehicle file; give a path to a YAML file or one of the shipped "
                      f"names: {', '.join(names)}",
        lambda names, closest: f"unknown vehicle{closest}; shipped vehicles: "
                               f"{', '.join(names)} (or give a path)")


@schema.reading(VehicleFileError)
def load_vehicle(name_or_path: str | os.PathLike) -> Vehicle:
    """Load and validate a vehicle by shipped name or by path to a YAML file."""
    path = resolve_vehicle_path(name_or_path)
    source = str(path)
    raw = schema.load_yaml(path)
    return parse_vehicle(raw, source, path)


@schema.reading(VehicleFileError)
def parse_vehicle(raw: Any, source: str, path: Path | None = None) -> Vehicle:
    """Validate an already-parsed YAML mapping (``source`` names it in error messages)."""
    schema.check_keys(raw, "", source, required=("name", "rigid_body", "hydrostatics",
                                                   "added_mass", "damping"),
                      optional=[k for k in TOP_LEVEL_KEYS if k not in
                                ("name", "rigid_body", "hydrostatics", "added_mass", "damping")])
    name = schema.string(raw["name"], "name", source)
    kind = schema.string(raw.get("type", "submerged"), "type", source,
                         choices=("submerged", "surface"))
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise VehicleFileError(source, "description", "must be a string")
    pvs, actuator_raw = _parse_pvs(raw, source)
    hull = _parse_hull(raw, source, surface=(kind == "surface"), pvs=pvs)
    actuators = parse_actuators(actuator_raw, source)
    sensors = raw.get("sensors") or {}
    sensor_config = parse_sensors(sensors, source)
    environment = (parse_environment(raw["environment"], source)
                   if raw.get("environment") is not None else None)
    return Vehicle(name=name, source=Path(path) if path else Path(source), hull=hull,
                   actuators=actuators, sensors=sensors, raw=raw, description=description,
                   sensor_config=sensor_config, environment=environment)


def _parse_pvs(raw: Mapping[str, Any], source: str) -> tuple[PvsCompatibility, Mapping]:
    """The optional ``pvs_compatibility:`` section: each of Fossen's PythonVehicleSimulator
    choices (docs/sources.md, PVS quirks) on its own, all false by default (the better model):
    fin_lift_from_deflection, fin_flow_at_origin (every fin's lift_angle: deflection, flow_at:
    origin), advance_speed_over_ground (every thruster's advance_speed: over_ground),
    cross_flow_end_strips, rigid_body_coriolis_relative, restoring_angles_linear (booleans),
    drag_density [kg/m^3] and payload {mass [kg], position [m]} (PVS Otter's payload force).
    Returns the hull's PvsCompatibility and the mapping the actuators are parsed from (the
    per-part keys set; a part that sets one itself to another value is an error)."""
    sect = raw.get("pvs_compatibility")
    if sect is None:
        return PvsCompatibility(), raw
    keys = tuple(PVS_PART_SWITCHES) + PVS_HULL_SWITCHES
    sect = schema.check_keys(sect, "pvs_compatibility", source,
                             optional=keys + ("drag_density", "payload"))
    on = {}
    for k in keys:
        on[k] = sect.get(k, False)
        if not isinstance(on[k], bool):
            raise VehicleFileError(source, f"pvs_compatibility.{k}", "must be true or false, "
                                   f"got {on[k]!r}")
    density = (schema.number(sect["drag_density"], "pvs_compatibility.drag_density", source,
                             strictly_positive=True) if "drag_density" in sect else None)
    parts = {"thrusters": [dict(t) if isinstance(t, Mapping) else t
                           for t in raw.get("thrusters") or []],
             "fins": [dict(f) if isinstance(f, Mapping) else f for f in raw.get("fins") or []]}
    for switch, (section, key, value) in PVS_PART_SWITCHES.items():
        for i, part in enumerate(parts[section] if on[switch] else []):
            if isinstance(part, Mapping) and part.get(key, value) != value:
                raise VehicleFileError(source, f"{section}[{i}].{key}", f"is {part[key]!r} but "
                                       f"pvs_compatibility.{switch} sets {value!r}; remove one")
            if isinstance(part, dict):
                part[key] = value
    payload = schema.check_keys(sect.get("payload", {"mass": 0.0}), "pvs_compatibility.payload",
                                source, required=("mass",), optional=("position",))
    pvs = PvsCompatibility(
        on["cross_flow_end_strips"], on["rigid_body_coriolis_relative"], density,
        on["restoring_angles_linear"],
        schema.number(payload["mass"], "pvs_compatibility.payload.mass", source, minimum=0.0),
        tuple(schema.vector(payload.get("position", [0, 0, 0]), 3,
                            "pvs_compatibility.payload.position", source)))
    return pvs, dict(raw, **{k: v for k, v in parts.items() if k in raw})


def _parse_hull(raw: Mapping[str, Any], source: str, *, surface: bool,
                pvs: PvsCompatibility = PvsCompatibility()) -> HullParams:
    rb = schema.check_keys(raw["rigid_body"], "rigid_body", source,
                           required=("mass", "inertia"), optional=("center_of_gravity",))
    mass = schema.number(rb["mass"], "rigid_body.mass", source, strictly_positive=True)
    inertia = _inertia(rb["inertia"], "rigid_body.inertia", source)
    r_g = schema.vector(rb.get("center_of_gravity", [0, 0, 0]), 3,
                        "rigid_body.center_of_gravity", source)

    weight, buoyancy, volume, r_b, height, surface_hs = _parse_hydrostatics(raw, source,
                                                                             surface)
    added = schema.diag_or_matrix(raw["added_mass"], 6, "added_mass", source)
    if not np.allclose(added, added.T, rtol=1e-9, atol=1e-9):
        raise VehicleFileError(source, "added_mass", "the 6x6 added-mass matrix must be "
                               "symmetric (M_A = M_A^T for an ideal fluid); fix the off-diagonal "
                               "entries")

    d_lin, d_quad, schedule = _parse_damping(raw, source)
    mask = _parse_added_mass_coriolis(raw, source)
    cross_flow = _parse_cross_flow(raw, source)
    lift_drag = _parse_lift_drag(raw, source)
    wind_loads = _parse_wind_loads(raw, source)
    wave_box, force_rao = _parse_wave_excitation(raw, source, surface)

    hull = HullParams(mass=mass, inertia=inertia, center_of_gravity=r_g,
                      center_of_buoyancy=r_b, weight=weight, buoyancy=buoyancy,
                      displaced_volume=volume,
                      added_mass=added, linear_damping=d_lin, quadratic_damping=d_quad,
                      damping_speed_schedule=schedule, added_mass_coriolis_mask=mask,
                      surface=surface_hs, height=height, cross_flow=cross_flow,
                      lift_drag=lift_drag, pvs=pvs, wind_loads=wind_loads, wave_box=wave_box,
                      force_rao=force_rao)
    _check_mass_matrix(hull, source)
    for arr in (inertia, r_g, r_b, added, d_lin, d_quad, schedule, mask):
        arr.setflags(write=False)
    return hull




def _parse_wind_loads(raw, source: str) -> WindLoads | None:
    """``wind_loads: {frontal_area [m^2], lateral_area [m^2], length [m], source, and either
    coefficients: {cx, cy, cn} (Fossen's c_x cos, c_y sin, c_n sin 2 gamma magnitudes) or
    table: {angles [rad, 0..pi], cx, cy, cn}}`` (:mod:`marine_sim.core.wind`)."""
    sect = raw.get("wind_loads")
    if sect is None:
        return None
    key = "wind_loads"
    sect = schema.check_keys(sect, key, source, required=("frontal_area", "lateral_area",
                                                          "length"),
                             optional=("coefficients", "table", "source"))
    areas = {k: schema.number(sect[k], f"{key}.{k}", source, strictly_positive=True)
             for k in ("frontal_area", "lateral_area", "length")}
    if ("coefficients" in sect) == ("table" in sect):
        raise VehicleFileError(source, key, "give either `coefficients` {cx, cy, cn} or "
                               "`table` {angles, cx, cy, cn}")
    cite = sect.get("source", "")
    if not isinstance(cite, str):
        raise VehicleFileError(source, f"{key}.source", "must be a string")
    if "coefficients" in sect:
        c = schema.check_keys(sect["coefficients"], f"{key}.coefficients", source,
                              required=("cx", "cy", "cn"))
        vals = {k: (schema.number(c[k], f"{key}.coefficients.{k}", source, minimum=0.0),)
                for k in ("cx", "cy", "cn")}
        return WindLoads(**areas, **vals, angles=None, source=cite)
    t = schema.check_keys(sect["table"], f"{key}.table", source,
                          required=("angles", "cx", "cy", "cn"))
    angles = np.asarray(t["angles"], dtype=float) if isinstance(t["angles"], list) else None
    if angles is None or angles.ndim != 1 or angles.size < 2:
        raise VehicleFileError(source, f"{key}.table.angles", "must be a list of >= 2 angles")
    angles = schema.vector(t["angles"], angles.size, f"{key}.table.angles", source)
    if np.any(np.diff(angles) <= 0) or angles[0] < 0 or angles[-1] > np.pi + 1e-9:
        raise VehicleFileError(source, f"{key}.table.angles", "must ascend within [0, pi] "
                               "rad (the coefficients are mirrored for the other side)")
    cols = {k: tuple(schema.vector(t[k], angles.size, f"{key}.table.{k}", source))
            for k in ("cx", "cy", "cn")}
    return WindLoads(**areas, **cols, angles=tuple(angles), source=cite)


def _parse_wave_excitation(raw, source: str, surface: bool):
    """``wave_excitation:`` (surface craft) -> (WaveBox or None, ForceRao or None): either
    ``box: {length, beam, draft, center_x}`` [m] for the default Froude-Krylov excitation
    (without the section: from the cross-flow length/draft, the waterplane area and the centre
    of flotation), or ``rao:
    {frequencies [rad/s], headings [rad], amplitude [6][headings][frequencies] (N/m, N m/m),
    phase [6][headings][frequencies] (rad)}`` (:class:`marine_sim.core.waves.ForceRao`)."""
    sect = raw.get("wave_excitation")
    if sect is None:
        return None, None
    key = "wave_excitation"
    if not surface:
        raise VehicleFileError(source, key, "only a surface craft (type: surface) has a wave "
                               "excitation; a submerged vehicle feels the orbital flow itself")
    sect = schema.check_keys(sect, key, source, optional=("box", "rao"))
    if ("box" in sect) == ("rao" in sect):
        raise VehicleFileError(source, key, "give either `box` or `rao`")
    if "box" in sect:
        b = schema.check_keys(sect["box"], f"{key}.box", source,
                              required=("length", "beam", "draft"), optional=("center_x",))
        return WaveBox(**{k: schema.number(b[k], f"{key}.box.{k}", source,
                                           strictly_positive=True)
                          for k in ("length", "beam", "draft")},
                       center_x=schema.number(b.get("center_x", 0.0), f"{key}.box.center_x",
                                              source)), None
    r = schema.check_keys(sect["rao"], f"{key}.rao", source,
                          required=("frequencies", "headings", "amplitude", "phase"))
    freqs = np.asarray(r["frequencies"], dtype=float)
    heads = np.asarray(r["headings"], dtype=float)
    freqs = schema.vector(r["frequencies"], freqs.size, f"{key}.rao.frequencies", source)
    heads = schema.vector(r["headings"], heads.size, f"{key}.rao.headings", source)
    if freqs.size < 1 or np.any(np.diff(freqs) <= 0) or freqs[0] <= 0:
        raise VehicleFileError(source, f"{key}.rao.frequencies", "must ascend, > 0 rad/s")
    if (heads.size < 1 or np.any(np.diff(heads) <= 0) or heads[0] < 0
            or heads[-1] >= 2 * np.pi):
        raise VehicleFileError(source, f"{key}.rao.headings", "must ascend within [0, 2 pi)")
    tables = {}
    for k in ("amplitude", "phase"):
        try:
            arr = np.array(r[k], dtype=float)
        except (TypeError, ValueError):
            arr = np.zeros(0)
        if arr.shape != (6, heads.size, freqs.size) or not np.all(np.isfinite(arr)):
            raise VehicleFileError(source, f"{key}.rao.{k}", "must be 6 x headings x "
                                   f"frequencies = 6 x {heads.size} x {freqs.size} finite "
                                   f"numbers, got shape {list(arr.shape)}")
        arr.setflags(write=False)
        tables[k] = arr
    return None, ForceRao(freqs, heads, tables["amplitude"], tables["phase"])


def _parse_hydrostatics(raw, source: str, surface: bool):
    """(W or None, B or None, displaced volume or None, r_b, height or None, surface
    hydrostatics or None) of the ``hydrostatics:`` section."""
    hs_optional = ("weight", "buoyancy", "displaced_volume", "center_of_buoyancy")
    if surface:
        hs = schema.check_keys(raw["hydrostatics"], "hydrostatics", source,
                               required=("waterplane_area", "gm_t", "gm_l"),
                               optional=hs_optional + ("center_of_flotation_x",))
    else:
        hs = schema.check_keys(raw["hydrostatics"], "hydrostatics", source,
                               optional=hs_optional + ("height",))
    weight = None
    if "weight" in hs:
        weight = schema.number(hs["weight"], "hydrostatics.weight", source,
                               strictly_positive=True)
    if "buoyancy" in hs and "displaced_volume" in hs:
        raise VehicleFileError(source, "hydrostatics.displaced_volume",
                               "give either `buoyancy` [N] or `displaced_volume` [m^3], not both")
    buoyancy = volume = None
    if "buoyancy" in hs:
        buoyancy = schema.number(hs["buoyancy"], "hydrostatics.buoyancy", source, minimum=0.0)
    elif "displaced_volume" in hs:
        volume = schema.number(hs["displaced_volume"], "hydrostatics.displaced_volume", source,
                               strictly_positive=True)
    r_b = schema.vector(hs.get("center_of_buoyancy", [0, 0, 0]), 3,
                        "hydrostatics.center_of_buoyancy", source)
    height = None
    if "height" in hs:
        height = schema.number(hs["height"], "hydrostatics.height", source,
                               strictly_positive=True)
    surface_hs = None
    if surface:
        surface_hs = SurfaceHydrostatics(
            waterplane_area=schema.number(hs["waterplane_area"], "hydrostatics.waterplane_area",
                                          source, strictly_positive=True),
            gm_t=schema.number(hs["gm_t"], "hydrostatics.gm_t", source, strictly_positive=True),
            gm_l=schema.number(hs["gm_l"], "hydrostatics.gm_l", source, strictly_positive=True),
            center_of_flotation_x=schema.number(hs.get("center_of_flotation_x", 0.0),
                                                "hydrostatics.center_of_flotation_x", source))

    return weight, buoyancy, volume, r_b, height, surface_hs


def _parse_damping(raw, source: str):
    """(D_lin, D_quad, speed schedule) of the ``damping:`` section."""
    dmp = schema.check_keys(raw["damping"], "damping", source, required=("linear",),
                            optional=("quadratic", "speed_schedule"))
    d_lin = schema.diag_or_matrix(dmp["linear"], 6, "damping.linear", source)
    d_quad = schema.diag_or_matrix(dmp.get("quadratic", [0] * 6), 6, "damping.quadratic",
                                   source)
    schedule = np.zeros(6)
    if "speed_schedule" in dmp:
        schedule = schema.vector(dmp["speed_schedule"], 6, "damping.speed_schedule", source,
                                 nonnegative=True)

    return d_lin, d_quad, schedule


def _parse_added_mass_coriolis(raw, source: str) -> np.ndarray:
    """The 0/1 mask of C_A(nu_r) entries (``added_mass_coriolis.zeroed_entries``)."""
    mask = np.ones((6, 6))
    if "added_mass_coriolis" in raw:
        amc = schema.check_keys(raw["added_mass_coriolis"], "added_mass_coriolis", source,
                                optional=("zeroed_entries",))
        entries = amc.get("zeroed_entries", [])
        if not isinstance(entries, list):
            raise VehicleFileError(source, "added_mass_coriolis.zeroed_entries",
                                   "must be a list of [row, column] pairs, 1-based")
        for idx, pair in enumerate(entries):
            key = f"added_mass_coriolis.zeroed_entries[{idx}]"
            if (not isinstance(pair, list) or len(pair) != 2
                    or not all(isinstance(v, int) and 1 <= v <= 6 for v in pair)):
                raise VehicleFileError(source, key, f"must be [row, column] with 1 <= row, "
                                       f"column <= 6 (1-based), got {pair!r}")
            mask[pair[0] - 1, pair[1] - 1] = 0.0

    return mask


def _parse_cross_flow(raw, source: str):
    """CrossFlowDrag of the optional ``cross_flow_drag:`` section (None without it)."""
    cross_flow = None
    if "cross_flow_drag" in raw:
        cf = schema.check_keys(raw["cross_flow_drag"], "cross_flow_drag", source,
                               required=("length", "draft"),
                               optional=("beam", "drag_coefficient", "strips"))
        length = schema.number(cf["length"], "cross_flow_drag.length", source,
                               strictly_positive=True)
        draft = schema.number(cf["draft"], "cross_flow_drag.draft", source,
                              strictly_positive=True)
        if ("beam" in cf) == ("drag_coefficient" in cf):
            raise VehicleFileError(source, "cross_flow_drag", "give exactly one of `beam` [m] "
                                   "(C_D from Hoerner's curve at B/2T) or `drag_coefficient`")
        if "beam" in cf:
            cd = hoerner_drag_coefficient(
                schema.number(cf["beam"], "cross_flow_drag.beam", source,
                              strictly_positive=True), draft)
        else:
            cd = schema.number(cf["drag_coefficient"], "cross_flow_drag.drag_coefficient",
                               source, minimum=0.0)
        strips = cf.get("strips", 20)
        if not isinstance(strips, int) or isinstance(strips, bool) or strips < 1:
            raise VehicleFileError(source, "cross_flow_drag.strips",
                                   f"must be an integer >= 1, got {strips!r}")
        cross_flow = CrossFlowDrag(length, draft, cd, strips)

    return cross_flow


def _parse_lift_drag(raw, source: str):
    """HullLiftDrag of the optional ``lift_drag:`` section (None without it)."""
    lift_drag = None
    if "lift_drag" in raw:
        ld = schema.check_keys(raw["lift_drag"], "lift_drag", source,
                               required=("span", "area", "cd0"),
                               optional=("lift_slope", "oswald"))
        span = schema.number(ld["span"], "lift_drag.span", source, strictly_positive=True)
        area = schema.number(ld["area"], "lift_drag.area", source, strictly_positive=True)
        slope = (schema.number(ld["lift_slope"], "lift_drag.lift_slope", source, minimum=0.0)
                 if "lift_slope" in ld else wing_lift_slope(span, area))
        lift_drag = HullLiftDrag(span, area,
                                 schema.number(ld["cd0"], "lift_drag.cd0", source, minimum=0.0),
                                 slope,
                                 schema.number(ld.get("oswald", 0.7), "lift_drag.oswald",
                                               source, strictly_positive=True, maximum=1.0))

    return lift_drag


def _inertia(value: Any, key: str, source: str) -> np.ndarray:
    arr = schema.diag_or_matrix(value, 3, key, source)
    if not np.allclose(arr, arr.T, rtol=1e-9, atol=1e-12):
        raise VehicleFileError(source, key, "the inertia tensor must be symmetric; fix the "
                               "products of inertia")
    eig = np.linalg.eigvalsh(arr)
    if eig.min() <= 0:
        raise VehicleFileError(source, key, "the inertia tensor must be positive definite "
                               f"(principal moments {eig.round(6).tolist()}); check signs and "
                               "units (kg m^2, about the centre of gravity)")
    return arr


def _check_mass_matrix(hull: HullParams, source: str) -> None:
    m = hull.mass_matrix
    if not np.allclose(m, m.T, rtol=1e-9, atol=1e-9):
        raise VehicleFileError(source, "added_mass", "M_RB + M_A is not symmetric")
    eig = np.linalg.eigvalsh(0.5 * (m + m.T))
    if eig.min() <= 1e-12 * max(1.0, eig.max()):
        raise VehicleFileError(source, "added_mass", "M_RB + M_A is not positive definite "
                               f"(eigenvalues {eig.round(6).tolist()}); check the signs of the "
                               "added mass (positive magnitudes) and the inertia")
