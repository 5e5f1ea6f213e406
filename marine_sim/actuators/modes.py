"""Thruster command modes: THE one table of names, kernel codes, units and meanings.

Everything that names a mode (the vehicle loader, the kernels' codes, the inverse chain,
allocation, the runner's validation, the ROS parameters, the CLIs) reads it from here.
"""
from __future__ import annotations

from dataclasses import dataclass

MODE_THRUST, MODE_RPM, MODE_VOLTAGE, MODE_PWM, MODE_NORMALIZED = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class CommandMode:
    name: str
    code: int          # the kernels' integer code
    unit: str
    description: str


COMMAND_MODES = (
    CommandMode("thrust", MODE_THRUST, "N", "force on the hull along the thruster direction"),
    CommandMode("rpm", MODE_RPM, "rev/min", "propeller speed"),
    CommandMode("voltage", MODE_VOLTAGE, "V", "motor terminal voltage"),
    CommandMode("pwm", MODE_PWM, "us", "ESC pulse width (0 = no pulse: the ESC stops)"),
    CommandMode("normalized", MODE_NORMALIZED, "1",
                "normalised ESC output in [-1, 1] (what PX4 and ArduSub mixers speak)"),
)
BY_NAME = {m.name: m for m in COMMAND_MODES}
MODES = tuple(BY_NAME)
MODE_CODES = {m.name: m.code for m in COMMAND_MODES}
UNITS = {m.name: m.unit for m in COMMAND_MODES}


def mode_code(name: str) -> int:
    """The kernels' code of mode ``name``; ValueError naming the valid modes if unknown."""
    if name not in MODE_CODES:
        raise ValueError(f"unknown mode {name!r}; use one of {', '.join(MODE_CODES)}")
    return MODE_CODES[name]


def mode_help() -> str:
    """'thrust [N] | rpm [rev/min] | ...' for parameter and option descriptions."""
    return " | ".join(f"{m.name} [{m.unit}]" for m in COMMAND_MODES)
