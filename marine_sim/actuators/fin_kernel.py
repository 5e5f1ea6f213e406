"""Fin kernels (numba nopython subset): lift, drag and servo of each control fin.

Called inside every RK4 stage by :func:`marine_sim.actuators.kernel.actuator_rates` and, for
the fins' force derivatives, by the allocator (:mod:`marine_sim.actuators.allocation`).

Fin model, per fin j (Indiveri 2004 pp. 28-29, 35): the water velocity relative to the fin,
-(v_r + omega x r_j), is projected onto the plane normal to the fin's rotation axis a_j; U is its
magnitude. With the chord c(delta) = cos(delta) c0 + sin(delta) (a x c0) and the normal
n(delta) = a x c(delta), the effective angle of attack is alpha = atan2(w.n, w.c) folded into
(-pi/2, pi/2] (flow from behind acts on the reversed section). Lift and drag
    L = 1/2 rho U^2 S C_L(alpha) along a x e_D,  D = 1/2 rho U^2 S C_D(alpha) along e_D = w / U,
C_L = C_L_alpha alpha up to the stall angle, then C_L_alpha alpha_s sin(2 alpha)/sin(2 alpha_s)
(continuous, zero at 90 deg); C_D = C_D0 + k C_L^2. PVS compatibility: ``lift_angle:
deflection`` takes alpha = the deflection (the flow along the zero-deflection chord) and
``flow_at: origin`` the flow of the body origin (no omega x r). Servo: d(delta)/dt =
sat_rate((sat_max(delta_cmd) - delta) / T_servo).

Table layout: the columns F_* of fin_table are computed from the declared fields of
:mod:`marine_sim.actuators.layout` (they live here, with the only kernels that read them;
:mod:`marine_sim.actuators.kernel` imports them so it still lists every column).
"""
from __future__ import annotations

import math

from marine_sim.actuators.layout import FIN_LAYOUT, LIFT_DEFLECTION, LIFT_EFFECTIVE  # noqa: F401
from marine_sim.actuators.point_force import add_point_force
from marine_sim.jit import jit

# Column offsets, computed from the declared layout (numba reads them as constants).
_F = FIN_LAYOUT.offset
F_POS, F_AXIS, F_CHORD, F_NORMAL = _F("position"), _F("axis"), _F("chord"), _F("normal")
F_AREA, F_CLA, F_STALL, F_CD0 = _F("area"), _F("cl_alpha"), _F("stall"), _F("cd0")
F_KIND, F_DMAX, F_RATE = _F("induced_drag"), _F("max_deflection"), _F("max_rate")
F_TSERVO, F_LIFT_ANGLE = _F("servo_time_constant"), _F("lift_angle")
F_FLOW_ORIGIN = _F("flow_at_origin")
NF = FIN_LAYOUT.size


@jit
def lift_coefficient(cla, stall, alpha):
    """C_L(alpha), alpha in (-pi/2, pi/2]: linear to the stall angle, then decaying to 0 at
    90 deg (C_L_alpha alpha_s sin(2 alpha) / sin(2 alpha_s))."""
    if abs(alpha) <= stall:
        return cla * alpha
    return cla * stall * math.sin(2.0 * alpha) / math.sin(2.0 * stall)


@jit
def fin_force(ftab, j, delta, nu_r, rho, out, row):
    """Adds fin j's lift + drag wrench (FRD, N and N m) at deflection delta [rad] into
    out[row, :6]; nu_r (6,) the body velocity relative to the water, rho [kg/m^3]."""
    rx = ftab[j, F_POS]
    ry = ftab[j, F_POS + 1]
    rz = ftab[j, F_POS + 2]
    # water velocity relative to the fin; `flow_at: origin` (PVS): that of the body origin,
    # without the body rotation's omega x r at the fin
    spin = 0.0 if ftab[j, F_FLOW_ORIGIN] != 0.0 else 1.0
    wx = -(nu_r[0] + spin * (nu_r[4] * rz - nu_r[5] * ry))
    wy = -(nu_r[1] + spin * (nu_r[5] * rx - nu_r[3] * rz))
    wz = -(nu_r[2] + spin * (nu_r[3] * ry - nu_r[4] * rx))
    ax = ftab[j, F_AXIS]
    ay = ftab[j, F_AXIS + 1]
    az = ftab[j, F_AXIS + 2]
    wa = wx * ax + wy * ay + wz * az
    wx -= wa * ax
    wy -= wa * ay
    wz -= wa * az
    u2 = wx * wx + wy * wy + wz * wz
    if u2 <= 1e-18:
        return
    if int(ftab[j, F_LIFT_ANGLE]) == LIFT_DEFLECTION:
        # PVS: the section sees the flow along its zero-deflection chord (the angle of attack
        # is the deflection alone), at the local flow speed
        un = math.sqrt(u2)
        wx = un * ftab[j, F_CHORD]
        wy = un * ftab[j, F_CHORD + 1]
        wz = un * ftab[j, F_CHORD + 2]
    cd_ = math.cos(delta)
    sd_ = math.sin(delta)
    cx = cd_ * ftab[j, F_CHORD] + sd_ * ftab[j, F_NORMAL]
    cy = cd_ * ftab[j, F_CHORD + 1] + sd_ * ftab[j, F_NORMAL + 1]
    cz = cd_ * ftab[j, F_CHORD + 2] + sd_ * ftab[j, F_NORMAL + 2]
    nx = ay * cz - az * cy
    ny = az * cx - ax * cz
    nz = ax * cy - ay * cx
    alpha = math.atan2(wx * nx + wy * ny + wz * nz, wx * cx + wy * cy + wz * cz)
    if alpha > 0.5 * math.pi:
        alpha -= math.pi
    elif alpha <= -0.5 * math.pi:
        alpha += math.pi
    cl = lift_coefficient(ftab[j, F_CLA], ftab[j, F_STALL], alpha)
    cdr = ftab[j, F_CD0] + ftab[j, F_KIND] * cl * cl
    u = math.sqrt(u2)
    ex = wx / u
    ey = wy / u
    ez = wz / u
    lx = ay * ez - az * ey
    ly = az * ex - ax * ez
    lz = ax * ey - ay * ex
    q = 0.5 * rho * u2 * ftab[j, F_AREA]
    fx = q * (cl * lx + cdr * ex)
    fy = q * (cl * ly + cdr * ey)
    fz = q * (cl * lz + cdr * ez)
    add_point_force(out, row, fx, fy, fz, rx, ry, rz)


@jit
def fin_rate(ftab, j, delta, cmd):
    """Servo: d(delta)/dt [rad/s] toward the deflection command (limited) at the max rate."""
    dmax = ftab[j, F_DMAX]
    target = min(max(cmd, -dmax), dmax)
    rate = (target - delta) / ftab[j, F_TSERVO]
    rmax = ftab[j, F_RATE]
    return min(max(rate, -rmax), rmax)
