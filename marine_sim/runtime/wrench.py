"""Body wrench -> actuator commands for the runner (``cmd_wrench``).

:class:`WrenchAllocator` uses :func:`marine_sim.actuators.allocate` (weighted, saturation-aware;
the same allocation as the ``allocator`` node and ``marine-sim allocate``) at the vehicle's
current surge speed; a vehicle without thrusters gets the wrench applied directly to the hull
(``Simulator.set_body_wrench``: ideal actuation).
"""
from __future__ import annotations

import numpy as np

from marine_sim.actuators import allocate
from marine_sim.constants import WATER_DENSITY


class WrenchAllocator:
    """tau (6, FRD) -> (thruster commands or None, fin angles or None, hull wrench or None);
    ``direct`` is True when the wrench goes straight onto the hull (no thrusters).

    tau must already have passed :func:`marine_sim.actuators.allocation.check_wrench` where it
    entered (``Runner.submit_wrench``, the allocator node's subscription): it is not checked
    again here."""

    def __init__(self, act, mode: str, rho: float = WATER_DENSITY):
        self.act, self.mode, self.rho = act, mode, rho
        self.direct = act.n_thrusters == 0
        self.reason = "the vehicle has no thrusters" if self.direct else ""
        if not self.direct:
            self(np.zeros(6))   # warm-up: the first call imports and compiles

    def __call__(self, tau, speed: float = 0.0):
        tau = np.asarray(tau, dtype=float)
        if self.direct:
            return None, None, tau
        a = allocate(self.act, tau, speed=float(speed), mode=self.mode, rho=self.rho,
                     wrench_checked=True)
        return np.asarray(a.command, dtype=float), np.asarray(a.fin_angle, dtype=float), None
