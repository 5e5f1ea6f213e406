"""Thrusters and fins as typed parts (SI, body FRD), the way the hull is ``HullParams``.

Built and validated from the vehicle file by :mod:`marine_sim.actuators.parse`; the kernels'
table rows are computed from them in one place, :mod:`marine_sim.actuators.layout`, so
nothing reads a column number. Pairs are ``(forward (n >= 0 or V >= 0), reverse)``; the
choices of ``Motor.model``, ``Esc.output`` and ``Fin.lift_angle`` are the keys of the code
tables there.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_sim.actuators.esc import pulse_of_unit, unit_of_pulse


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


@dataclass(frozen=True)
class Limits:
    """speed [rev/s] pair (reverse as a magnitude), voltage [V] and current [A] (inf =
    none), dead_zone [V]."""

    speed: tuple
    voltage: float = math.inf
    current: float = math.inf
    dead_zone: float = 0.0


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

    # The one ESC map of the thruster, for the hull (the kernels' table is computed from these
    # fields) and for every wire that carries pulses: the law is marine_sim.actuators.esc's.
    def unit(self, pwm: float) -> float:
        """Normalised output u in [-1, 1] of a pulse [us]; 0 for pwm <= 0 ("no pulse")."""
        return float(unit_of_pulse(float(pwm), self.pwm_min, self.neutral, self.pwm_max,
                                   self.deadband))

    def pulse(self, u: float) -> float:
        """Pulse [us] of output u (clamped to [-1, 1]): inside [pwm_min, pwm_max]."""
        u = min(max(float(u), -1.0), 1.0)
        return float(pulse_of_unit(u, self.pwm_min, self.neutral, self.pwm_max, self.deadband))

    def window(self) -> str:
        """The pulse window as text, e.g. ``1100-1900 us, neutral 1500 us``."""
        text = f"{self.pwm_min:g}-{self.pwm_max:g} us, neutral {self.neutral:g} us"
        return text + (f" +- {self.deadband:g} us deadband" if self.deadband else "")


@dataclass(frozen=True)
class Thruster:
    """One thruster: name, position [m] and unit direction (FRD), reaction torque factor
    (spin x scale), its parts, allocation weight, the command modes it accepts (names of
    :mod:`marine_sim.actuators.modes`), and the thrust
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

