"""Autopilot outputs -> the vehicle's thrusters and fins: the per-vehicle channel map.

A map file (``config/autopilot/<vehicle>.yaml``) has one section per autopilot::

    vehicle: bluerov2_heavy          # the vehicle file it belongs to
    ardupilot:                       # SITL JSON servo packet (PWM [us])
      thrusters:                     # vehicle thruster name -> SERVOn (1-based) and direction
        t1: {channel: 1, direction: 1}
      fins:                          # fin name -> SERVOn, pulse at -max / 0 / +max deflection
        rudder: {channel: 9, pwm_min: 1100, pwm_trim: 1500, pwm_max: 1900, direction: 1,
                 function: 21}       # optional: SERVOn_FUNCTION the autopilot must give it
    px4:                             # HIL_ACTUATOR_CONTROLS controls[16] (normalised)
      airframe: 1021_uuv_hippocampus     # the PX4 airframe the map was written for (required)
      px4_version: "1.11"                # the PX4 version(s) it fits, e.g. ">=1.14" (required)
      mav_type: 12                       # optional: the MAV_TYPE PX4 must report (12 submarine)
      thrusters:
        t1: {control: 0, direction: -1}   # controls index (0-based: MAIN1 = 0)
        t2: {control: 1, range: [0, 1]}   # optional range of this output (default [-1, 1])
      fins:
        rudder: {control: 4, direction: 1}   # -1..1 -> -max..+max deflection

``direction`` (+1 / -1) says whether a positive autopilot output pushes along the vehicle
file's thruster ``direction`` (+1) or against it (-1: the pulse is mirrored about the ESC's
neutral, or the normalised output negated); for a fin, whether a pulse above trim (a positive
control) is a positive deflection of the vehicle file's fin (+1) or a negative one (-1).
``function`` (optional, a positive integer) records which output function the autopilot must
assign to that output (ArduPilot ``SERVOn_FUNCTION``, PX4 ``PWM_MAIN_FUNCn``); it is not
used for mapping, only kept in :attr:`ChannelMap.functions` so a setup can be checked.
``range`` (PX4 only, optional, default [-1, 1]) is the interval this output takes when PX4
drives it: a value outside it is no output (neutral, counted by the link); PX4's value for
an output its airframe does not drive (0 us: -3, -1 at index 4) refuses the map (see
:mod:`marine_sim.autopilot.px4_outputs`).
Every thruster of the vehicle must be mapped once; channels must be distinct.  Mistakes
raise :class:`marine_sim.errors.ChannelMapError` naming the file and the dotted key.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from marine_sim import schema
from marine_sim.errors import ChannelMapError, ConfigFileError
from marine_sim.vehicle.file import config_dir

AUTOPILOTS = ("ardupilot", "px4")
_CHANNEL_KEY = {"ardupilot": "channel", "px4": "control"}
_MAX_CHANNELS = {"ardupilot": 32, "px4": 16}
_FIN_PWM_KEYS = ("pwm_min", "pwm_trim", "pwm_max")


@dataclass(frozen=True)
class ChannelMap:
    """One autopilot's outputs -> actuators, as index arrays (0-based) in vehicle-file order.

    thruster_channel[i]: output index driving thruster i; thruster_direction[i]: +1 / -1;
    fin_channel / fin_direction likewise (-1 channel: fin not driven); fin_pwm (k, 3):
    pulses at full negative / zero / full positive deflection (ArduPilot only, else NaN);
    functions: the optional ``function`` of each entry that gives one.
    """

    autopilot: str
    thruster_channel: np.ndarray
    thruster_direction: np.ndarray
    fin_channel: np.ndarray
    fin_direction: np.ndarray
    fin_pwm: np.ndarray
    source: str = ""
    functions: dict = field(default_factory=dict)   # actuator name -> output function number
    airframe: str = ""            # the autopilot airframe / frame the map was written for
    version: str = ""             # PX4 version(s) it fits (PX4 maps)
    mav_type: int | None = None   # MAV_TYPE the autopilot must report (PX4 maps, optional)
    thruster_range: np.ndarray | None = None   # (m, 2) output interval of each thruster
    fin_range: np.ndarray | None = None        # (k, 2) likewise for each fin


def map_path(vehicle_name: str) -> Path:
    """The shipped map file named after a vehicle: ``config/autopilot/<name>.yaml``."""
    return config_dir() / "autopilot" / f"{vehicle_name}.yaml"


def shipped_maps(autopilot: str) -> dict:
    """{vehicle name: [map files with a section for ``autopilot``]} of config/autopilot/."""
    found: dict = {}
    for path in sorted((config_dir() / "autopilot").glob("*.yaml")):
        try:
            raw = schema.load_yaml(path)
        except (OSError, ConfigFileError):
            continue
        if isinstance(raw, dict) and autopilot in raw and isinstance(raw.get("vehicle"), str):
            found.setdefault(raw["vehicle"], []).append(path)
    return found


@schema.reading(ChannelMapError)
def default_map_path(vehicle_name: str, autopilot: str) -> Path:
    """The shipped map of a vehicle for ``autopilot``: ``config/autopilot/<name>.yaml`` if it
    exists, else the one shipped map file that names the vehicle; a clear error otherwise."""
    path = map_path(vehicle_name)
    if path.is_file():
        return path
    maps = shipped_maps(autopilot)
    mine = maps.get(vehicle_name, [])
    if len(mine) == 1:
        return mine[0]
    if mine:
        names = ", ".join(p.name for p in mine)
        raise ChannelMapError(str(path.parent), "", f"several {autopilot} channel maps for "
                              f"`{vehicle_name}` ({names}): pick one with --map (node: "
                              "parameter autopilot_map)")
    have = ", ".join(sorted(maps)) or "none"
    raise ChannelMapError(str(path), "", f"no {autopilot} channel map for vehicle "
                          f"`{vehicle_name}`: the autopilot's outputs cannot be assigned to "
                          f"its thrusters. Shipped {autopilot} maps exist for: {have}. Write "
                          "one for your airframe (schema: marine_sim/autopilot/channel_map.py; "
                          "e.g. config/autopilot/hippocampus_uuv_x.yaml) and pass it with "
                          "--map FILE (node: parameter autopilot_map)")


@schema.reading(ChannelMapError)
def load_channel_map(path_or_vehicle, autopilot: str, vehicle) -> ChannelMap:
    """Load and validate the ``autopilot`` section of a map file (a path, or a vehicle name
    for the shipped file) against ``vehicle`` (its thruster and fin names)."""
    if autopilot not in AUTOPILOTS:
        raise ValueError(f"unknown autopilot {autopilot!r}; use one of {', '.join(AUTOPILOTS)}")
    text = str(path_or_vehicle)
    path = (Path(text) if text.endswith((".yaml", ".yml"))
            else default_map_path(text, autopilot))
    source = str(path)
    if not path.is_file():
        raise ChannelMapError(source, "", f"no channel map file `{text}`; write one "
                              "(schema: marine_sim/autopilot/channel_map.py)")
    return parse_channel_map(schema.load_yaml(path), source, autopilot, vehicle)


@schema.reading(ChannelMapError)
def parse_channel_map(raw, source: str, autopilot: str, vehicle) -> ChannelMap:
    """Validate a map mapping (see module docstring); raises ChannelMapError."""
    schema.check_keys(raw, "", source, required=["vehicle"], optional=list(AUTOPILOTS))
    if raw["vehicle"] != vehicle.name:
        raise ChannelMapError(source, "vehicle", f"map is for `{raw['vehicle']}`, "
                              f"the vehicle is `{vehicle.name}`")
    if autopilot not in raw:
        raise ChannelMapError(source, autopilot, "no section for this autopilot")
    px4 = autopilot == "px4"
    sect = schema.check_keys(raw[autopilot], autopilot, source,
                             required=["thrusters"] + (["airframe", "px4_version"] if px4 else []),
                             optional=["fins", "frame"] + (["mav_type"] if px4 else ["airframe"]))
    act = vehicle.actuators
    functions: dict = {}
    ch_t, dir_t, rng_t = _entries(sect["thrusters"], f"{autopilot}.thrusters", source,
                                  autopilot, act.thruster_names, functions, required=True)
    fins = sect.get("fins") or {}
    ch_f, dir_f, rng_f = _entries(fins, f"{autopilot}.fins", source, autopilot, act.fin_names,
                                  functions, required=False)
    fin_pwm = np.full((act.n_fins, 3), np.nan)
    if autopilot == "ardupilot":
        for j, name in enumerate(act.fin_names):
            if name in fins:
                fin_pwm[j] = _fin_pulses(fins[name], f"ardupilot.fins.{name}", source)
    used = [c for c in list(ch_t) + list(ch_f) if c >= 0]
    if len(set(used)) != len(used):
        dup = sorted({c + _base(autopilot) for c in used if used.count(c) > 1})
        raise ChannelMapError(source, autopilot, f"{_CHANNEL_KEY[autopilot]} {dup} used twice")
    mav_type = sect.get("mav_type")
    if mav_type is not None and (isinstance(mav_type, bool) or not isinstance(mav_type, int)
                                 or not 0 <= mav_type < 256):
        raise ChannelMapError(source, f"{autopilot}.mav_type",
                              f"must be a MAV_TYPE number (0..255), got {mav_type!r}")
    return ChannelMap(autopilot, ch_t, dir_t, ch_f, dir_f, fin_pwm, source, functions,
                      airframe=str(sect.get("airframe") or sect.get("frame") or ""),
                      version=str(sect.get("px4_version", "")), mav_type=mav_type,
                      thruster_range=rng_t, fin_range=rng_f)


def _base(autopilot: str) -> int:
    return 1 if autopilot == "ardupilot" else 0   # SERVO1.. vs controls[0..]


def _entries(sect, key, source, autopilot, names, functions, *, required):
    schema.check_keys(sect, key, source, required=list(names) if required else (),
                      optional=() if required else list(names))
    ck, base = _CHANNEL_KEY[autopilot], _base(autopilot)
    channels = np.full(len(names), -1, dtype=np.int64)
    directions = np.ones(len(names))
    ranges = np.tile([-1.0, 1.0], (len(names), 1))
    for i, name in enumerate(names):
        if name not in sect:
            continue
        ekey = schema.join(key, name)
        entry = schema.check_keys(sect[name], ekey, source, required=[ck],
                                  optional=["direction", "function"]
                                  + (["range"] if autopilot == "px4" else [])
                                  + (list(_FIN_PWM_KEYS) if "fins" in key else []))
        c = schema.number(entry[ck], schema.join(ekey, ck), source, minimum=base,
                          maximum=base + _MAX_CHANNELS[autopilot] - 1)
        if c != int(c):
            raise ChannelMapError(source, schema.join(ekey, ck), f"must be an integer, got {c}")
        channels[i] = int(c) - base
        d = entry.get("direction", 1)
        if d not in (1, -1):
            raise ChannelMapError(source, schema.join(ekey, "direction"),
                                  f"must be 1 or -1, got {d!r}")
        directions[i] = float(d)
        if "function" in entry:
            fn = entry["function"]
            if isinstance(fn, bool) or not isinstance(fn, int) or fn < 1:
                raise ChannelMapError(source, schema.join(ekey, "function"),
                                      f"must be a positive integer (the autopilot's output "
                                      f"function number), got {fn!r}")
            functions[name] = fn
        if "range" in entry:
            ranges[i] = _output_range(entry["range"], schema.join(ekey, "range"), source)
    return channels, directions, ranges


def _output_range(value, key, source):
    """[low, high] of a PX4 output, within [-1, 1] and low < high."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ChannelMapError(source, key, f"must be [low, high], got {value!r}")
    low, high = (schema.number(v, key, source, minimum=-1.0, maximum=1.0) for v in value)
    if not low < high:
        raise ChannelMapError(source, key, f"need low < high, got {[low, high]}")
    return low, high


def _fin_pulses(entry, key, source):
    vals = [schema.number(entry.get(k, dflt), schema.join(key, k), source, minimum=500,
                          maximum=2500)
            for k, dflt in zip(_FIN_PWM_KEYS, (1100, 1500, 1900))]
    if not vals[0] < vals[1] < vals[2]:
        raise ChannelMapError(source, key, f"need pwm_min < pwm_trim < pwm_max, got {vals}")
    return vals
