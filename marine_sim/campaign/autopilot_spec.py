"""The autopilot scenarios' spec part (:mod:`marine_sim.campaign.autopilot` runs them): the
table of types, keys, defaults and metrics, their validation and units. A module of its own so
that the spec and scenario parsers use it without importing the running code."""
from __future__ import annotations

import re

SCENARIOS = {
    "ardusub_alt_hold": (
        {"depth": 5.0, "arm_time": 45.0, "hold_settle": 25.0, "hold_window": 10.0,
         "step": 1.0, "step_duration": 30.0, "band": 0.15, "speedup": 100.0, "frame_rate": 1200.0,
         "timeout": 900.0, "stall_timeout": 120.0, "parameters": {}},
        ("hold_depth_error", "hold_depth_sigma", "hold_sensed_depth_error",
         "heading_error_max", "heading_error_rms",
         "step_overshoot", "step_rise_time", "step_settling_time", "step_depth_error",
         "step_depth_sigma", "wall_s")),
}
UNITS = {"hold_depth_error": "m", "hold_depth_sigma": "m", "hold_sensed_depth_error": "m",
         "heading_error_max": "deg",
         "heading_error_rms": "deg", "step_overshoot": "m", "step_rise_time": "s",
         "step_settling_time": "s", "step_depth_error": "m", "step_depth_sigma": "m",
         "wall_s": "s"}
PARAM_PREFIX = "ap."
_PARAM_NAME = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")     # MAVLink param_id: 16 chars


def is_autopilot(spec_or_scenario) -> bool:
    sc = getattr(spec_or_scenario, "scenario", spec_or_scenario)
    return isinstance(sc, dict) and sc.get("type") in SCENARIOS


def check(raw, metrics, source: str):
    """(scenario mapping with defaults, metric names) or SpecError naming the key."""
    from marine_sim.campaign.checks import (SpecError, check_mapping, finite, metric_names,
                                            positive)

    kind = raw["type"]
    defaults, names = SCENARIOS[kind]
    check_mapping(raw, "scenario", source, required=["type"], optional=list(defaults))
    out = dict(defaults, **raw)
    for key, value in out.items():
        where = f"scenario.{key}"
        if key in ("type", "parameters"):
            continue
        out[key] = (finite if key in ("step", "arm_time") else positive)(value, where, source)
        if key == "arm_time" and out[key] < 1.0:
            raise SpecError(source, where, f"must be >= 1 s (the ground station needs the "
                            f"autopilot's first heartbeat), got {value!r}")
    if out["step"] == 0:
        raise SpecError(source, "scenario.step", "must not be 0 (a depth step up or down) [m]")
    if out["depth"] + out["step"] <= 0:
        raise SpecError(source, "scenario.step", f"depth + step = {out['depth'] + out['step']:g}"
                        " m is not under water")
    out["parameters"] = dict(check_mapping(out["parameters"], "scenario.parameters", source,
                                           optional=list(out["parameters"])
                                           if isinstance(out["parameters"], dict) else ()))
    for name in out["parameters"]:
        if not _PARAM_NAME.match(str(name)):
            raise SpecError(source, f"scenario.parameters.{name}", "not an ArduPilot parameter "
                            "name (capitals, digits and _, at most 16 characters)")
    if metrics is None:
        return out, names
    return out, metric_names(metrics, names, kind, source)


def check_vehicle(scenario: dict, vehicle: str, source: str) -> None:
    """SpecError when an autopilot scenario's vehicle has no ArduPilot channel map."""
    if not is_autopilot(scenario):
        return
    from marine_sim.autopilot.channel_map import load_channel_map
    from marine_sim.campaign.checks import SpecError
    from marine_sim.errors import MarineSimError
    from marine_sim.vehicle.file import load_vehicle

    try:
        v = load_vehicle(vehicle)
        load_channel_map(v.name, "ardupilot", v)
    except MarineSimError as exc:
        raise SpecError(source, "vehicle", f"{scenario['type']} needs the vehicle's ArduPilot "
                        f"channel map (config/autopilot/<vehicle>.yaml): {exc}") from None
