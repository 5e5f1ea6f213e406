"""The kernels' flat parameter tables, declared as (name, width) fields; offsets are computed.

A thruster or fin is parsed into typed parts (:mod:`marine_sim.actuators.parts`); the
compiled kernels read one float64 row per actuator. :data:`THRUSTER_LAYOUT` and
:data:`FIN_LAYOUT` are the one declaration of those rows: :mod:`marine_sim.actuators.kernel`
takes its column constants from them and :func:`build_row` fills a row from named values, so
no column number is typed anywhere.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np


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
