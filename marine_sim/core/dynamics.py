"""The vehicle's equations of motion and the fixed-step RK4 integrator (compiled hot path).

    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau
    (PVS compatibility, rigid_body_coriolis_relative: M_RB nu_r_dot + C_RB(nu_r) nu_r instead)
    eta_dot = J(eta) nu                         (Unit 02 "The complete model"; Indiveri 2004 p. 39)

with nu_r = nu - nu_c. For an irrotational current constant in NED, nu_c = (R^T v_c, 0) and
nu_c_dot = (-omega x R^T v_c, 0), so M_A nu_r_dot = M_A nu_dot + M_A (omega x v_c_b, 0).
M = M_RB + M_A is constant and inverted once: added mass is part of the mass matrix, never a
force built from a lagged, differentiated acceleration.

State x = [p_ned (3), q_wxyz (4), nu (6), n_thrusters (m, rev/s), fin angles (k, rad)]
(:data:`STATE_LAYOUT`). Input u = [body wrench (6, FRD), thruster commands (m), fin commands (k)].

Every kernel takes (x, u) and then the parameter arrays of
:class:`~marine_sim.core.simulator.KernelArgs`, named alike in every kernel: ``matrices``
(MAT_COUNT, 6, 6) the hull's matrices (MAT_* of :mod:`marine_sim.core.model`), ``hull``
(HV_SIZE,) the hull's values (HV_*), ``env`` (EV_SIZE,) the environment's (EV_*),
``thrusters`` and ``fins`` the actuator tables (:mod:`marine_sim.actuators.layout`) and
``modes`` the per-thruster command-mode codes.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.actuators.kernel import actuator_rates
from marine_sim.actuators.layout import TableLayout
from marine_sim.actuators.point_force import add_point_force
from marine_sim.jit import jit, prange
from marine_sim.core.hydrodynamics import cross_flow_drag, damping_force, hull_lift_drag
from marine_sim.core.kinematics import (quaternion_rate, quaternion_to_euler_into,
                                        rotation_matrix_into)
from marine_sim.core.model import (EV_CURRENT, EV_DISTURBANCE, EV_FLUID_ACC, EV_G, EV_RHO,
                                   EV_SEA, EV_WAVE_WRENCH, EV_WIND_WRENCH, HV_BUOYANCY,
                                   HV_DISPLACED_MASS, HV_FK_VERTICAL,
                                   HV_CF, HV_CF_CD, HV_CF_DRAFT, HV_CF_ENDS, HV_CF_LENGTH,
                                   HV_CF_STRIPS, HV_CRB_RELATIVE, HV_DRAG_RHO,
                                   HV_PAYLOAD_M, HV_PAYLOAD_R, HV_RESTORE_LINEAR,
                                   HV_HEIGHT, HV_LD, HV_LD_AREA, HV_LD_CD0, HV_LD_CLA, HV_LD_E,
                                   HV_LD_SPAN, HV_MASKED, HV_RB, HV_RG, HV_SCHEDULE, HV_SURFACE,
                                   HV_WEIGHT, MAT_DLIN, MAT_DQUAD, MAT_G, MAT_MA, MAT_MASK,
                                   MAT_MINV, MAT_MRB)
from marine_sim.core.restoring import payload_force, restoring_submerged, restoring_surface
from marine_sim.core.rigid_body import coriolis_force, masked_coriolis_force

# The rigid-body part of the state vector: position NED [m], quaternion w, x, y, z, and
# nu = (u, v, w) [m/s] then (p, q, r) [rad/s], FRD; the actuator states follow it. Python code
# indexes with the X_* slices, the compiled kernels with the XI_* first offsets (module-level
# ints, which numba reads as constants; a slice would make a view, see the calling convention
# below).
STATE_LAYOUT = TableLayout((("position", 3), ("quaternion", 4), ("velocity", 3), ("rates", 3)))
N_RIGID = STATE_LAYOUT.size
N_WRENCH = 6  # leading body-wrench entries of the input vector
X_POSITION, X_QUATERNION = STATE_LAYOUT.slice("position"), STATE_LAYOUT.slice("quaternion")
X_VELOCITY, X_RATES = STATE_LAYOUT.slice("velocity"), STATE_LAYOUT.slice("rates")
X_NU = slice(X_VELOCITY.start, X_RATES.stop)
XI_POSITION, XI_QUATERNION = X_POSITION.start, X_QUATERNION.start
XI_VELOCITY, XI_RATES, XI_NU = X_VELOCITY.start, X_RATES.start, X_NU.start

# The force terms of `generalized_forces`, each one row of the scratch array (diagnostics:
# Simulator.force_terms; tests).
# The last two (waves, wind) enter the sum only while the environment's sea flag is set, so a
# run without them adds exactly what it added before they existed.
TERMS = ("input_wrench", "disturbance", "coriolis_rigid_body", "coriolis_added_mass",
         "current_added_mass", "damping", "cross_flow_drag", "hull_lift_drag", "restoring",
         "actuators", "waves", "wind")

# Scratch rows (a (WORK_ROWS, 6) array) shared by the kernels, so the hot path neither allocates
# nor reshapes: one row per force term (TERMS order), then the sum, nu_r, nu, the current in
# the body frame (columns 0..2), and R(q) in rows W_ROT..W_ROT+2, columns 0..2. The row
# numbers are computed from this declaration (numba reads the module-level ints as constants).
WORK_LAYOUT = TableLayout([(term, 1) for term in TERMS]
                          + [("tau", 1), ("nu_r", 1), ("nu", 1), ("current", 1), ("rotation", 3)])
_W = WORK_LAYOUT.offset
N_TERMS = len(TERMS)
ROW_INPUT, ROW_DISTURBANCE = _W("input_wrench"), _W("disturbance")
ROW_CORIOLIS_RB, ROW_CORIOLIS_AM = _W("coriolis_rigid_body"), _W("coriolis_added_mass")
ROW_CURRENT_AM, ROW_DAMPING = _W("current_added_mass"), _W("damping")
ROW_CROSS_FLOW, ROW_LIFT_DRAG = _W("cross_flow_drag"), _W("hull_lift_drag")
ROW_RESTORING, ROW_ACTUATORS = _W("restoring"), _W("actuators")
ROW_WAVES, ROW_WIND = _W("waves"), _W("wind")
N_TERMS_CALM = ROW_WAVES       # the terms summed without waves and wind
W_TAU, W_NUR, W_NU, W_VC, W_ROT = _W("tau"), _W("nu_r"), _W("nu"), _W("current"), _W("rotation")
WORK_ROWS = WORK_LAYOUT.size
WORK_SHAPE = (WORK_ROWS, 6)

# Hot-path calling convention: kernels take whole arrays plus row indices or offsets
# (``coriolis_force(matrices, MAT_MRB, work, W_NU, ROW_CORIOLIS_RB)``: mass matrix
# matrices[MAT_MRB], nu in work[W_NU], result added into work[ROW_CORIOLIS_RB]) rather than
# sub-array views. numba reference-counts every view it creates, and a dozen views per
# evaluation cost more than the arithmetic (measured: URIS hull RK4 step 2.3 us with views as
# locals, 1.0 us without).


@jit(inline=True)
def generalized_forces(x, u, matrices, hull, env, thrusters, fins, modes, work, xdot):
    """Each term of the right-hand side M nu_dot = sum(terms), body FRD [N, N m].

    Fills the term rows of work (WORK_SHAPE; row ROW_* = TERMS order) with the terms, R(q) into
    work[W_ROT:W_ROT+3, :3], nu and nu_r into work[W_NU] and work[W_NUR], and writes the
    actuator-state derivative into xdot[N_RIGID:].
    """
    for i in range(N_TERMS):
        for j in range(6):
            work[i, j] = 0.0
    rotation_matrix_into(x, XI_QUATERNION, work, W_ROT)
    # current seen in the body frame v_c,b = R^T v_c; nu_r = nu - (v_c,b, 0)
    for i in range(3):
        work[W_VC, i] = (work[W_ROT, i] * env[EV_CURRENT] + work[W_ROT + 1, i]
                         * env[EV_CURRENT + 1] + work[W_ROT + 2, i] * env[EV_CURRENT + 2])
        work[W_NU, i] = x[XI_VELOCITY + i]
        work[W_NU, i + 3] = x[XI_RATES + i]
        work[W_NUR, i] = x[XI_VELOCITY + i] - work[W_VC, i]
        work[W_NUR, i + 3] = x[XI_RATES + i]
    for j in range(6):
        work[ROW_INPUT, j] = u[j]
    for i in range(3):  # NED force and moment rotated into the body
        work[ROW_DISTURBANCE, i] = (work[W_ROT, i] * env[EV_DISTURBANCE]
                                    + work[W_ROT + 1, i] * env[EV_DISTURBANCE + 1]
                                    + work[W_ROT + 2, i] * env[EV_DISTURBANCE + 2])
        work[ROW_DISTURBANCE, i + 3] = (work[W_ROT, i] * env[EV_DISTURBANCE + 3]
                                        + work[W_ROT + 1, i] * env[EV_DISTURBANCE + 4]
                                        + work[W_ROT + 2, i] * env[EV_DISTURBANCE + 5])
    relative = hull[HV_CRB_RELATIVE] != 0.0      # PVS REMUS: C_RB(nu_r) nu_r, M_RB nu_r_dot
    coriolis_force(matrices, MAT_MRB, work, W_NUR if relative else W_NU, ROW_CORIOLIS_RB)
    if hull[HV_MASKED] != 0.0:
        masked_coriolis_force(matrices, MAT_MA, MAT_MASK, work, W_NUR, ROW_CORIOLIS_AM)
    else:
        coriolis_force(matrices, MAT_MA, work, W_NUR, ROW_CORIOLIS_AM)
    if work[W_VC, 0] != 0.0 or work[W_VC, 1] != 0.0 or work[W_VC, 2] != 0.0:
        # -M_A (omega x v_c,b, 0): the current's rate of change seen from the rotating body
        p, q, r = x[XI_RATES], x[XI_RATES + 1], x[XI_RATES + 2]
        w0 = q * work[W_VC, 2] - r * work[W_VC, 1]
        w1 = r * work[W_VC, 0] - p * work[W_VC, 2]
        w2 = p * work[W_VC, 1] - q * work[W_VC, 0]
        for i in range(6):
            work[ROW_CURRENT_AM, i] = -(matrices[MAT_MA, i, 0] * w0
                                        + matrices[MAT_MA, i, 1] * w1
                                        + matrices[MAT_MA, i, 2] * w2)
            if relative:    # and -M_RB (omega x v_c,b, 0) with M_RB nu_r_dot
                work[ROW_CURRENT_AM, i] -= (matrices[MAT_MRB, i, 0] * w0
                                            + matrices[MAT_MRB, i, 1] * w1
                                            + matrices[MAT_MRB, i, 2] * w2)
    damping_force(matrices, MAT_DLIN, MAT_DQUAD, hull, HV_SCHEDULE, work, W_NUR, ROW_DAMPING)
    rho_drag = hull[HV_DRAG_RHO] if hull[HV_DRAG_RHO] > 0.0 else env[EV_RHO]
    if hull[HV_CF] != 0.0:
        cross_flow_drag(hull[HV_CF_LENGTH], hull[HV_CF_DRAFT], hull[HV_CF_CD],
                        int(hull[HV_CF_STRIPS]), hull[HV_CF_ENDS] != 0.0, rho_drag, work, W_NUR,
                        ROW_CROSS_FLOW)
    if hull[HV_LD] != 0.0:
        hull_lift_drag(hull[HV_LD_SPAN], hull[HV_LD_AREA], hull[HV_LD_CD0], hull[HV_LD_CLA],
                       hull[HV_LD_E], rho_drag, work, W_NUR, ROW_LIFT_DRAG)
    if hull[HV_SURFACE] != 0.0:
        roll = math.atan2(work[W_ROT + 2, 1], work[W_ROT + 2, 2])
        s = -work[W_ROT + 2, 0]
        pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
        restoring_surface(matrices, MAT_G, x[XI_POSITION + 2], roll, pitch,
                          hull[HV_RESTORE_LINEAR] != 0.0, work, ROW_RESTORING)
    else:
        restoring_submerged(hull[HV_WEIGHT], hull[HV_BUOYANCY], hull, HV_RG, HV_RB, work, W_ROT,
                            x[XI_POSITION + 2], hull[HV_HEIGHT], ROW_RESTORING)
    if hull[HV_PAYLOAD_M] != 0.0:
        payload_force(hull[HV_PAYLOAD_M] * env[EV_G], hull, HV_PAYLOAD_R, work, W_ROT,
                      ROW_RESTORING)
    if x.shape[0] > N_RIGID:
        actuator_rates(thrusters, fins, modes, x, N_RIGID, u, N_WRENCH, work, W_NUR, W_NU,
                       ROW_ACTUATORS, env[EV_RHO], xdot)
    if env[EV_SEA] != 0.0:
        sea_forces(matrices, hull, env, work)


@jit(inline=True)
def sea_forces(matrices, hull, env, work):
    """Adds the waves' and the wind's terms into work[ROW_WAVES] and work[ROW_WIND].

    Waves: the water's acceleration a (NED, env) seen in the body, a_b = R^T a, acts through the
    added mass, M_A (a_b, 0) (the part of M_A nu_r_dot the mass matrix does not carry), and
    through the Froude-Krylov force of the undisturbed pressure gradient, rho V a_b at the
    centre of buoyancy (its moment r_b x rho V a_b); a surface craft's vertical part of the
    latter is in its excitation (env wave_wrench, body FRD), which is added as given. Wind: env
    wind_wrench (body FRD) as given."""
    fk_vertical = hull[HV_FK_VERTICAL]
    m_d = hull[HV_DISPLACED_MASS]
    a0, a1, a2 = env[EV_FLUID_ACC], env[EV_FLUID_ACC + 1], env[EV_FLUID_ACC + 2]
    ab0 = work[W_ROT, 0] * a0 + work[W_ROT + 1, 0] * a1 + work[W_ROT + 2, 0] * a2
    ab1 = work[W_ROT, 1] * a0 + work[W_ROT + 1, 1] * a1 + work[W_ROT + 2, 1] * a2
    ab2 = work[W_ROT, 2] * a0 + work[W_ROT + 1, 2] * a1 + work[W_ROT + 2, 2] * a2
    v2 = a2 * fk_vertical      # the Froude-Krylov part: horizontal only on a surface craft
    f0 = m_d * (work[W_ROT, 0] * a0 + work[W_ROT + 1, 0] * a1 + work[W_ROT + 2, 0] * v2)
    f1 = m_d * (work[W_ROT, 1] * a0 + work[W_ROT + 1, 1] * a1 + work[W_ROT + 2, 1] * v2)
    f2 = m_d * (work[W_ROT, 2] * a0 + work[W_ROT + 1, 2] * a1 + work[W_ROT + 2, 2] * v2)
    for i in range(6):
        work[ROW_WAVES, i] = (matrices[MAT_MA, i, 0] * ab0 + matrices[MAT_MA, i, 1] * ab1
                              + matrices[MAT_MA, i, 2] * ab2 + env[EV_WAVE_WRENCH + i])
        work[ROW_WIND, i] = env[EV_WIND_WRENCH + i]
    add_point_force(work, ROW_WAVES, f0, f1, f2, hull[HV_RB], hull[HV_RB + 1], hull[HV_RB + 2])


@jit
def derivative(x, u, matrices, hull, env, thrusters, fins, modes, xdot, work):
    """x_dot = f(x, u): writes the state derivative into xdot (same length as x).

    work is a scratch array of WORK_SHAPE (no allocation in the hot path).
    """
    generalized_forces(x, u, matrices, hull, env, thrusters, fins, modes, work, xdot)
    n_terms = N_TERMS if env[EV_SEA] != 0.0 else N_TERMS_CALM
    for j in range(6):
        s = 0.0
        for i in range(n_terms):
            s += work[i, j]
        work[W_TAU, j] = s
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += matrices[MAT_MINV, i, j] * work[W_TAU, j]
        xdot[XI_NU + i] = s
    for i in range(3):
        xdot[XI_POSITION + i] = (work[W_ROT + i, 0] * x[XI_VELOCITY]
                                 + work[W_ROT + i, 1] * x[XI_VELOCITY + 1]
                                 + work[W_ROT + i, 2] * x[XI_VELOCITY + 2])
    quaternion_rate(x, XI_QUATERNION, XI_RATES, xdot, XI_QUATERNION)


@jit
def rk4_steps(x, u, matrices, hull, env, thrusters, fins, modes, h, nsteps):
    """Advance x in place by nsteps classical RK4 steps of h seconds; renormalise the quaternion
    after each step. Returns False (and stops) as soon as the state is not finite."""
    n = x.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    work = np.empty(WORK_SHAPE)
    for _ in range(nsteps):
        derivative(x, u, matrices, hull, env, thrusters, fins, modes, k1, work)
        for i in range(n):
            xt[i] = x[i] + 0.5 * h * k1[i]
        derivative(xt, u, matrices, hull, env, thrusters, fins, modes, k2, work)
        for i in range(n):
            xt[i] = x[i] + 0.5 * h * k2[i]
        derivative(xt, u, matrices, hull, env, thrusters, fins, modes, k3, work)
        for i in range(n):
            xt[i] = x[i] + h * k3[i]
        derivative(xt, u, matrices, hull, env, thrusters, fins, modes, k4, work)
        finite = True
        for i in range(n):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            if not math.isfinite(x[i]):
                finite = False
        if not finite:
            return False
        q0 = XI_QUATERNION
        qn = math.sqrt(x[q0] * x[q0] + x[q0 + 1] * x[q0 + 1] + x[q0 + 2] * x[q0 + 2]
                       + x[q0 + 3] * x[q0 + 3])
        for i in range(q0, q0 + 4):
            x[i] /= qn
    return True


# The frame vector of :func:`rk4_steps_frame` / :func:`state_frame` (what a lockstep link reads
# every frame, one array instead of a VehicleState): position NED [m], velocity NED [m/s] (the
# derivative's own R(q) v), quaternion w, x, y, z, ZYX Euler [rad], nu (6), nu_dot (6).
# F_* slices for Python, FI_* first offsets for the kernel (as X_* / XI_* above).
FRAME_LAYOUT = TableLayout((("position", 3), ("velocity_ned", 3), ("quaternion", 4),
                            ("euler", 3), ("nu", 6), ("nu_dot", 6)))
F_POSITION, F_VELOCITY_NED = FRAME_LAYOUT.slice("position"), FRAME_LAYOUT.slice("velocity_ned")
F_QUATERNION, F_EULER = FRAME_LAYOUT.slice("quaternion"), FRAME_LAYOUT.slice("euler")
F_NU, F_NU_DOT = FRAME_LAYOUT.slice("nu"), FRAME_LAYOUT.slice("nu_dot")
FI_POSITION, FI_VELOCITY_NED = F_POSITION.start, F_VELOCITY_NED.start
FI_QUATERNION, FI_EULER = F_QUATERNION.start, F_EULER.start
FI_NU, FI_NU_DOT = F_NU.start, F_NU_DOT.start
FRAME_SIZE = FRAME_LAYOUT.size


@jit
def state_frame(x, u, matrices, hull, env, thrusters, fins, modes, frame):
    """The frame vector (layout above) of state x under input u: nu_dot is ``derivative``'s
    own (as :attr:`Simulator.state` gives it), the Euler angles
    :func:`~marine_sim.core.kinematics.quaternion_to_euler`'s formulas."""
    xdot = np.empty(x.shape[0])
    work = np.empty(WORK_SHAPE)
    derivative(x, u, matrices, hull, env, thrusters, fins, modes, xdot, work)
    for i in range(3):
        frame[FI_POSITION + i] = x[XI_POSITION + i]
        frame[FI_VELOCITY_NED + i] = xdot[XI_POSITION + i]
    for i in range(4):
        frame[FI_QUATERNION + i] = x[XI_QUATERNION + i]
    q0 = XI_QUATERNION
    quaternion_to_euler_into(x[q0], x[q0 + 1], x[q0 + 2], x[q0 + 3], frame, FI_EULER)
    for i in range(6):
        frame[FI_NU + i] = x[XI_NU + i]
        frame[FI_NU_DOT + i] = xdot[XI_NU + i]


@jit
def rk4_steps_frame(x, u, matrices, hull, env, thrusters, fins, modes, h, nsteps, before, frame):
    """:func:`rk4_steps` (``before`` gets x first, for the caller's error report), then the
    frame vector of the new state into ``frame``: one call per lockstep frame.  Returns
    False (frame not written) when the state stopped being finite."""
    for i in range(x.shape[0]):
        before[i] = x[i]
    if not rk4_steps(x, u, matrices, hull, env, thrusters, fins, modes, h, nsteps):
        return False
    state_frame(x, u, matrices, hull, env, thrusters, fins, modes, frame)
    return True


@jit(parallel=True)
def rk4_steps_batch(xs, us, matrices, hull, env, thrusters, fins, modes, h, nsteps, ok):
    """Advance N vehicles (rows of xs, inputs rows of us) that share one parameter set; ok[i]
    is set False where vehicle i's state stopped being finite (that row then holds the first
    non-finite state and was not stepped further)."""
    for i in prange(xs.shape[0]):
        ok[i] = rk4_steps(xs[i], us[i], matrices, hull, env, thrusters, fins, modes, h, nsteps)
