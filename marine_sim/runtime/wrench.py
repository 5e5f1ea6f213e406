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

    A bad tau raises ValueError (:func:`marine_sim.actuators.allocation.check_wrench`)."""

    def __init__(self, act, mode: str, rho: float = WATER_DENSITY):
        self.act, self.mode, self.rho = act, mode, rho
        self.direct = act.n_thrusters == 0
        self.reason = "the vehicle has no thrusters" if self.direct else ""
        self.last = None            # the latest Allocation (its saturation, scale, unachieved)
        self.saturated_count = 0    # allocations that hit an actuator limit
        if not self.direct:
            self(np.zeros(6))   # warm-up: the first call imports and compiles
            self.last, self.saturated_count = None, 0

    def __call__(self, tau, speed: float = 0.0):
        tau = np.asarray(tau, dtype=float)
        if self.direct:
            return None, None, tau
        a = allocate(self.act, tau, speed=float(speed), mode=self.mode, rho=self.rho)
        self.last = a
        self.saturated_count += bool(np.any(a.saturated))
        return np.asarray(a.command, dtype=float), np.asarray(a.fin_angle, dtype=float), None

    def saturation(self) -> dict:
        """The latest allocation's limits as text: ``allocation_saturated`` (the actuators at
        a limit, thrusters then fins), ``allocation_scale`` (fraction of the wanted wrench
        met), ``allocation_unachieved`` (wanted - achieved, FRD [N, N m]) and
        ``allocation_saturated_count`` (allocations that hit a limit so far)."""
        a = self.last
        names = list(self.act.thruster_names) + list(self.act.fin_names)
        un = None if a is None else a.unachieved
        if un is not None:     # rounding residue of the solver is no shortfall
            un = np.where(np.abs(un) < 1e-9 * max(1.0, float(np.abs(un).max())), 0.0, un)
        return {"allocation_saturated": "" if a is None else
                ",".join(n for n, s in zip(names, a.saturated) if s),
                "allocation_scale": "" if a is None else f"{a.scale:.4g}",
                "allocation_unachieved": "" if a is None else
                " ".join(f"{v:.4g}" for v in un + 0.0),
                "allocation_saturated_count": self.saturated_count}
