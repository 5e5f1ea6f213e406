"""Rigid-body mass and Coriolis-centripetal terms (Unit 02, "M_RB and C_RB"; Fossen 2011 §3.3).

Body origin CO (any point fixed in the body), CG at r_g (FRD, m). The inertia tensor I_g is
given about the CG; about CO it is I_o = I_g - m S(r_g)^2 (parallel-axis theorem).
"""
from __future__ import annotations

import numpy as np

from marine_sim.jit import jit
from marine_sim.core.kinematics import skew


def rigid_body_mass_matrix(mass: float, r_g: np.ndarray, inertia_cg: np.ndarray) -> np.ndarray:
    """M_RB (6x6) about CO: [[m I3, -m S(r_g)], [m S(r_g), I_g - m S(r_g)^2]] [kg, kg m, kg m^2]."""
    s = np.asarray(skew(np.asarray(r_g, dtype=float)))
    m_rb = np.zeros((6, 6))
    m_rb[:3, :3] = mass * np.eye(3)
    m_rb[:3, 3:] = -mass * s
    m_rb[3:, :3] = mass * s
    m_rb[3:, 3:] = np.asarray(inertia_cg, dtype=float) - mass * s @ s
    return m_rb


@jit(inline=True)
def coriolis_force(matrices, k, work, src, dst):
    """Adds -C(nu) nu into work[dst], for the skew-symmetric C(nu) of the symmetric 6x6 mass
    matrix m = matrices[k] and nu = work[src] (see :func:`coriolis_matrix` for the matrix).

    C(nu) = [[0, -S(M11 nu1 + M12 nu2)], [-S(M11 nu1 + M12 nu2), -S(M21 nu1 + M22 nu2)]]
    (Fossen 2011, Thm 3.2), so C(nu) nu = [omega x a1 ; v x a1 + omega x a2] with
    a1 = M11 v + M12 omega, a2 = M21 v + M22 omega. nu^T C(nu) nu = 0, so this term neither
    adds nor removes kinetic energy. Used for C_RB (M_RB, nu) and C_A (M_A, nu_r). The result
    is a force acting on the vehicle [N, N m], hence the minus sign.
    """
    a10 = a11 = a12 = a20 = a21 = a22 = 0.0
    for j in range(6):
        nj = work[src, j]
        a10 += matrices[k, 0, j] * nj
        a11 += matrices[k, 1, j] * nj
        a12 += matrices[k, 2, j] * nj
        a20 += matrices[k, 3, j] * nj
        a21 += matrices[k, 4, j] * nj
        a22 += matrices[k, 5, j] * nj
    u, v, w = work[src, 0], work[src, 1], work[src, 2]
    p, q, r = work[src, 3], work[src, 4], work[src, 5]
    work[dst, 0] -= q * a12 - r * a11
    work[dst, 1] -= r * a10 - p * a12
    work[dst, 2] -= p * a11 - q * a10
    work[dst, 3] -= v * a12 - w * a11 + q * a22 - r * a21
    work[dst, 4] -= w * a10 - u * a12 + r * a20 - p * a22
    work[dst, 5] -= u * a11 - v * a10 + p * a21 - q * a20


@jit
def coriolis_matrix(m, nu):
    """C(nu) (6x6) of :func:`coriolis_force` as a matrix (for masked added-mass terms, tests)."""
    a1 = np.zeros(3)
    a2 = np.zeros(3)
    for i in range(3):
        for j in range(6):
            a1[i] += m[i, j] * nu[j]
            a2[i] += m[i + 3, j] * nu[j]
    c = np.zeros((6, 6))
    s1 = skew(a1)
    s2 = skew(a2)
    for i in range(3):
        for j in range(3):
            c[i, j + 3] = -s1[i, j]
            c[i + 3, j] = -s1[i, j]
            c[i + 3, j + 3] = -s2[i, j]
    return c


@jit
def masked_coriolis_force(matrices, k, kmask, work, src, dst):
    """Adds -(C(nu) * mask) nu into work[dst]: C(nu) of :func:`coriolis_matrix` for matrices[k]
    and nu = work[src], with the entries where matrices[kmask] == 0 removed (the PVS REMUS
    convention of dropping the Munk moment; opt-in only)."""
    c = coriolis_matrix(matrices[k], work[src])
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += c[i, j] * matrices[kmask, i, j] * work[src, j]
        work[dst, i] -= s
