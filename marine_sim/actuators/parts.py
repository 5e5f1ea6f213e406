"""Thrusters and fins as typed parts (SI, body FRD), the way the hull is ``HullParams``.

Parsed and validated by :mod:`marine_sim.actuators.config`; each part writes its own fields of
the kernels' table row (:mod:`marine_sim.actuators.layout`), so nothing reads a column number.
Pairs are ``(forward (n >= 0 or V >= 0), reverse)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_sim.actuators.layout import FIN_LAYOUT, THRUSTER_LAYOUT

MOTOR_CODES = {"static": 0, "lag": 1, "dc": 2}
ESC_OUTPUT_CODES = {"voltage": 0, "speed": 1}
LIFT_ANGLE_CODES = {"effective": 0, "deflection": 1}


@dataclass(frozen=True)
class Propeller:
    """T / rho = thrust[b] n|n| + thrust_advance[b] |n| Va (b the branch of sign(n)), Q / rho
    likewise with torque / torque_advance (m^4, m^3, m^5, m^4); wake_fraction w, thrust
    deduction t; diameter [m] (None for the dimensional form)."""

    thrust: tuple
    thrust_advance: tuple
    torque: tuple
    torque_advance: tuple
    wake_fraction: float = 0.0
    thrust_deduction: float = 0.0
    diameter: float | None = None

    def fields(self) -> dict:
        return {"ct_f": self.thrust[0], "ct_r": self.thrust[1],
                "ctv_f": self.thrust_advance[0], "ctv_r": self.thrust_advance[1],
                "cq_f": self.torque[0], "cq_r": self.torque[1],
                "cqv_f": self.torque_advance[0], "cqv_r": self.torque_advance[1],
                "wake": self.wake_fraction, "deduction": self.thrust_deduction}


@dataclass(frozen=True)
class Motor:
    """model dc | lag | static; dc: resistance [ohm], motor_constant [V s/rad], inertia
    [kg m^2], friction [N m s/rad]; time_constant [s]; speed_per_volt [rev/s/V] pair (0 =
    none)."""

    model: str
    time_constant: float
    resistance: float = 0.0
    motor_constant: float = 0.0
    inertia: float = 0.0
    friction: float = 0.0
    speed_per_volt: tuple = (0.0, 0.0)

    def fields(self) -> dict:
        r, j, tc = self.resistance, self.inertia, self.time_constant
        return {"motor": MOTOR_CODES[self.model], "resistance": r,
                "motor_constant": self.motor_constant, "inertia": j, "friction": self.friction,
                "time_constant": tc, "kv_f": self.speed_per_volt[0],
                "kv_r": self.speed_per_volt[1], "inv_r": 1.0 / r if r > 0 else 0.0,
                "inv_2pij": 1.0 / (2.0 * math.pi * j) if j > 0 else 0.0,
                "inv_tc": 1.0 / tc if tc > 0 else math.inf}


@dataclass(frozen=True)
class Limits:
    """speed [rev/s] pair (reverse as a magnitude), voltage [V] and current [A] (inf =
    none), dead_zone [V]."""

    speed: tuple
    voltage: float = math.inf
    current: float = math.inf
    dead_zone: float = 0.0

    def fields(self) -> dict:
        return {"nmax_f": self.speed[0], "nmax_r": self.speed[1], "vmax": self.voltage,
                "imax": self.current, "dead_zone": self.dead_zone}


@dataclass(frozen=True)
class Esc:
    """PWM map [us]: pwm_min < neutral < pwm_max, deadband each side of neutral; output
    voltage (u x supply_voltage [V]) | speed (u x n_max)."""

    pwm_min: float = 1100.0
    pwm_max: float = 1900.0
    neutral: float = 1500.0
    deadband: float = 0.0
    output: str = "voltage"
    supply_voltage: float = 0.0

    def fields(self) -> dict:
        return {"pwm_min": self.pwm_min, "pwm_max": self.pwm_max, "pwm_neutral": self.neutral,
                "pwm_deadband": self.deadband, "esc_output": ESC_OUTPUT_CODES[self.output],
                "esc_supply": self.supply_voltage}


@dataclass(frozen=True)
class Thruster:
    """One thruster: name, position [m] and unit direction (FRD), reaction torque factor
    (spin x scale), its parts, allocation weight, the command modes it accepts, and the thrust
    efficiency (eta+ for thrust along the direction, eta- against it; 1 = none lost): the
    hull receives (1 - t) eta T."""

    name: str
    position: np.ndarray
    direction: np.ndarray
    reaction: float
    propeller: Propeller
    motor: Motor
    limits: Limits
    esc: Esc
    allocation_weight: float
    modes: tuple
    efficiency: tuple = (1.0, 1.0)
    advance_over_ground: bool = False     # PVS: Va = (1 - w) |speed over ground|

    @property
    def hull_factor(self) -> tuple:
        """(forward, reverse) force on the hull per newton of propeller thrust, (1 - t) eta."""
        k = 1.0 - self.propeller.thrust_deduction
        return k * self.efficiency[0], k * self.efficiency[1]

    @property
    def diameter(self) -> float | None:
        return self.propeller.diameter

    def row(self) -> np.ndarray:
        """This thruster's row of the kernels' table."""
        f = {"direction": self.direction, "position": self.position, "reaction": self.reaction}
        for part in (self.propeller, self.motor, self.limits, self.esc):
            f.update(part.fields())
        kf, kr = self.hull_factor
        f.update(hull_f=kf, hull_r=kr, inv_hull_f=1.0 / kf, inv_hull_r=1.0 / kr,
                 va_over_ground=1.0 if self.advance_over_ground else 0.0)
        return THRUSTER_LAYOUT.build_row(f)

    def configuration_column(self) -> np.ndarray:
        """Column of B: [d; r x d] plus the reaction torque per newton on the hull at bollard,
        -reaction (Q/((1-t) eta+ T)) d on the forward branch."""
        d, r = self.direction, self.position
        col = np.concatenate([d, np.cross(r, d)])
        p = self.propeller
        if self.reaction != 0.0 and p.thrust[0] > 0.0:
            ratio = p.torque[0] / (self.hull_factor[0] * p.thrust[0])
            col[3:] += -self.reaction * ratio * d
        return col


@dataclass(frozen=True)
class Fin:
    """A fin or rudder: centre of pressure [m], rotation axis, chord at zero deflection (unit,
    perpendicular to the axis), area [m^2], C_L_alpha [1/rad], stall angle [rad], C_D0,
    induced-drag factor, max deflection [rad], max rate [rad/s], servo time constant [s];
    lift_angle effective (angle of attack of the local flow) | deflection (PVS: the
    deflection alone)."""

    name: str
    position: np.ndarray
    axis: np.ndarray
    chord: np.ndarray
    area: float
    cl_alpha: float
    stall_angle: float
    cd0: float
    induced_drag: float
    max_deflection: float
    max_rate: float
    time_constant: float
    lift_angle: str = "effective"
    flow_at_origin: bool = False          # PVS: the body origin's flow, no omega x r

    def row(self) -> np.ndarray:
        return FIN_LAYOUT.build_row({
            "position": self.position, "axis": self.axis, "chord": self.chord,
            "normal": np.cross(self.axis, self.chord), "area": self.area,
            "cl_alpha": self.cl_alpha, "stall": self.stall_angle, "cd0": self.cd0,
            "induced_drag": self.induced_drag, "max_deflection": self.max_deflection,
            "max_rate": self.max_rate, "servo_time_constant": self.time_constant,
            "lift_angle": LIFT_ANGLE_CODES[self.lift_angle],
            "flow_at_origin": 1.0 if self.flow_at_origin else 0.0})
