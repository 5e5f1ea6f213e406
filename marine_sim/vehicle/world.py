"""World files: several vehicles in one environment, on one clock and one TF tree.

A world file (``config/worlds/<name>.yaml``; :func:`load_world` by shipped name or path)::

    frame: world                    # the shared world frame's id (default "world")
    environment:                    # all optional
      water_density: 1025.0         # [kg/m^3]
      current: [0.2, 0.0, 0.0]      # constant current N, E, D [m/s]
      seabed_depth: 30.0            # flat seabed this far below the surface [m] (default none)
      gnss_origin: [63.44, 10.40, 0.0]   # WGS-84 latitude, longitude [deg], height [m] of NED 0
    vehicles:
      - name: rov1                  # topics /rov1/..., frames rov1/odom, rov1/base_link
        vehicle: bluerov2_heavy     # shipped vehicle name, or a path (relative to this file)
        start: [0.0, 0.0, 2.0, 0.0] # north, east [m], depth [m, down], yaw [rad] in the world
        command_mode: thrust        # optional (default: the vehicle file's)
        autopilot: {type: ardupilot, instance: 1, map: bluerov2_heavy}   # optional
        hardware: bluerov2_heavy_dronecan   # optional: drive this rig (the adapters load it)

Every vehicle shares the world frame's origin: its start pose is where its own ``odom`` frame
sits in the world (REP-105: ``world -> <name>/odom`` is static), and it starts at rest there.

Validation (:class:`~marine_sim.errors.WorldFileError`, one line naming the file, the entry
and the key): unknown keys, two vehicles of one name, a name that is not a ROS name token, an
unknown vehicle file, an unknown command mode, two vehicles on one autopilot type and
instance (they would share its ports), a start below the seabed. The hardware file and the
channel map are read by the adapters that open them, which name the entry the same way
(:func:`entry_key`).
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from marine_sim import schema
from marine_sim.constants import WATER_DENSITY
from marine_sim.errors import WorldFileError
from marine_sim.vehicle.file import Vehicle, config_dir, load_vehicle, resolve_data_file

AUTOPILOT_TYPES = ("ardupilot", "px4")
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")   # one ROS name token (topic and frame prefix)
TOP_KEYS = ("frame", "environment", "vehicles")
ENV_KEYS = ("water_density", "current", "seabed_depth", "gnss_origin")
VEHICLE_KEYS = ("name", "vehicle", "start", "command_mode", "autopilot", "hardware")
AUTOPILOT_KEYS = ("type", "instance", "map")


@dataclass(frozen=True)
class WorldEnvironment:
    """water_density [kg/m^3]; current N, E, D [m/s]; seabed_depth [m] (inf = none);
    gnss_origin (latitude, longitude [deg], height [m]) of the NED origin, None = each
    vehicle file's own."""

    water_density: float = WATER_DENSITY
    current: tuple = (0.0, 0.0, 0.0)
    seabed_depth: float = math.inf
    gnss_origin: tuple | None = None


@dataclass(frozen=True)
class AutopilotEntry:
    """An autopilot linked to one vehicle: ``type`` ardupilot | px4, ``instance`` N (SITL
    ``-I N``: its ports move by 10 N for ArduPilot, by N for PX4), ``map``: channel-map file or
    vehicle name (None = the vehicle's shipped map)."""

    type: str
    instance: int = 0
    map: str | None = None


@dataclass(frozen=True)
class WorldVehicle:
    """One entry: its ``name`` (topic namespace and frame prefix), the loaded vehicle, the
    start pose (north, east, depth [m], yaw [rad]) in the world frame, ``command_mode`` (None
    = the vehicle file's default), ``autopilot`` and ``hardware`` (None = none), ``index`` in
    the file and ``key`` (:func:`entry_key`) for error messages."""

    name: str
    vehicle: Vehicle
    start: tuple
    command_mode: str | None = None
    autopilot: AutopilotEntry | None = None
    hardware: str | None = None
    index: int = 0
    key: str = ""

    @property
    def mode(self) -> str:
        """The command mode it runs in."""
        return self.command_mode or self.vehicle.actuators.default_mode


@dataclass(frozen=True)
class World:
    """A validated world file (module docstring)."""

    source: str
    frame: str
    environment: WorldEnvironment
    vehicles: tuple = field(default_factory=tuple)

    def entry(self, name: str) -> WorldVehicle:
        for v in self.vehicles:
            if v.name == name:
                return v
        raise KeyError(f"{self.source}: no vehicle `{name}`; the world has "
                       f"{', '.join(v.name for v in self.vehicles)}")


def worlds_dir() -> Path:
    """Directory of the shipped world files: ``config/worlds/`` beside the vehicle files."""
    return config_dir() / "worlds"


def shipped_worlds() -> list[str]:
    return sorted(p.stem for p in worlds_dir().glob("*.yaml"))


def resolve_world_path(name_or_path: str | os.PathLike) -> Path:
    return resolve_data_file(
        name_or_path, worlds_dir(), WorldFileError, lambda names: "no such world file",
        lambda names, closest: f"unknown world{closest}; shipped: "
                               f"{', '.join(names) or 'none'} (or give a path)")


def load_world(name_or_path: str | os.PathLike) -> World:
    """Load and validate a world file (shipped name or path); WorldFileError on a mistake."""
    path = resolve_world_path(name_or_path)
    return parse_world(schema.load_yaml(path), str(path), path.parent)


def entry_key(index: int, name: str | None, key: str = "") -> str:
    """How an error names an entry: ``vehicles[1] (rov2).start``."""
    head = f"vehicles[{index}]" + (f" ({name})" if name else "")
    return f"{head}.{key}" if key else head


@schema.reading(WorldFileError)
def parse_world(raw: Any, source: str, base_dir: Path | None = None) -> World:
    """Validate an already-parsed world mapping (see :func:`load_world`)."""
    schema.check_keys(raw, "", source, required=("vehicles",), optional=("frame", "environment"))
    frame = schema.string(raw.get("frame", "world"), "frame", source)
    if not _NAME.match(frame):
        raise WorldFileError(source, "frame", f"must be a frame id of letters, digits and _ "
                             f"(starting with a letter), got {frame!r}")
    env = _environment(raw.get("environment") or {}, source)
    entries = raw["vehicles"]
    if not isinstance(entries, list) or not entries:
        raise WorldFileError(source, "vehicles", "must be a non-empty list of vehicle entries")
    vehicles, names, instances = [], {}, {}
    for i, e in enumerate(entries):
        v = _vehicle(e, i, source, base_dir, env)
        if v.name == frame:
            raise WorldFileError(source, entry_key(i, v.name, "name"),
                                 f"is the world frame's name `{frame}`; rename one")
        if v.name in names:
            raise WorldFileError(source, entry_key(i, v.name, "name"),
                                 f"duplicate name: vehicles[{names[v.name]}] is also "
                                 f"`{v.name}`; each vehicle needs its own name")
        names[v.name] = i
        if v.autopilot is not None:
            ap = (v.autopilot.type, v.autopilot.instance)
            if ap in instances:
                j, other = instances[ap]
                raise WorldFileError(source, entry_key(i, v.name, "autopilot.instance"),
                                     f"{ap[0]} instance {ap[1]} is already vehicles[{j}] "
                                     f"({other})'s: one autopilot instance per vehicle (its "
                                     "ports would overlap)")
            instances[ap] = (i, v.name)
        vehicles.append(v)
    return World(source, frame, env, tuple(vehicles))


def _environment(sect: Any, source: str) -> WorldEnvironment:
    schema.check_keys(sect, "environment", source, optional=ENV_KEYS)
    rho = schema.number(sect.get("water_density", WorldEnvironment.water_density),
                        "environment.water_density", source, strictly_positive=True)
    current = tuple(float(c) for c in schema.vector(sect.get("current", (0.0, 0.0, 0.0)), 3,
                                                    "environment.current", source))
    seabed = math.inf
    if sect.get("seabed_depth") is not None:
        seabed = schema.number(sect["seabed_depth"], "environment.seabed_depth", source,
                               strictly_positive=True)
    origin = None
    if sect.get("gnss_origin") is not None:
        o = schema.vector(sect["gnss_origin"], 3, "environment.gnss_origin", source)
        if not (-90.0 <= o[0] <= 90.0 and -180.0 <= o[1] <= 180.0):
            raise WorldFileError(source, "environment.gnss_origin",
                                 f"latitude must be in [-90, 90] and longitude in [-180, 180] "
                                 f"deg, got {o.tolist()}")
        origin = tuple(float(c) for c in o)
    return WorldEnvironment(rho, current, seabed, origin)


def _vehicle(e: Any, i: int, source: str, base_dir: Path | None,
             env: WorldEnvironment) -> WorldVehicle:
    name = e.get("name") if isinstance(e, dict) else None
    name = name if isinstance(name, str) else None
    key = entry_key(i, name)
    schema.check_keys(e, key, source, required=("name", "vehicle", "start"),
                      optional=[k for k in VEHICLE_KEYS if k not in ("name", "vehicle", "start")])
    schema.string(e["name"], entry_key(i, None, "name"), source)
    if not _NAME.match(name):
        raise WorldFileError(source, entry_key(i, name, "name"),
                             "must be a ROS name token (letters, digits and _, starting with "
                             f"a letter): it names the topics /{name}/... and frames; got "
                             f"{name!r}")
    ref = schema.string(e["vehicle"], entry_key(i, name, "vehicle"), source)
    try:
        vehicle = load_vehicle(_relative(ref, base_dir))
    except (OSError, ValueError) as exc:   # VehicleFileError is a ValueError
        raise WorldFileError(source, entry_key(i, name, "vehicle"), str(exc)) from None
    start = tuple(float(c) for c in schema.vector(e["start"], 4, entry_key(i, name, "start"),
                                                  source))
    if start[2] >= env.seabed_depth:
        raise WorldFileError(source, entry_key(i, name, "start"),
                             f"depth {start[2]:g} m is at or below the seabed "
                             f"({env.seabed_depth:g} m): start it above")
    mode = None
    if e.get("command_mode") is not None:
        mode = schema.string(e["command_mode"], entry_key(i, name, "command_mode"), source)
        try:
            vehicle.actuators.mode_code(mode)
        except ValueError as exc:
            raise WorldFileError(source, entry_key(i, name, "command_mode"), str(exc)) from None
    autopilot = None
    if e.get("autopilot") is not None:
        akey = entry_key(i, name, "autopilot")
        a = schema.check_keys(e["autopilot"], akey, source, required=("type",),
                              optional=("instance", "map"))
        kind = schema.string(a["type"], f"{akey}.type", source, choices=AUTOPILOT_TYPES)
        inst = a.get("instance", 0)
        if isinstance(inst, bool) or not isinstance(inst, int) or not 0 <= inst <= 99:
            raise WorldFileError(source, f"{akey}.instance",
                                 f"must be an integer 0..99 (SITL -I N), got {inst!r}")
        cmap = None
        if a.get("map") is not None:
            cmap = str(_relative(schema.string(a["map"], f"{akey}.map", source), base_dir))
        autopilot = AutopilotEntry(kind, inst, cmap)
    hardware = None
    if e.get("hardware") is not None:
        hardware = str(_relative(schema.string(e["hardware"], entry_key(i, name, "hardware"),
                                               source), base_dir))
        if autopilot is not None:
            raise WorldFileError(source, entry_key(i, name, "hardware"),
                                 "a vehicle flown by an autopilot takes no hardware file here "
                                 "(the autopilot drives the thrusters); give one or the other")
    return WorldVehicle(name, vehicle, start, mode, autopilot, hardware, i, key)


def _relative(ref: str, base_dir: Path | None) -> str:
    """A path in the file is relative to the world file; a bare name is a shipped name."""
    if base_dir is not None and (ref.endswith((".yaml", ".yml")) or os.sep in ref):
        p = Path(ref).expanduser()
        if not p.is_absolute() and not p.exists() and (base_dir / p).exists():
            return str(base_dir / p)
    return ref
