"""Hydrodynamic terms acting on the velocity relative to the water nu_r = nu - nu_c.

Unit 02 ("Added mass", "Linear + quadratic damping"); Indiveri 2004 pp. 17-27 (added mass and its
Coriolis term, viscous drag and lift). All forces are body FRD [N, N m]; they are written as the
generalised force *acting on* the vehicle (so damping is -D(nu_r) nu_r), which the dynamics add
to the right-hand side. Coefficients are positive magnitudes.

Optional terms used by Fossen's REMUS 100 and Otter models (PythonVehicleSimulator, PVS):
cross-flow drag by strip theory with Hoerner's 2-D drag curve, hull lift and drag as a
low-aspect-ratio wing, and linear damping scheduled on speed.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.jit import jit

# Hoerner's 2-D cross-flow drag coefficient of a ship section vs B/(2T) (Hoerner 1965; the
# same digitised curve as Fossen's MSS/PVS `Hoerner`).
_HOERNER_B_2T = np.array([0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585,
                          0.6464, 0.8336, 0.9880, 1.3081, 1.6392, 1.8600, 2.3129, 2.6000,
                          3.0088, 3.4508, 3.7379, 4.0031])
_HOERNER_CD = np.array([1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836,
                        0.9986, 0.8796, 0.8284, 0.7599, 0.6914, 0.6571, 0.6307, 0.5962,
                        0.5868, 0.5859, 0.5599, 0.5593])


def hoerner_drag_coefficient(beam: float, draft: float) -> float:
    """2-D cross-flow drag coefficient C_D(B/2T) by linear interpolation of Hoerner's curve."""
    return float(np.interp(beam / (2.0 * draft), _HOERNER_B_2T, _HOERNER_CD))


def wing_lift_slope(span: float, area: float) -> float:
    """C_L_alpha [1/rad] of a low-aspect-ratio wing: pi AR / (1 + sqrt(1 + (AR/2)^2)),
    AR = b^2/S."""
    ar = span * span / area
    return math.pi * ar / (1.0 + math.sqrt(1.0 + (ar / 2.0) ** 2))


@jit(inline=True)
def damping_force(matrices, k_lin, k_quad, hull, sched0, work, src, dst):
    """Adds -D(nu_r) nu_r into work[dst] for nu_r = work[src]: linear D_l nu_r with D_l =
    matrices[k_lin] (row i scaled by exp(-k_i U_r), k = hull[sched0:sched0+6]) plus the quadratic
    sum_j D_q[i, j] |nu_r_j| nu_r_j with D_q = matrices[k_quad]."""
    u_r = math.sqrt(work[src, 0] ** 2 + work[src, 1] ** 2 + work[src, 2] ** 2)
    for i in range(6):
        lin = 0.0
        quad = 0.0
        for j in range(6):
            nj = work[src, j]
            lin += matrices[k_lin, i, j] * nj
            quad += matrices[k_quad, i, j] * abs(nj) * nj
        if hull[sched0 + i] != 0.0:
            lin *= math.exp(-hull[sched0 + i] * u_r)
        work[dst, i] -= lin + quad


@jit(inline=True)
def cross_flow_drag(length, draft, cd_2d, strips, ends, rho, work, src, dst):
    """Adds sway force Y and yaw moment N of strip-theory cross-flow drag into work[dst], for
    nu_r = work[src].

    Y = -1/2 rho T C_D int_{-L/2}^{L/2} |v_r + x r| (v_r + x r) dx, N likewise with weight x;
    integrated with the midpoint rule over `strips` strips covering exactly L; with ``ends``
    (PVS compatibility) summed instead at the strips + 1 points x = -L/2 + i L/strips, each
    L/strips wide, as PVS does (21 strips of L/20: 1.05 L). T is the draft (section
    height) [m].
    """
    dx = length / strips
    v_r = work[src, 1]
    r = work[src, 5]
    y = 0.0
    n = 0.0
    count = strips + 1 if ends else strips
    offset = 0.0 if ends else 0.5
    for i in range(count):
        x = -0.5 * length + (i + offset) * dx
        ucf = v_r + x * r
        f = abs(ucf) * ucf * dx
        y += f
        n += x * f
    k = 0.5 * rho * draft * cd_2d
    work[dst, 1] -= k * y
    work[dst, 5] -= k * n


@jit(inline=True)
def hull_lift_drag(span, area, cd0, cl_alpha, oswald, rho, work, src, dst):
    """Adds the hull's lift and drag as a low-aspect-ratio wing into work[dst] (X and Z), for
    nu_r = work[src].

    alpha = atan2(w_r, u_r), U_r = |(u_r, v_r, w_r)|, C_L = C_L_alpha alpha,
    C_D = C_D0 + C_L^2 / (pi e AR); drag opposes the flow, lift is normal to it in the x-z plane
    (Fossen's `forceLiftDrag`; Beard & McLain 2012).
    """
    u_r, v_r, w_r = work[src, 0], work[src, 1], work[src, 2]
    speed2 = u_r * u_r + v_r * v_r + w_r * w_r
    if speed2 == 0.0:
        return
    alpha = math.atan2(w_r, u_r)
    ar = span * span / area
    cl = cl_alpha * alpha
    cd = cd0 + cl * cl / (math.pi * oswald * ar)
    q = 0.5 * rho * speed2 * area
    f_drag = q * cd
    f_lift = q * cl
    ca, sa = math.cos(alpha), math.sin(alpha)
    work[dst, 0] += -ca * f_drag + sa * f_lift
    work[dst, 2] += -sa * f_drag - ca * f_lift
