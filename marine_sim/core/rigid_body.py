"""Rigid-body mass and Coriolis-centripetal terms (seed 001, "M_RB and C_RB"; Fossen 2011 §3.3).

Body origin CO (any point fixed in the body), CG at r_g (FRD, m). The inertia tensor I_g is
given about the CG; about CO it is I_o = I_g - m S(r_g)^2 (parallel-axis theorem).
"""
from __future__ import annotations

import numpy as np

from marine_sim.core._jit import jit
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
def coriolis_force(m, nu, out):
    """Adds -C(nu) nu into out, for the skew-symmetric C(nu) of a symmetric 6x6 mass matrix m.

    C(nu) = [[0, -S(M11 nu1 + M12 nu2)], [-S(M11 nu1 + M12 nu2), -S(M21 nu1 + M22 nu2)]]
    (Fossen 2011, Thm 3.2), so C(nu) nu = [omega x a1 ; v x a1 + omega x a2] with
    a1 = M11 v + M12 omega, a2 = M21 v + M22 omega. nu^T C(nu) nu = 0, so this term neither
    adds nor removes kinetic energy. Used for C_RB (m = M_RB, nu) and C_A (m = M_A, nu_r).
    out is a 6-vector [N, N m] of forces acting on the vehicle, hence the minus sign.
    """
    a10 = a11 = a12 = a20 = a21 = a22 = 0.0
    for j in range(6):
        a10 += m[0, j] * nu[j]
        a11 += m[1, j] * nu[j]
        a12 += m[2, j] * nu[j]
        a20 += m[3, j] * nu[j]
        a21 += m[4, j] * nu[j]
        a22 += m[5, j] * nu[j]
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    out[0] -= q * a12 - r * a11
    out[1] -= r * a10 - p * a12
    out[2] -= p * a11 - q * a10
    out[3] -= v * a12 - w * a11 + q * a22 - r * a21
    out[4] -= w * a10 - u * a12 + r * a20 - p * a22
    out[5] -= u * a11 - v * a10 + p * a21 - q * a20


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
def masked_coriolis_force(m, mask, nu, out):
    """Adds -(C(nu) * mask) nu into out: C(nu) of :func:`coriolis_matrix` with entries where
    mask == 0 removed (the PVS REMUS convention of dropping the Munk moment; opt-in only)."""
    c = coriolis_matrix(m, nu)
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += c[i, j] * mask[i, j] * nu[j]
        out[i] -= s
