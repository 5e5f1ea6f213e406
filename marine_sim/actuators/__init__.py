"""Actuators: thrusters (motor, ESC, propeller) and fins, forward and inverse, and allocation.

* :func:`parse_actuators` reads a vehicle file's ``thrusters:`` / ``fins:`` (schema in
  :mod:`marine_sim.actuators.config`) into an immutable :class:`ActuatorSet` of typed parts
  (:class:`Thruster`, :class:`Fin`);
* :mod:`marine_sim.actuators.kernel`: the compiled forward chain the core's RK4 calls;
* :mod:`marine_sim.actuators.inverse`: thrust -> n -> rpm / voltage / pwm / normalized
  (exact inverses; the modes: :mod:`marine_sim.actuators.modes`);
* :func:`allocate`: wanted body wrench -> per-thruster thrust, speed and command (+ fins).
"""
from marine_sim.actuators import kernel  # noqa: F401
from marine_sim.actuators.config import (ActuatorSet, configuration_matrix,  # noqa: F401
                                         parse_actuators)
from marine_sim.actuators.modes import MODES  # noqa: F401
from marine_sim.actuators.parts import Fin, Thruster  # noqa: F401


def __getattr__(name):  # lazy: allocation pulls in more numpy code than the loader needs
    if name in ("allocate", "Allocation"):
        from marine_sim.actuators import allocation

        return getattr(allocation, name)
    raise AttributeError(name)
