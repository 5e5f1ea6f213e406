"""Fossen's Otter USV as published in PythonVehicleSimulator (PVS @ c717e07, vehicles/otter.py
and lib/gnc.py; docs/sources.md), written out independently of marine_sim as the
continuous-time equations of PVS's `dynamics` (no current):

    M nu_dot = tau_thrust - D nu - 10 |N_r| |r| r e_6 + tau_crossflow - (C_RB(omega) + C_A(nu)) nu
               - G eta + g_payload,      eta_dot = J(eta) nu  (zyx Euler angles)

with PVS's mass properties (the 25 kg payload in the CG and in its inertia formula), G eta
linear in z, roll and pitch about the centre of flotation, the payload's weight as an extra
force (quirk 14), cross-flow drag over 21 strips of L/20 of one pontoon at rho = 1026,
thrust k n|n| (n in rad/s) with no heel or trim moment. Integrated with classical RK4.
Used by test/core/test_core_pvs_compat.py.
"""
from __future__ import annotations

import math

import numpy as np

from support.pvs_reference import coriolis, cross_flow_drag, euler_rate, rk4_track, rzyx, skew

RHO, G, RHO_GNC = 1025.0, 9.81, 1026.0
L, BEAM, M_HULL, M_P = 2.0, 1.08, 55.0, 25.0
R_P = np.array([0.05, 0.0, -0.35])
B_PONT, Y_PONT, CW_PONT, CB_PONT, LCF = 0.25, 0.395, 0.75, 0.4, -0.2
K_POS, K_NEG, T_N = 0.02216 / 2, 0.01289 / 2, 0.1
HOERNER_B2T = [0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464, 0.8336,
               0.9880, 1.3081, 1.6392, 1.8600, 2.3129, 2.6000, 3.0088, 3.4508, 3.7379, 4.0031]
HOERNER_CD = [1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986, 0.8796,
              0.8284, 0.7599, 0.6914, 0.6571, 0.6307, 0.5962, 0.5868, 0.5859, 0.5599, 0.5593]


def hmtrx(r):
    h = np.eye(6)
    h[:3, 3:] = skew(r).T
    return h


def _model():
    m_tot = M_HULL + M_P
    rg = (M_HULL * np.array([0.2, 0.0, -0.2]) + M_P * R_P) / m_tot
    ig = (M_HULL * np.diag([(0.4 * BEAM) ** 2, (0.25 * L) ** 2, (0.25 * L) ** 2])
          - M_HULL * skew(rg) @ skew(rg) - M_P * skew(R_P) @ skew(R_P))
    mrb_cg = np.zeros((6, 6))
    mrb_cg[:3, :3] = m_tot * np.eye(3)
    mrb_cg[3:, 3:] = ig
    h_rg = hmtrx(rg)
    mrb = h_rg.T @ mrb_cg @ h_rg
    ma = np.diag([0.1 * M_HULL, 1.5 * M_HULL, M_HULL, 0.2 * ig[0, 0], 0.8 * ig[1, 1],
                  1.7 * ig[2, 2]])
    mm = mrb + ma
    nabla = m_tot / RHO
    draft = nabla / (2 * CB_PONT * B_PONT * L)
    aw = CW_PONT * L * B_PONT
    i_t = (2 / 12 * L * B_PONT ** 3 * (6 * CW_PONT ** 3 / ((1 + CW_PONT) * (1 + 2 * CW_PONT)))
           + 2 * aw * Y_PONT ** 2)
    i_l = 0.8 * 2 / 12 * B_PONT * L ** 3
    kb = (5 * draft / 2 - 0.5 * nabla / (L * B_PONT)) / 3
    kg = draft - rg[2]
    gm_t, gm_l = kb + i_t / nabla - kg, kb + i_l / nabla - kg
    g33, g44, g55 = RHO * G * 2 * aw, RHO * G * nabla * gm_t, RHO * G * nabla * gm_l
    h = hmtrx(np.array([LCF, 0.0, 0.0]))
    gmat = h.T @ np.diag([0, 0, g33, g44, g55, 0]) @ h
    w3, w4, w5 = (math.sqrt(g33 / mm[2, 2]), math.sqrt(g44 / mm[3, 3]),
                  math.sqrt(g55 / mm[4, 4]))
    d = np.array([24.4 * G / (6 * 0.5144), mm[1, 1], 2 * 0.3 * w3 * mm[2, 2],
                  2 * 0.2 * w4 * mm[3, 3], 2 * 0.4 * w5 * mm[4, 4], mm[5, 5]])
    return dict(m_tot=m_tot, rg=rg, ig=ig, h_rg=h_rg, mrb=mrb, ma=ma, minv=np.linalg.inv(mm),
                draft=draft, aw=aw, gm_t=gm_t, gm_l=gm_l, G=gmat, d=d,
                cd=float(np.interp(B_PONT / (2 * draft), HOERNER_B2T, HOERNER_CD)))


P = _model()
N_MAX = math.sqrt(0.5 * 24.4 * G / K_POS)
N_MIN = -math.sqrt(0.5 * 13.6 * G / K_NEG)


def cross_flow(nu):
    return cross_flow_drag(nu, L, RHO_GNC, P["draft"], P["cd"])


def derivative(x, n_c):
    """x = [eta (6), nu (6), n1, n2 (rad/s)]; n_c the commanded shaft speeds [rad/s]."""
    eta, nu, n = x[:6], x[6:12], x[12:14]
    crb_cg = np.zeros((6, 6))
    crb_cg[:3, :3] = P["m_tot"] * skew(nu[3:])
    crb_cg[3:, 3:] = -skew(P["ig"] @ nu[3:])
    c = P["h_rg"].T @ crb_cg @ P["h_rg"] + coriolis(P["ma"], nu)
    f_p = rzyx(*eta[3:]).T @ np.array([0.0, 0.0, M_P * G])
    g_0 = np.concatenate([f_p, skew(R_P) @ f_p])
    ns = np.clip(n, N_MIN, N_MAX)
    thrust = np.where(ns > 0, K_POS, K_NEG) * ns * np.abs(ns)
    tau = np.array([thrust.sum(), 0, 0, 0, 0, Y_PONT * thrust[0] - Y_PONT * thrust[1]])
    damp = -P["d"] * nu
    damp[5] -= 10 * P["d"][5] * abs(nu[5]) * nu[5]
    rhs = tau + damp + cross_flow(nu) - c @ nu - P["G"] @ eta + g_0
    xdot = np.empty(14)
    xdot[:6] = euler_rate(eta[3], eta[4], eta[5], nu)
    xdot[6:12] = P["minv"] @ rhs
    xdot[12:14] = (n_c - n) / T_N
    return xdot


def step_input(t):
    """Shaft speeds [rad/s]: a turn, a turn the other way, then port astern."""
    if t < 100.0:
        return np.array([90.0, 70.0])
    if t < 150.0:
        return np.array([60.0, 90.0])
    return np.array([-30.0, 50.0])


def simulate(duration=200.0, h=0.02, every=50):
    """(t, eta (k, 6), nu (k, 6)) every ``every`` RK4 steps from rest at z = 0, level."""
    return rk4_track(derivative, step_input, np.zeros(14), duration, h, every)
