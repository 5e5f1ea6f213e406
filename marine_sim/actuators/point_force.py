"""The body wrench of a force at a point (numba nopython subset), for every kernel that adds one:
fins (:mod:`marine_sim.actuators.fin_kernel`), the payload weight
(:mod:`marine_sim.core.restoring`) and the waves' Froude-Krylov force at the centre of
buoyancy (:mod:`marine_sim.core.dynamics`). A module of its own at the actuators' layer, the
lowest that holds kernels, so that the fins and the core share it."""
from __future__ import annotations

from marine_sim.jit import jit


@jit(inline=True)
def add_point_force(out, row, fx, fy, fz, rx, ry, rz):
    """Adds the wrench of force f = (fx, fy, fz) [N] acting at r = (rx, ry, rz) [m] (both body
    FRD, r from the body origin) into out[row, :6]: (f, r x f) [N, N m]."""
    out[row, 0] += fx
    out[row, 1] += fy
    out[row, 2] += fz
    out[row, 3] += ry * fz - rz * fy
    out[row, 4] += rz * fx - rx * fz
    out[row, 5] += rx * fy - ry * fx
