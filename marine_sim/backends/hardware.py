"""Hardware files: which vehicle a rig drives, over which bus or link, and how each thruster
is addressed on it (YAML, validated like a vehicle file; shipped under ``config/hardware/``).

The dataclasses below are the contract between the loader and the sinks; the loader
(:func:`load_hardware`) fills them and raises :class:`~marine_sim.errors.MarineSimError`
naming the file and the dotted key for any mistake.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any


from marine_sim import schema
from marine_sim.errors import HardwareFileError, VehicleFileError
from marine_sim.vehicle.file import config_dir

COMMAND_FORMS = ("raw", "duty", "rpm", "current", "pwm")


@dataclass(frozen=True)
class ThrusterChannel:
    """One thruster on the wire.

    name: the vehicle file's thruster name; index: DroneCAN RawCommand array index | VESC
    controller id | the autopilot's SERVOn output (1-based, as SERVO_OUTPUT_RAW numbers it;
    the file's ``servo`` key: MAV_CMD_DO_MOTOR_TEST addresses it as motor n - 1, ArduSub's
    0-based motor index, which drives SERVOn with the default SERVOn_FUNCTION = Motor n);
    reversed: flip the sign before encoding (wiring or propeller handedness); command: the
    command form on the wire (``COMMAND_FORMS``); max_magnitude: fraction of full scale
    [0, 1]; max_slew: full scale per second (inf = none); pole_pairs: VESC ERPM = pole_pairs x
    mechanical rpm; full_scale: wire units at |fraction| = 1 (rpm: mechanical rpm, default the
    vehicle's speed limit; current: A; 1 for raw / duty / pwm). A pwm channel may state its
    ESC window (``pwm_min``, ``neutral``, ``pwm_max`` [us]): it must be the vehicle file's,
    whose ESC map turns the wire fraction into the pulse (one map for the hull and the wire).
    """

    name: str
    index: int
    reversed: bool = False
    command: str = "raw"
    max_magnitude: float = 1.0
    max_slew: float = math.inf
    pole_pairs: int = 7
    full_scale: float = 1.0


@dataclass(frozen=True)
class CanLink:
    """A python-can bus: ``interface`` (virtual | slcan | socketcan | ...), ``channel``,
    ``bitrate`` [bit/s]; ``protocol`` dronecan | vesc; ``node_id`` our DroneCAN node id."""

    interface: str
    channel: str
    bitrate: int = 1_000_000
    protocol: str = "dronecan"
    node_id: int = 100


@dataclass(frozen=True)
class MavlinkLink:
    """A pymavlink connection (``udpout:127.0.0.1:14550``, ``tcp:...``, a serial device with
    ``baud``); our heartbeat as a GCS/companion with ``system_id``/``component_id``; the
    autopilot ``target_system``/``target_component``; ``output``: motor_test | rc_override |
    manual_control; heartbeat_rate [Hz]; ``frame``: the ArduSub frame (FRAME_CONFIG) whose
    mixer manual_control inverts."""

    connection: str
    baud: int = 115200
    system_id: int = 255
    component_id: int = 190
    target_system: int = 1
    target_component: int = 1
    output: str = "motor_test"
    heartbeat_rate: float = 1.0
    frame: str = "vectored_6dof"


@dataclass(frozen=True)
class HardwareConfig:
    """A parsed hardware file. command_rate [Hz] of the sink's own output thread;
    stale_timeout [s]: setpoints older than this (wall clock) go to neutral on the wire;
    link_timeout [s]: no ESC status / autopilot heartbeat for this long = link lost
    (neutral, reported, reopened with back-off)."""

    source: str
    vehicle: str
    backend: str                      # can | mavlink
    command_rate: float
    stale_timeout: float
    link_timeout: float
    thrusters: tuple                  # of ThrusterChannel, any order
    can: CanLink | None = None
    mavlink: MavlinkLink | None = None
    vehicle_path: str = ""            # the resolved vehicle file


TOP_LEVEL_KEYS = ("vehicle", "backend", "description", "command_rate", "stale_timeout",
                  "link_timeout", "thrusters", "can", "mavlink")
ESC_WINDOW_KEYS = ("pwm_min", "neutral", "pwm_max")     # the vehicle file's esc: names
THRUSTER_KEYS = ("name", "index", "servo", "reversed", "command", "max_magnitude", "max_slew",
                 "pole_pairs", "full_scale") + ESC_WINDOW_KEYS
CAN_KEYS = ("interface", "channel", "bitrate", "protocol", "node_id")
MAVLINK_OUTPUTS = ("motor_test", "rc_override", "manual_control")
# FRAME_CONFIG values whose mixer factors marine_sim knows (ardusub_pilot.ARDUSUB_FRAMES)
ARDUSUB_FRAME_NAMES = ("vectored_6dof",)
BACKENDS = ("can", "mavlink")
CAN_PROTOCOLS = ("dronecan", "vesc")
# command forms each wire protocol can carry (mavlink: the MAVLink sink refines its own)
FORMS_BY_PROTOCOL = {"dronecan": ("raw",), "vesc": ("duty", "rpm", "current"),
                     "mavlink": ("pwm", "raw")}
INDEX_RANGE = {"dronecan": (0, 19), "vesc": (0, 255), "mavlink": (1, 16)}
# the key that numbers a thruster on each wire: for MAVLink the autopilot's servo output
INDEX_KEY = {"dronecan": "index", "vesc": "index", "mavlink": "servo"}


def hardware_dir() -> Path:
    """Directory of the shipped hardware files (``config/hardware``)."""
    return config_dir() / "hardware"


def resolve_hardware_path(name_or_path: str | os.PathLike) -> Path:
    """A path to a YAML file, or a shipped name (``config/hardware/<name>.yaml``)."""
    text = str(name_or_path)
    path = Path(text).expanduser()
    if path.suffix in (".yaml", ".yml") or os.sep in text or path.exists():
        if not path.is_file():
            raise HardwareFileError(text, "", "no such hardware file")
        return path
    candidate = hardware_dir() / f"{text}.yaml"
    if not candidate.is_file():
        names = sorted(p.stem for p in hardware_dir().glob("*.yaml"))
        raise HardwareFileError(text, "", f"unknown hardware file{schema.closest(text, names)}; "
                                f"shipped: {', '.join(names)} (or give a path)")
    return candidate


@schema.reading(HardwareFileError)
def load_hardware(path_or_name: str | os.PathLike) -> HardwareConfig:
    """Load and validate a hardware file (by path or shipped name) against its vehicle file.

    Raises :class:`~marine_sim.errors.HardwareFileError` (a MarineSimError) with one message
    naming the file and the dotted key."""
    path = resolve_hardware_path(path_or_name)
    source = str(path)
    raw = schema.load_yaml(path)
    return parse_hardware(raw, source, base_dir=path.parent)


@schema.reading(HardwareFileError)
def parse_hardware(raw: Any, source: str, base_dir: Path | None = None) -> HardwareConfig:
    """Validate an already-parsed hardware mapping (see :func:`load_hardware`)."""
    schema.check_keys(raw, "", source, required=("vehicle", "backend", "thrusters"),
                      optional=[k for k in TOP_LEVEL_KEYS
                                if k not in ("vehicle", "backend", "thrusters")])
    backend = schema.string(raw["backend"], "backend", source, choices=BACKENDS)
    vehicle_ref = schema.string(raw["vehicle"], "vehicle", source)
    vehicle = _load_vehicle(vehicle_ref, source, base_dir)
    rate = schema.number(raw.get("command_rate", 50.0), "command_rate", source,
                         strictly_positive=True, maximum=1000.0)
    stale = schema.number(raw.get("stale_timeout", 0.25), "stale_timeout", source,
                          strictly_positive=True)
    link = schema.number(raw.get("link_timeout", 0.5), "link_timeout", source,
                         strictly_positive=True)
    can_link = mav_link = None
    if backend == "can":
        if "can" not in raw:
            raise HardwareFileError(source, "can", "missing; backend `can` needs a `can:` "
                                    "section (interface, channel, bitrate, protocol, node_id)")
        can_link = _parse_can(raw["can"], source)
        protocol = can_link.protocol
    else:
        if "mavlink" not in raw:
            raise HardwareFileError(source, "mavlink", "missing; backend `mavlink` needs a "
                                    "`mavlink:` section")
        mav_link = _parse_mavlink(raw["mavlink"], source)
        protocol = "mavlink"
    for other in ("can", "mavlink"):
        if other != backend and other in raw:
            raise HardwareFileError(source, other, f"section for backend `{other}` in a file "
                                    f"with backend `{backend}`; remove it or change `backend`")
    thrusters = _parse_thrusters(raw["thrusters"], source, vehicle, protocol,
                                 rc_override=mav_link is not None
                                 and mav_link.output == "rc_override")
    if mav_link is not None and mav_link.output == "manual_control":
        flipped = [k for k, ch in enumerate(thrusters) if ch.reversed]
        if flipped:
            raise HardwareFileError(source, f"thrusters[{flipped[0]}].reversed", "output "
                                    "manual_control goes through ArduSub's mixer: set the "
                                    "motor's MOT_n_DIRECTION on the autopilot instead")
    if mav_link is not None and mav_link.output == "motor_test" and rate < 4.0:
        raise HardwareFileError(source, "command_rate", "motor_test must refresh faster than "
                                f"ArduSub's 500 ms motor-test gap: >= 4 Hz, got {rate:g}")
    return HardwareConfig(source=source, vehicle=vehicle_ref, backend=backend,
                          command_rate=rate, stale_timeout=stale, link_timeout=link,
                          thrusters=thrusters, can=can_link, mavlink=mav_link,
                          vehicle_path=str(vehicle.source))


def _load_vehicle(ref: str, source: str, base_dir: Path | None):
    from marine_sim.vehicle.file import load_vehicle

    candidate = Path(ref).expanduser()
    if base_dir is not None and not candidate.is_absolute() and (os.sep in ref or
                                                                  candidate.suffix):
        relative = base_dir / candidate
        if relative.is_file():
            ref = str(relative)
    try:
        return load_vehicle(ref)
    except VehicleFileError as exc:
        raise HardwareFileError(source, "vehicle", str(exc)) from None


def _parse_can(section: Any, source: str) -> CanLink:
    schema.check_keys(section, "can", source, required=("interface", "channel"),
                      optional=("bitrate", "protocol", "node_id"))
    interface = schema.string(section["interface"], "can.interface", source)
    channel = section["channel"]
    if isinstance(channel, int) and not isinstance(channel, bool):
        channel = str(channel)
    channel = schema.string(channel, "can.channel", source)
    bitrate = int(schema.number(section.get("bitrate", 1_000_000), "can.bitrate", source,
                                minimum=10_000, maximum=8_000_000))
    protocol = schema.string(section.get("protocol", "dronecan"), "can.protocol", source,
                             choices=CAN_PROTOCOLS)
    node_id = _integer(section.get("node_id", 100), "can.node_id", source, 1, 127)
    return CanLink(interface=interface, channel=channel, bitrate=bitrate, protocol=protocol,
                   node_id=node_id)


def _parse_mavlink(section: Any, source: str) -> MavlinkLink:
    fields = MavlinkLink.__dataclass_fields__
    schema.check_keys(section, "mavlink", source, required=("connection",),
                      optional=[k for k in fields if k != "connection"])
    kw = {"connection": schema.string(section["connection"], "mavlink.connection", source)}
    if not kw["connection"].strip():
        raise HardwareFileError(source, "mavlink.connection", "a pymavlink connection string, "
                                "e.g. udpout:127.0.0.1:14550")
    kw["baud"] = _integer(section.get("baud", fields["baud"].default), "mavlink.baud", source,
                          1, 10**8)
    for k in ("system_id", "component_id", "target_system", "target_component"):
        kw[k] = _integer(section.get(k, fields[k].default), f"mavlink.{k}", source, 1, 255)
    kw["output"] = schema.string(section.get("output", "motor_test"), "mavlink.output", source,
                                 choices=MAVLINK_OUTPUTS)
    kw["heartbeat_rate"] = schema.number(section.get("heartbeat_rate", 1.0),
                                         "mavlink.heartbeat_rate", source,
                                         strictly_positive=True, maximum=100.0)
    kw["frame"] = schema.string(section.get("frame", fields["frame"].default), "mavlink.frame",
                                source, choices=ARDUSUB_FRAME_NAMES)
    return MavlinkLink(**kw)


def _parse_thrusters(section: Any, source: str, vehicle, protocol: str,
                     rc_override: bool = False) -> tuple:
    if not isinstance(section, list) or not section:
        raise HardwareFileError(source, "thrusters", "must be a non-empty list of "
                                "{name, index, ...} entries")
    names = vehicle.actuators.thruster_names
    seen_names: dict[str, str] = {}
    seen_index: dict[int, str] = {}
    out = []
    for k, entry in enumerate(section):
        key = f"thrusters[{k}]"
        number_key = INDEX_KEY[protocol]
        if protocol == "mavlink" and isinstance(entry, dict) and "index" in entry:
            raise HardwareFileError(source, f"{key}.index", "a MAVLink thruster is numbered by "
                                    "`servo: N`, the autopilot's SERVOn output (1-based, as "
                                    "SERVO_OUTPUT_RAW numbers it); the motor test sends ArduSub "
                                    "motor N-1 (0-based)")
        schema.check_keys(entry, key, source, required=("name", number_key),
                          optional=[n for n in THRUSTER_KEYS if n not in ("name", "index", "servo")])
        name = schema.string(entry["name"], f"{key}.name", source)
        if name not in names:
            raise HardwareFileError(source, f"{key}.name", f"no thruster `{name}` in vehicle "
                                    f"{vehicle.name}{schema.closest(name, names)}; its "
                                    f"thrusters: {', '.join(names)}")
        if name in seen_names:
            raise HardwareFileError(source, f"{key}.name", f"thruster `{name}` already mapped "
                                    f"at {seen_names[name]}")
        seen_names[name] = key
        lo, hi = INDEX_RANGE[protocol]
        if rc_override:
            hi = 18                # RC_CHANNELS_OVERRIDE carries 18 channels
        index = _integer(entry[number_key], f"{key}.{number_key}", source, lo, hi)
        if index in seen_index:
            raise HardwareFileError(source, f"{key}.{number_key}", f"{number_key} {index} "
                                    f"already used by {seen_index[index]}; must be unique")
        seen_index[index] = key
        out.append(_parse_channel(entry, key, source, vehicle, name, index, protocol))
    return tuple(out)


def _parse_channel(entry, key, source, vehicle, name, index, protocol) -> ThrusterChannel:
    forms = FORMS_BY_PROTOCOL[protocol]
    command = schema.string(entry.get("command", forms[0]), f"{key}.command", source,
                            choices=forms)
    reversed_ = schema.boolean(entry.get("reversed", False), f"{key}.reversed", source)
    magnitude = schema.number(entry.get("max_magnitude", 1.0), f"{key}.max_magnitude",
                              source, minimum=0.0, maximum=1.0)
    slew = entry.get("max_slew", math.inf)
    if slew not in (math.inf, "inf", None):
        slew = schema.number(slew, f"{key}.max_slew", source, strictly_positive=True)
    else:
        slew = math.inf
    pole_pairs = _integer(entry.get("pole_pairs", 7), f"{key}.pole_pairs", source, 1, 100)
    full_scale = _full_scale(entry, key, source, vehicle, name, command)
    _check_esc_window(entry, key, source, vehicle, name, command)
    return ThrusterChannel(name=name, index=index, reversed=reversed_, command=command,
                           max_magnitude=magnitude, max_slew=float(slew),
                           pole_pairs=pole_pairs, full_scale=full_scale)


def _check_esc_window(entry, key, source, vehicle, name, command) -> None:
    """A window the hardware file states must be the vehicle's ESC window: the vehicle file's
    ESC map turns every wire fraction into a pulse, so a rig with another window would not do
    what the simulated thruster does."""
    given = [k for k in ESC_WINDOW_KEYS if k in entry]
    if not given:
        return
    if command != "pwm":
        raise HardwareFileError(source, f"{key}.{given[0]}", f"an ESC pulse window applies to "
                                f"command pwm only, not `{command}`; remove it")
    esc = vehicle.actuators.thrusters[vehicle.actuators.thruster_names.index(name)].esc
    for k in given:
        value = schema.number(entry[k], f"{key}.{k}", source)
        if value != getattr(esc, k):
            raise HardwareFileError(
                source, f"{key}.{k}", f"{k} {value:g} us contradicts the vehicle file "
                f"{vehicle.source}, whose thruster {name} has the ESC window {esc.window()} "
                f"(its esc: section). One ESC map, the vehicle's, serves the simulated hull "
                "and the wire: correct the one that does not describe the ESC")


def _full_scale(entry, key, source, vehicle, name, command) -> float:
    """Wire units at full scale: rpm -> mechanical rpm (default: the vehicle's speed limit),
    current -> A (required); 1 for the normalised forms (raw, duty, pwm)."""
    if command not in ("rpm", "current"):
        if "full_scale" in entry:
            raise HardwareFileError(source, f"{key}.full_scale", f"only used with command rpm "
                                    f"or current, not `{command}`; remove it")
        return 1.0
    if "full_scale" in entry:
        return schema.number(entry["full_scale"], f"{key}.full_scale", source,
                             strictly_positive=True)
    if command == "current":
        raise HardwareFileError(source, f"{key}.full_scale", "missing; command `current` "
                                "needs the motor current at full scale [A]")
    from marine_sim.actuators import inverse

    i = vehicle.actuators.thruster_names.index(name)
    lo, hi = inverse.speed_range(vehicle.actuators, i, "rpm")
    return 60.0 * max(abs(lo), abs(hi))


def _integer(value: Any, key: str, source: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise HardwareFileError(source, key, f"must be an integer, got {value!r}")
    if not lo <= value <= hi:
        raise HardwareFileError(source, key, f"must be in {lo}..{hi}, got {value}")
    return value
