"""Fossen's REMUS 100 as published in PythonVehicleSimulator (PVS, cybergalactic/
PythonVehicleSimulator @ c717e07, vehicles/remus100.py and lib/gnc.py; docs/sources.md),
written out independently of marine_sim as the continuous-time
equations of PVS's `dynamics` (no current):

    M nu_dot = tau_fins + tau_prop + tau_liftdrag + tau_crossflow - (C_RB(nu) + C_A(nu)) nu
               - D(U) nu - g(eta),      eta_dot = J(eta) nu  (zyx Euler angles)

with PVS's choices: C_A without the Munk/pitch entries, D = diag(M_ii / T_i, 2 zeta w M_ii)
with D11, D22 faded by exp(-3 U), cross-flow drag summed over 21 strips of L/20 and rho = 1026
in it and in the hull lift/drag, fin forces in body axes at the origin's speed in the fin's
plane (U_rh, U_rv) from the deflection alone, propeller advance speed 0.944 U over ground,
K_prop / 10 in roll. Integrated here with classical RK4 (the equations, not PVS's Euler
stepping). Used by test/core/test_core_pvs_compat.py.
"""
from __future__ import annotations

import math

import numpy as np

RHO, G = 1026.0, 9.81
L, DIAM = 1.6, 0.19
A, B = L / 2, DIAM / 2
R_BG = np.array([0.0, 0.0, 0.02])
T_DELTA, T_N = 0.1, 1.0
D_PROP, T_PROP, JA_MAX = 0.14, 0.1, 0.6632
KT_0, KQ_0, KT_MAX, KQ_MAX = 0.4566, 0.0700, 0.1798, 0.0312
A_FIN, CL_R, CL_S = 2 * 0.00665, 0.5, 0.7
HOERNER_CD = 1.19773        # Hoerner's curve at B/2T = 0.5 (gnc.Hoerner)


def skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def coriolis(m, nu):
    """Fossen's m2c: C(nu) from the 6x6 mass matrix."""
    m = 0.5 * (m + m.T)
    d1 = m[:3, :3] @ nu[:3] + m[:3, 3:] @ nu[3:]
    d2 = m[3:, :3] @ nu[:3] + m[3:, 3:] @ nu[3:]
    c = np.zeros((6, 6))
    c[:3, 3:] = -skew(d1)
    c[3:, :3] = -skew(d1)
    c[3:, 3:] = -skew(d2)
    return c


def _matrices():
    m = 4 / 3 * math.pi * RHO * A * B ** 2
    ix, iy = 2 / 5 * m * B ** 2, 1 / 5 * m * (A ** 2 + B ** 2)
    h = np.eye(6)
    h[:3, 3:] = skew(R_BG).T
    mrb = h.T @ np.diag([m, m, m, ix, iy, iy]) @ h
    e = math.sqrt(1 - (B / A) ** 2)
    a0 = 2 * (1 - e ** 2) / e ** 3 * (0.5 * math.log((1 + e) / (1 - e)) - e)
    b0 = 1 / e ** 2 - (1 - e ** 2) / (2 * e ** 3) * math.log((1 + e) / (1 - e))
    k1, k2 = a0 / (2 - a0), b0 / (2 - b0)
    kp = e ** 4 * (b0 - a0) / ((2 - e ** 2) * (2 * e ** 2 - (2 - e ** 2) * (b0 - a0)))
    ma = np.diag([m * k1, m * k2, m * k2, 0.3 * ix, kp * iy, kp * iy])
    mm = mrb + ma
    w = m * G
    w_roll = math.sqrt(w * R_BG[2] / mm[3, 3])
    w_pitch = math.sqrt(w * R_BG[2] / mm[4, 4])
    d = np.array([mm[0, 0] / 20, mm[1, 1] / 20, mm[2, 2] / 20, mm[3, 3] * 2 * 0.3 * w_roll,
                  mm[4, 4] * 2 * 0.8 * w_pitch, mm[5, 5] / 1.0])
    s = 0.7 * L * DIAM
    return mrb, ma, np.linalg.inv(mm), d, w, s, 0.42 * math.pi * B ** 2 / s


MRB, MA, MINV, D_LIN, W, S_HULL, CD_0 = _matrices()
ZEROED = ((4, 0), (0, 4), (4, 2), (2, 4), (5, 0), (0, 5), (5, 1), (1, 5))


def restoring(phi, theta):
    """gnc.gvect with W = B and r_bb = 0."""
    zw = R_BG[2] * W
    return np.array([0.0, 0.0, 0.0, zw * math.cos(theta) * math.sin(phi),
                     zw * math.sin(theta), 0.0])


def lift_drag(nu):
    u, v, w = nu[:3]
    ur2 = u * u + v * v + w * w
    alpha = math.atan2(w, u)
    ar = DIAM ** 2 / S_HULL
    cl_a = math.pi * ar / (1 + math.sqrt(1 + (ar / 2) ** 2))
    cl = cl_a * alpha
    cd = CD_0 + cl ** 2 / (math.pi * 0.7 * ar)
    fd, fl = 0.5 * RHO * ur2 * S_HULL * cd, 0.5 * RHO * ur2 * S_HULL * cl
    return np.array([math.cos(alpha) * -fd - math.sin(alpha) * -fl, 0.0,
                     math.sin(alpha) * -fd + math.cos(alpha) * -fl, 0.0, 0.0, 0.0])


def cross_flow_drag(nu, length, rho, height, cd):
    """PVS gnc.crossFlowDrag: sway force and yaw moment of 21 strips of length/20 from -L/2 to
    +L/2, each 0.5 rho height cd |v + x r| (v + x r) wide dx."""
    dx = length / 20
    y = n = 0.0
    for i in range(21):
        x = -length / 2 + i * dx
        ucf = abs(nu[1] + x * nu[5]) * (nu[1] + x * nu[5])
        y -= 0.5 * rho * height * cd * ucf * dx
        n -= 0.5 * rho * height * cd * x * ucf * dx
    return np.array([0.0, y, 0.0, 0.0, 0.0, n])


def cross_flow(nu):
    return cross_flow_drag(nu, L, RHO, DIAM, HOERNER_CD)


def rzyx(phi, theta, psi):
    """PVS gnc.Rzyx: body -> NED rotation of zyx Euler angles."""
    cphi, sphi, cth, sth, cpsi, spsi = (math.cos(phi), math.sin(phi), math.cos(theta),
                                        math.sin(theta), math.cos(psi), math.sin(psi))
    return np.array([[cpsi * cth, -spsi * cphi + cpsi * sth * sphi,
                      spsi * sphi + cpsi * cphi * sth],
                     [spsi * cth, cpsi * cphi + sphi * sth * spsi,
                      -cpsi * sphi + sth * spsi * cphi],
                     [-sth, cth * sphi, cth * cphi]])


def euler_rate(phi, theta, psi, nu):
    """eta_dot = J(eta) nu (zyx)."""
    cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    t = np.array([[1, sphi * sth / cth, cphi * sth / cth], [0, cphi, -sphi],
                  [0, sphi / cth, cphi / cth]])
    return np.concatenate([rzyx(phi, theta, psi) @ nu[:3], t @ nu[3:]])


def derivative(x, cmd):
    """x = [eta (6), nu (6), delta_r, delta_s, n (rpm)]; cmd = (delta_r_c, delta_s_c, n_c)."""
    eta, nu = x[:6], x[6:12]
    dr, ds, n = x[12], x[13], x[14]
    u_speed = math.sqrt(nu[0] ** 2 + nu[1] ** 2 + nu[2] ** 2)
    n_rps, va = n / 60, 0.944 * u_speed
    if n_rps > 0:
        x_prop = RHO * D_PROP ** 4 * (KT_0 * abs(n_rps) * n_rps + (KT_MAX - KT_0) / JA_MAX
                                      * (va / D_PROP) * abs(n_rps))
        k_prop = RHO * D_PROP ** 5 * (KQ_0 * abs(n_rps) * n_rps + (KQ_MAX - KQ_0) / JA_MAX
                                      * (va / D_PROP) * abs(n_rps))
    else:
        x_prop = RHO * D_PROP ** 4 * KT_0 * abs(n_rps) * n_rps
        k_prop = RHO * D_PROP ** 5 * KQ_0 * abs(n_rps) * n_rps
    ca = coriolis(MA, nu)
    for i, j in ZEROED:
        ca[i, j] = 0.0
    c = coriolis(MRB, nu) + ca
    d = D_LIN.copy()
    d[:2] *= math.exp(-3 * u_speed)
    u_rh2 = nu[0] ** 2 + nu[1] ** 2
    u_rv2 = nu[0] ** 2 + nu[2] ** 2
    x_r = -0.5 * RHO * u_rh2 * A_FIN * CL_R * dr ** 2
    x_s = -0.5 * RHO * u_rv2 * A_FIN * CL_S * ds ** 2
    y_r = -0.5 * RHO * u_rh2 * A_FIN * CL_R * dr
    z_s = -0.5 * RHO * u_rv2 * A_FIN * CL_S * ds
    tau = np.array([(1 - T_PROP) * x_prop + x_r + x_s, y_r, z_s, k_prop / 10,
                    A * z_s, -A * y_r])       # -x_s Z_s and x_r Y_r with x_r = x_s = -a
    rhs = tau + lift_drag(nu) + cross_flow(nu) - c @ nu - d * nu - restoring(eta[3], eta[4])
    xdot = np.empty(15)
    xdot[:6] = euler_rate(eta[3], eta[4], eta[5], nu)
    xdot[6:12] = MINV @ rhs
    xdot[12] = (cmd[0] - dr) / T_DELTA
    xdot[13] = (cmd[1] - ds) / T_DELTA
    xdot[14] = (cmd[2] - n) / T_N
    return xdot


def step_input(t):
    """PVS stepInput: rudder 5 deg until 100 s, stern plane -5 deg until 50 s, 1525 rpm."""
    return (math.radians(5.0) if t < 100.0 else 0.0,
            math.radians(-5.0) if t < 50.0 else 0.0, 1525.0)


def rk4_track(derivative, step_input, x, duration, h, every):
    """(t, eta (k, 6), nu (k, 6)) every ``every`` classical RK4 steps of ``h`` [s] from state
    ``x`` (eta, nu, actuator states), the input ``step_input(t)`` held over each step."""
    out_t, out_eta, out_nu = [], [], []
    steps = int(round(duration / h))
    for k in range(steps + 1):
        t = k * h
        if k % every == 0:
            out_t.append(t)
            out_eta.append(x[:6].copy())
            out_nu.append(x[6:12].copy())
        if k == steps:
            break
        cmd = step_input(t)
        k1 = derivative(x, cmd)
        k2 = derivative(x + 0.5 * h * k1, cmd)
        k3 = derivative(x + 0.5 * h * k2, cmd)
        k4 = derivative(x + h * k3, cmd)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(out_t), np.array(out_eta), np.array(out_nu)


def simulate(duration=200.0, h=0.02, start_depth=0.0, every=50):
    """(t, eta (k, 6), nu (k, 6)) every ``every`` steps of RK4 from rest at the origin."""
    x = np.zeros(15)
    x[2] = start_depth
    return rk4_track(derivative, step_input, x, duration, h, every)
