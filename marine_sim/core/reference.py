"""Fossen's 6-DOF equations as the seeds write them, in plain numpy: a readable reference.

M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau, eta_dot = J(eta) nu (seed 000, "Equations of
motion"), with Euler angles (x, y, z, roll, pitch, yaw) in NED and nu = (u, v, w, p, q, r) in
FRD, SI units. Every matrix is built on every call and the acceleration is
``np.linalg.solve(M, ...)``: slow on purpose, so that each term reads like its equation.

It is the compiled core's hull model (:mod:`marine_sim.core.dynamics`, checked against this to
1e-9 in the tests) only for a submerged hull without the optional terms, deep below the
surface: no cross-flow drag, hull lift/drag, damping speed schedule, zeroed C_A entries,
surface hydrostatics or actuators. ``marine-sim bench`` times the core against it.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.constants import GRAVITY, WATER_DENSITY


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _coriolis_matrix(m, nu):
    a1 = m[:3, :3] @ nu[:3] + m[:3, 3:] @ nu[3:]
    a2 = m[3:, :3] @ nu[:3] + m[3:, 3:] @ nu[3:]
    c = np.zeros((6, 6))
    c[:3, 3:] = -_skew(a1)
    c[3:, :3] = -_skew(a1)
    c[3:, 3:] = -_skew(a2)
    return c


def _rotation(phi, theta, psi):
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    return np.array([[cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
                     [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
                     [-st, ct * sf, ct * cf]])


def reference_derivative(hull, x, tau, gravity=GRAVITY, rho=WATER_DENSITY):
    """Textbook numpy f(x, tau) for a submerged hull with no optional terms and no current.

    x = [x, y, z, roll, pitch, yaw, u, v, w, p, q, r] (Euler angles, NED/FRD). Hull terms only:
    M_RB + M_A, C_RB(nu) + C_A(nu) (no zeroed entries), D_l + D_q |nu| (no speed schedule),
    submerged restoring (no free surface); no cross-flow, lift/drag or actuators.
    """
    eta, nu = x[:6], x[6:]
    m, r_g, i_g = hull.mass, hull.center_of_gravity, hull.inertia
    s = _skew(r_g)
    m_rb = np.block([[m * np.eye(3), -m * s], [m * s, i_g - m * s @ s]])
    m_total = m_rb + hull.added_mass
    c = _coriolis_matrix(m_rb, nu) + _coriolis_matrix(hull.added_mass, nu)
    d = hull.linear_damping + hull.quadratic_damping @ np.diag(np.abs(nu))
    w, b = hull.weight_and_buoyancy(gravity, rho)
    r = _rotation(*eta[3:])
    f_g = r.T @ np.array([0.0, 0.0, w])
    f_b = r.T @ np.array([0.0, 0.0, -b])
    g = -np.concatenate([f_g + f_b, np.cross(r_g, f_g) + np.cross(hull.center_of_buoyancy, f_b)])
    nu_dot = np.linalg.solve(m_total, tau - c @ nu - d @ nu - g)
    phi, theta = eta[3], eta[4]
    t = np.array([[1.0, math.sin(phi) * math.tan(theta), math.cos(phi) * math.tan(theta)],
                  [0.0, math.cos(phi), -math.sin(phi)],
                  [0.0, math.sin(phi) / math.cos(theta), math.cos(phi) / math.cos(theta)]])
    j = np.zeros((6, 6))
    j[:3, :3] = r
    j[3:, 3:] = t
    return np.concatenate([j @ nu, nu_dot])


def reference_rk4_step(hull, x, tau, h):
    """One classical RK4 step of :func:`reference_derivative` (step ``h`` in s)."""
    k1 = reference_derivative(hull, x, tau)
    k2 = reference_derivative(hull, x + 0.5 * h * k1, tau)
    k3 = reference_derivative(hull, x + 0.5 * h * k2, tau)
    k4 = reference_derivative(hull, x + h * k3, tau)
    return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
