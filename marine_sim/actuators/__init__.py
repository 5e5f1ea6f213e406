"""PLACEHOLDER by the lead (empty actuator set); the actuators helper replaces this module."""
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ActuatorSet:
    thruster_names: tuple = ()
    fin_names: tuple = ()
    thr_table: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))
    fin_table: np.ndarray = field(default_factory=lambda: np.zeros((0, 1)))
    default_mode: str = "thrust"

    @property
    def n_thrusters(self):
        return len(self.thruster_names)

    @property
    def n_fins(self):
        return len(self.fin_names)

    @property
    def configuration_matrix(self):
        return np.zeros((6, 0))

    def mode_code(self, mode):
        return 0


def parse_actuators(raw, source):
    return ActuatorSet()
