"""The vehicle's equations of motion and the fixed-step RK4 integrator (compiled hot path).

    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau
    eta_dot = J(eta) nu                         (seed 001 "The complete model"; seed 000 p. 39)

with nu_r = nu - nu_c. For an irrotational current constant in NED, nu_c = (R^T v_c, 0) and
nu_c_dot = (-omega x R^T v_c, 0), so M_A nu_r_dot = M_A nu_dot + M_A (omega x v_c_b, 0).
M = M_RB + M_A is constant and inverted once: added mass is part of the mass matrix, never a
force built from a lagged, differentiated acceleration.

State x = [p_ned (3), q_wxyz (4), nu (6), n_thrusters (m, rev/s), fin angles (k, rad)].
Input u = [body wrench (6, FRD), thruster commands (m), fin commands (k)].
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.actuators.kernel import actuator_derivative
from marine_sim.core._jit import jit, prange
from marine_sim.core.hydrodynamics import cross_flow_drag, damping_force, hull_lift_drag
from marine_sim.core.kinematics import quaternion_rate, rotation_matrix_into
from marine_sim.core.model import (EV_CURRENT, EV_DISTURBANCE, EV_RHO, HV_BUOYANCY, HV_CF,
                                   HV_CF_CD, HV_CF_DRAFT, HV_CF_LENGTH, HV_CF_STRIPS, HV_LD,
                                   HV_LD_AREA, HV_LD_CD0, HV_LD_CLA, HV_LD_E, HV_LD_SPAN,
                                   HV_MASKED, HV_RB, HV_RG, HV_SCHEDULE, HV_SURFACE, HV_WEIGHT,
                                   MAT_DLIN, MAT_DQUAD, MAT_G, MAT_MA, MAT_MASK, MAT_MINV,
                                   MAT_MRB)
from marine_sim.core.restoring import restoring_submerged, restoring_surface
from marine_sim.core.rigid_body import coriolis_force, coriolis_matrix

N_RIGID = 13  # position (3) + quaternion (4) + nu (6)
N_WRENCH = 6  # leading body-wrench entries of the input vector

# Term indices of `generalized_forces` (for diagnostics and tests).
TERMS = ("input_wrench", "disturbance", "coriolis_rigid_body", "coriolis_added_mass",
         "current_added_mass", "damping", "cross_flow_drag", "hull_lift_drag", "restoring",
         "actuators")


# Workspace layout (floats) shared by the kernels, so the hot path allocates nothing.
W_ROT, W_VC, W_NUR, W_TMP, W_TAU, W_TERMS = 0, 9, 12, 18, 24, 30
WORK_SIZE = W_TERMS + 6 * len(TERMS)


@jit
def generalized_forces(x, u, mats, hv, ev, thr, fin, modes, work, act_dot):
    """Each term of the right-hand side M nu_dot = sum(terms), body FRD [N, N m].

    Fills work[W_TERMS:] viewed as (len(TERMS), 6), the rotation R(q) at work[W_ROT:W_ROT+9]
    and writes the actuator-state derivative act_dot (m + k,).
    """
    terms = work[W_TERMS:W_TERMS + 60].reshape((10, 6))
    terms[:, :] = 0.0
    rot = work[W_ROT:W_ROT + 9].reshape((3, 3))
    rotation_matrix_into(x[3:7], rot)
    nu = x[7:13]
    # current seen in the body frame; nu_r = nu - (R^T v_c, 0)
    vc = work[W_VC:W_VC + 3]
    nu_r = work[W_NUR:W_NUR + 6]
    for i in range(3):
        vc[i] = rot[0, i] * ev[EV_CURRENT] + rot[1, i] * ev[EV_CURRENT + 1] + \
            rot[2, i] * ev[EV_CURRENT + 2]
    for i in range(6):
        nu_r[i] = nu[i] - vc[i] if i < 3 else nu[i]
    for j in range(6):
        terms[0, j] = u[j]
    for i in range(3):  # NED force and moment rotated into the body
        terms[1, i] = rot[0, i] * ev[EV_DISTURBANCE] + rot[1, i] * ev[EV_DISTURBANCE + 1] + \
            rot[2, i] * ev[EV_DISTURBANCE + 2]
        terms[1, i + 3] = rot[0, i] * ev[EV_DISTURBANCE + 3] + \
            rot[1, i] * ev[EV_DISTURBANCE + 4] + rot[2, i] * ev[EV_DISTURBANCE + 5]
    c = work[W_TMP:W_TMP + 6]
    coriolis_force(mats[MAT_MRB], nu, c)
    for j in range(6):
        terms[2, j] = -c[j]
    if hv[HV_MASKED] != 0.0:
        cm = coriolis_matrix(mats[MAT_MA], nu_r)
        for i in range(6):
            s = 0.0
            for j in range(6):
                s += cm[i, j] * mats[MAT_MASK, i, j] * nu_r[j]
            terms[3, i] = -s
    else:
        coriolis_force(mats[MAT_MA], nu_r, c)
        for j in range(6):
            terms[3, j] = -c[j]
    if vc[0] != 0.0 or vc[1] != 0.0 or vc[2] != 0.0:
        w0 = nu[4] * vc[2] - nu[5] * vc[1]
        w1 = nu[5] * vc[0] - nu[3] * vc[2]
        w2 = nu[3] * vc[1] - nu[4] * vc[0]
        for i in range(6):
            terms[4, i] = -(mats[MAT_MA, i, 0] * w0 + mats[MAT_MA, i, 1] * w1 +
                            mats[MAT_MA, i, 2] * w2)
    damping_force(mats[MAT_DLIN], mats[MAT_DQUAD], hv[HV_SCHEDULE:HV_SCHEDULE + 6], nu_r,
                  terms[5])
    if hv[HV_CF] != 0.0:
        cross_flow_drag(hv[HV_CF_LENGTH], hv[HV_CF_DRAFT], hv[HV_CF_CD], int(hv[HV_CF_STRIPS]),
                        ev[EV_RHO], nu_r, terms[6])
    if hv[HV_LD] != 0.0:
        hull_lift_drag(hv[HV_LD_SPAN], hv[HV_LD_AREA], hv[HV_LD_CD0], hv[HV_LD_CLA],
                       hv[HV_LD_E], ev[EV_RHO], nu_r, terms[7])
    if hv[HV_SURFACE] != 0.0:
        roll = math.atan2(rot[2, 1], rot[2, 2])
        s = -rot[2, 0]
        pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
        restoring_surface(mats[MAT_G], x[2], roll, pitch, terms[8])
    else:
        restoring_submerged(hv[HV_WEIGHT], hv[HV_BUOYANCY], hv[HV_RG:HV_RG + 3],
                            hv[HV_RB:HV_RB + 3], rot, terms[8])
    if act_dot.shape[0] > 0:
        actuator_derivative(thr, fin, modes, x[N_RIGID:], u[N_WRENCH:], nu_r, ev[EV_RHO],
                            terms[9], act_dot)


@jit
def derivative(x, u, mats, hv, ev, thr, fin, modes, xdot, work):
    """x_dot = f(x, u): writes the state derivative into xdot (same length as x).

    work is a scratch array of WORK_SIZE floats (no allocation in the hot path).
    """
    generalized_forces(x, u, mats, hv, ev, thr, fin, modes, work, xdot[N_RIGID:])
    terms = work[W_TERMS:W_TERMS + 60].reshape((10, 6))
    tau = work[W_TAU:W_TAU + 6]
    for j in range(6):
        s = 0.0
        for i in range(10):
            s += terms[i, j]
        tau[j] = s
    minv = mats[MAT_MINV]
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += minv[i, j] * tau[j]
        xdot[7 + i] = s
    rot = work[W_ROT:W_ROT + 9].reshape((3, 3))
    for i in range(3):
        xdot[i] = rot[i, 0] * x[7] + rot[i, 1] * x[8] + rot[i, 2] * x[9]
    quaternion_rate(x[3:7], x[10:13], xdot[3:7])


@jit
def rk4_steps(x, u, mats, hv, ev, thr, fin, modes, h, nsteps):
    """Advance x in place by nsteps classical RK4 steps of h seconds; renormalise the quaternion
    after each step. Returns False (and stops) as soon as the state is not finite."""
    n = x.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    work = np.empty(WORK_SIZE)
    for _ in range(nsteps):
        derivative(x, u, mats, hv, ev, thr, fin, modes, k1, work)
        for i in range(n):
            xt[i] = x[i] + 0.5 * h * k1[i]
        derivative(xt, u, mats, hv, ev, thr, fin, modes, k2, work)
        for i in range(n):
            xt[i] = x[i] + 0.5 * h * k2[i]
        derivative(xt, u, mats, hv, ev, thr, fin, modes, k3, work)
        for i in range(n):
            xt[i] = x[i] + h * k3[i]
        derivative(xt, u, mats, hv, ev, thr, fin, modes, k4, work)
        finite = True
        for i in range(n):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            if not math.isfinite(x[i]):
                finite = False
        if not finite:
            return False
        qn = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
        for i in range(3, 7):
            x[i] /= qn
    return True


@jit(parallel=True)
def rk4_steps_batch(xs, us, mats, hv, ev, thr, fin, modes, h, nsteps, ok):
    """Advance N vehicles (rows of xs, inputs rows of us) that share one parameter set; ok[i]
    is set False where vehicle i's state stopped being finite (its row is left as it was then)."""
    for i in prange(xs.shape[0]):
        ok[i] = rk4_steps(xs[i], us[i], mats, hv, ev, thr, fin, modes, h, nsteps)
