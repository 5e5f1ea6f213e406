"""The kernels' flat parameter tables, computed from the typed parts in this one place.

A thruster or fin is parsed into typed parts (:mod:`marine_sim.actuators.parts`); the
compiled kernels read one float64 row per actuator. :data:`THRUSTER_LAYOUT` and
:data:`FIN_LAYOUT` declare those rows as (name, width) fields with computed offsets
(:mod:`marine_sim.actuators.kernel` and :mod:`marine_sim.actuators.fin_kernel` take their
column constants from them), :func:`thruster_row` and :func:`fin_row` fill a row from a part,
and the integer codes stored in the rows (motor model, ESC output, lift angle) are declared
here once: the parser's choices, the rows and the kernels (numba reads the module-level ints
as constants) all take them from this module. The command-mode codes live in the mode table,
:mod:`marine_sim.actuators.modes`.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

# ----------------------------------------------------------------------------- codes
# motor model (Motor.model), ESC output (Esc.output), fin lift angle (Fin.lift_angle)
MOTOR_STATIC, MOTOR_LAG, MOTOR_DC = 0, 1, 2
MOTOR_CODES = {"static": MOTOR_STATIC, "lag": MOTOR_LAG, "dc": MOTOR_DC}
ESC_VOLTAGE, ESC_SPEED = 0, 1
ESC_OUTPUT_CODES = {"voltage": ESC_VOLTAGE, "speed": ESC_SPEED}
LIFT_EFFECTIVE, LIFT_DEFLECTION = 0, 1
LIFT_ANGLE_CODES = {"effective": LIFT_EFFECTIVE, "deflection": LIFT_DEFLECTION}


class TableLayout:
    """Consecutive named fields of given widths in one float64 row."""

    def __init__(self, fields):
        self.fields = tuple(fields)
        self._offset, self._width = {}, {}
        at = 0
        for name, width in self.fields:
            self._offset[name], self._width[name] = at, width
            at += width
        self.size = at

    def offset(self, name: str) -> int:
        return self._offset[name]

    def slice(self, name: str) -> slice:
        """The field's entries, for Python-side indexing (compiled kernels take the offset)."""
        return slice(self._offset[name], self._offset[name] + self._width[name])

    def build_row(self, values: Mapping[str, object]) -> np.ndarray:
        """A row from {field: value} (scalars or sequences of the field's width); every
        field must be given."""
        missing = set(self._offset) - set(values)
        if missing:
            raise KeyError(f"no value for table fields {sorted(missing)}")
        row = np.zeros(self.size)
        for name, v in values.items():
            o, w = self._offset[name], self._width[name]
            row[o:o + w] = np.asarray(v, dtype=float).reshape(w)
        return row


# Per thruster: geometry, propeller (T/rho = ct n|n| + ctv |n| Va and Q/rho likewise, forward
# (n >= 0) and reverse coefficients), the hull's share of the thrust per direction of the
# thrust (hull_f / hull_r = (1 - t) eta+-), motor, limits, ESC, and the reciprocals the kernels
# multiply by (a division is a long dependent latency on the hot path).
THRUSTER_LAYOUT = TableLayout((
    ("direction", 3), ("position", 3), ("reaction", 1),
    ("ct_f", 1), ("ctv_f", 1), ("ct_r", 1), ("ctv_r", 1),
    ("cq_f", 1), ("cqv_f", 1), ("cq_r", 1), ("cqv_r", 1),
    ("wake", 1), ("deduction", 1), ("hull_f", 1), ("hull_r", 1),
    ("motor", 1), ("resistance", 1), ("motor_constant", 1), ("inertia", 1), ("friction", 1),
    ("time_constant", 1), ("kv_f", 1), ("kv_r", 1),
    ("vmax", 1), ("imax", 1), ("nmax_f", 1), ("nmax_r", 1), ("dead_zone", 1),
    ("pwm_min", 1), ("pwm_max", 1), ("pwm_neutral", 1), ("pwm_deadband", 1),
    ("esc_output", 1), ("esc_supply", 1),
    ("inv_r", 1), ("inv_2pij", 1), ("inv_tc", 1),
    ("inv_hull_f", 1), ("inv_hull_r", 1), ("va_over_ground", 1),
))

# Per fin: geometry (position, rotation axis, chord and normal at zero deflection), section,
# servo.
FIN_LAYOUT = TableLayout((
    ("position", 3), ("axis", 3), ("chord", 3), ("normal", 3),
    ("area", 1), ("cl_alpha", 1), ("stall", 1), ("cd0", 1), ("induced_drag", 1),
    ("max_deflection", 1), ("max_rate", 1), ("servo_time_constant", 1), ("lift_angle", 1),
    ("flow_at_origin", 1),
))


def thruster_row(t) -> np.ndarray:
    """The kernels' row of a :class:`~marine_sim.actuators.parts.Thruster`."""
    p, m, lim, esc = t.propeller, t.motor, t.limits, t.esc
    r, j, tc = m.resistance, m.inertia, m.time_constant
    kf, kr = t.hull_factor
    return THRUSTER_LAYOUT.build_row({
        "direction": t.direction, "position": t.position, "reaction": t.reaction,
        "ct_f": p.thrust[0], "ct_r": p.thrust[1],
        "ctv_f": p.thrust_advance[0], "ctv_r": p.thrust_advance[1],
        "cq_f": p.torque[0], "cq_r": p.torque[1],
        "cqv_f": p.torque_advance[0], "cqv_r": p.torque_advance[1],
        "wake": p.wake_fraction, "deduction": p.thrust_deduction,
        "hull_f": kf, "hull_r": kr, "inv_hull_f": 1.0 / kf, "inv_hull_r": 1.0 / kr,
        "motor": MOTOR_CODES[m.model], "resistance": r, "motor_constant": m.motor_constant,
        "inertia": j, "friction": m.friction, "time_constant": tc,
        "kv_f": m.speed_per_volt[0], "kv_r": m.speed_per_volt[1],
        "inv_r": 1.0 / r if r > 0 else 0.0,
        "inv_2pij": 1.0 / (2.0 * math.pi * j) if j > 0 else 0.0,
        "inv_tc": 1.0 / tc if tc > 0 else math.inf,
        "nmax_f": lim.speed[0], "nmax_r": lim.speed[1], "vmax": lim.voltage,
        "imax": lim.current, "dead_zone": lim.dead_zone,
        "pwm_min": esc.pwm_min, "pwm_max": esc.pwm_max, "pwm_neutral": esc.neutral,
        "pwm_deadband": esc.deadband, "esc_output": ESC_OUTPUT_CODES[esc.output],
        "esc_supply": esc.supply_voltage,
        "va_over_ground": 1.0 if t.advance_over_ground else 0.0})


def fin_row(f) -> np.ndarray:
    """The kernels' row of a :class:`~marine_sim.actuators.parts.Fin`."""
    return FIN_LAYOUT.build_row({
        "position": f.position, "axis": f.axis, "chord": f.chord,
        "normal": np.cross(f.axis, f.chord), "area": f.area,
        "cl_alpha": f.cl_alpha, "stall": f.stall_angle, "cd0": f.cd0,
        "induced_drag": f.induced_drag, "max_deflection": f.max_deflection,
        "max_rate": f.max_rate, "servo_time_constant": f.time_constant,
        "lift_angle": LIFT_ANGLE_CODES[f.lift_angle],
        "flow_at_origin": 1.0 if f.flow_at_origin else 0.0})


def thruster_table(thrusters) -> np.ndarray:
    """(m, THRUSTER_LAYOUT.size) read-only table of a sequence of thrusters."""
    return _table([thruster_row(t) for t in thrusters], THRUSTER_LAYOUT.size)


def fin_table(fins) -> np.ndarray:
    """(k, FIN_LAYOUT.size) read-only table of a sequence of fins."""
    return _table([fin_row(f) for f in fins], FIN_LAYOUT.size)


def _table(rows, width) -> np.ndarray:
    tab = np.array(rows, dtype=float).reshape(len(rows), width)
    tab.setflags(write=False)
    return tab
