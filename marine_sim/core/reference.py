"""Fossen's 6-DOF equations and the optional terms, in plain numpy: a readable reference.

M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau, eta_dot = J(eta) nu (T. I. Fossen, "Handbook
of Marine Craft Hydrodynamics and Motion Control", 2nd ed., Wiley 2021: the kinematics of
ch. 2, the maneuvering model of ch. 6), with Euler
angles (x, y, z, roll, pitch, yaw) in NED and nu = (u, v, w, p, q, r) in FRD, SI units. Every
matrix is built on every call and the acceleration is ``np.linalg.solve(M, ...)``: slow on
purpose, so that each term reads like its equation.

:func:`reference_derivative` is the compiled core's hull model (:mod:`marine_sim.core.dynamics`,
checked against this to 1e-9 in the tests) for a submerged hull without the optional terms,
deep below the surface; ``marine-sim bench`` times the core against it. The optional terms and
the actuators have references of their own, written from the typed parts rather than the
kernels' flat tables and checked against the kernels in the tests: thrusters
(:func:`reference_thruster`: propeller, ESC, motor), fins (:func:`reference_fin`), strip-theory
cross-flow drag (:func:`reference_cross_flow`) and a surface craft's hydrostatic restoring
(:func:`reference_surface_restoring`).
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


# ----------------------------------------------------------------------------- actuators
# The kernels' actuator and hull-term models written once more from the typed parts (not the
# kernels' flat tables), with numpy vectors: what the compiled kernels are checked against.

def reference_propeller(propeller, n, va, rho):
    """(thrust T [N], shaft torque Q [N m]) at speed n [rev/s] and advance speed va [m/s]:
    K_T and K_Q linear in the advance ratio, T = rho D^4 K_T(J0) n|n| multiplied out as
    rho (thrust n|n| + thrust_advance |n| va), one coefficient pair per sign of n."""
    b = 0 if n >= 0.0 else 1
    thrust = rho * (propeller.thrust[b] * n * abs(n) + propeller.thrust_advance[b] * abs(n) * va)
    torque = rho * (propeller.torque[b] * n * abs(n) + propeller.torque_advance[b] * abs(n) * va)
    return thrust, torque


def reference_advance_speed(thruster, nu_r, nu_ground=None):
    """Va [m/s] = (1 - w) (v_r + omega x r) . d through the water; (1 - w) |v| over ground for
    a thruster with ``advance_speed: over_ground`` (nu_ground, default nu_r)."""
    nu_r = np.asarray(nu_r, dtype=float)
    one_minus_w = 1.0 - thruster.propeller.wake_fraction
    if thruster.advance_over_ground:
        nu_g = nu_r if nu_ground is None else np.asarray(nu_ground, dtype=float)
        return one_minus_w * float(np.linalg.norm(nu_g[:3]))
    v = nu_r[:3] + np.cross(nu_r[3:], thruster.position)
    return one_minus_w * float(v @ thruster.direction)


def reference_esc(esc, pwm):
    """ESC output u in [-1, 1] of a pulse [us]: none (<= 0) stops; clamped to [pwm_min,
    pwm_max]; 0 within neutral +- deadband, else linear to +-1 at the ends."""
    if pwm <= 0.0:
        return 0.0
    p = float(np.clip(pwm, esc.pwm_min, esc.pwm_max))
    if p > esc.neutral + esc.deadband:
        return (p - esc.neutral - esc.deadband) / (esc.pwm_max - esc.neutral - esc.deadband)
    if p < esc.neutral - esc.deadband:
        return (p - esc.neutral + esc.deadband) / (esc.neutral - esc.pwm_min - esc.deadband)
    return 0.0


def _speed_for_propeller_thrust(propeller, thrust, va, rho):
    """The n [rev/s] of sign(thrust) with T(n, va) = thrust: the positive root m = |n| of
    rho (+-a m^2 + b m va) = thrust (np.roots), 0 for no thrust or no such root."""
    if thrust == 0.0:
        return 0.0
    sign = 1.0 if thrust > 0.0 else -1.0
    b = 0 if thrust > 0.0 else 1
    a, bv = propeller.thrust[b], propeller.thrust_advance[b] * va
    roots = np.roots([sign * a, bv, -thrust / rho]) if a != 0.0 else np.roots([bv, -thrust / rho])
    real = [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and r.real > 0.0]
    return sign * min(real) if real else 0.0


def reference_thruster(thruster, n, mode, command, nu_r, rho, nu_ground=None):
    """One thruster at propeller speed n [rev/s] under ``command`` in ``mode`` (a name of
    :mod:`marine_sim.actuators.modes`), body velocity through the water nu_r (6,) [m/s,
    rad/s]: (body wrench (6,) FRD [N, N m], dn/dt [rev/s^2]).

    Force on the hull (1 - t) eta T along d (eta per sign of T), its moment r x F and the
    propeller reaction -reaction Q d. thrust: the command clamped to what the speed limits
    give, acting at once; the speed follows the one that makes it (time constant T_n).
    Otherwise the command gives a motor voltage (voltage; pwm and normalized through the ESC
    with a voltage output) or a target speed (rpm; the ESC's speed output): the voltage is
    clamped to +-V_max and the dead zone taken off; a dc motor then accelerates as
    J 2pi dn/dt = K i - b 2pi n - Q with i = sat((V - K 2pi n) / R), held at the speed limits;
    lag and static motors target kv V (static: the force is that of the target at once)."""
    p, m, lim, esc = thruster.propeller, thruster.motor, thruster.limits, thruster.esc
    va = reference_advance_speed(thruster, nu_r, nu_ground)
    eta = (1.0 - p.thrust_deduction) * np.asarray(thruster.efficiency, dtype=float)

    def hull_force(thrust):
        return (eta[0] if thrust >= 0.0 else eta[1]) * thrust

    inv_tc = 1.0 / m.time_constant if m.time_constant > 0 else math.inf
    if mode == "thrust":
        lo = min(hull_force(reference_propeller(p, -lim.speed[1], va, rho)[0]), 0.0)
        hi = max(hull_force(reference_propeller(p, lim.speed[0], va, rho)[0]), 0.0)
        force = float(np.clip(command, lo, hi))
        propeller_thrust = force / (eta[0] if force >= 0.0 else eta[1])
        target = _speed_for_propeller_thrust(p, propeller_thrust, va, rho)
        torque = reference_propeller(p, target, va, rho)[1]
        n_dot = (target - n) * inv_tc
    else:
        voltage, target = None, None
        if mode == "rpm":
            target = command / 60.0
        elif mode == "voltage":
            voltage = command
        else:
            u = reference_esc(esc, command) if mode == "pwm" else float(np.clip(command, -1, 1))
            if esc.output == "speed":
                target = u * (lim.speed[0] if u >= 0.0 else lim.speed[1])
            else:
                voltage = u * esc.supply_voltage
        if voltage is not None:
            voltage = float(np.clip(voltage, -lim.voltage, lim.voltage))
            voltage = math.copysign(max(abs(voltage) - lim.dead_zone, 0.0), voltage)
        if voltage is not None and m.model == "dc":
            omega = 2.0 * math.pi * n
            current = float(np.clip((voltage - m.motor_constant * omega) / m.resistance,
                                    -lim.current, lim.current))
            thrust, torque = reference_propeller(p, n, va, rho)
            n_dot = ((m.motor_constant * current - m.friction * omega - torque)
                     / (2.0 * math.pi * m.inertia))
            if n >= lim.speed[0]:
                n_dot = min(n_dot, (lim.speed[0] - n) * inv_tc)
            elif n <= -lim.speed[1]:
                n_dot = max(n_dot, (-lim.speed[1] - n) * inv_tc)
            force = hull_force(thrust)
        else:
            if voltage is not None:
                target = m.speed_per_volt[0 if voltage >= 0.0 else 1] * voltage
            target = float(np.clip(target, -lim.speed[1], lim.speed[0]))
            acting = target if m.model == "static" else n
            thrust, torque = reference_propeller(p, acting, va, rho)
            force = hull_force(thrust)
            n_dot = (target - n) * inv_tc
    d = np.asarray(thruster.direction, dtype=float)
    f = force * d
    moment = np.cross(thruster.position, f) - thruster.reaction * torque * d
    return np.concatenate([f, moment]), n_dot


def reference_fin(fin, delta, command, nu_r, rho):
    """One fin at deflection delta [rad] under a deflection command [rad], body velocity
    through the water nu_r (6,): (body wrench (6,) FRD [N, N m], d(delta)/dt [rad/s]).

    The water's velocity past the fin -(v_r + omega x r) (the body origin's for ``flow_at:
    origin``), less its component along the rotation axis a, has speed U and direction e_D;
    the chord turned by delta about a is c = cos(delta) c0 + sin(delta) a x c0, the section
    normal a x c. The angle of attack (of the flow onto the section, or for ``lift_angle:
    deflection`` of a flow along c0) in (-pi/2, pi/2] gives C_L (linear to the stall angle,
    then C_L_alpha alpha_s sin 2alpha / sin 2alpha_s) and C_D = C_D0 + k C_L^2; the force
    1/2 rho U^2 S (C_L a x e_D + C_D e_D) acts at the fin. The servo turns toward the command
    (within +-max deflection) with its time constant, at most at its rate."""
    nu_r = np.asarray(nu_r, dtype=float)
    r, a, c0 = (np.asarray(v, dtype=float) for v in (fin.position, fin.axis, fin.chord))
    v_fin = nu_r[:3] + (0.0 if fin.flow_at_origin else np.cross(nu_r[3:], r))
    w = -v_fin
    w = w - (w @ a) * a
    rate = float(np.clip((np.clip(command, -fin.max_deflection, fin.max_deflection) - delta)
                         / fin.time_constant, -fin.max_rate, fin.max_rate))
    speed2 = float(w @ w)
    if speed2 <= 1e-18:
        return np.zeros(6), rate
    speed = math.sqrt(speed2)
    if fin.lift_angle == "deflection":
        w = speed * c0
    chord = math.cos(delta) * c0 + math.sin(delta) * np.cross(a, c0)
    alpha = math.atan2(w @ np.cross(a, chord), w @ chord)
    if alpha > 0.5 * math.pi:
        alpha -= math.pi
    elif alpha <= -0.5 * math.pi:
        alpha += math.pi
    if abs(alpha) <= fin.stall_angle:
        cl = fin.cl_alpha * alpha
    else:
        cl = (fin.cl_alpha * fin.stall_angle * math.sin(2.0 * alpha)
              / math.sin(2.0 * fin.stall_angle))
    cd = fin.cd0 + fin.induced_drag * cl * cl
    e_drag = w / speed
    force = 0.5 * rho * speed2 * fin.area * (cl * np.cross(a, e_drag) + cd * e_drag)
    return np.concatenate([force, np.cross(r, force)]), rate


# ----------------------------------------------------------------------------- hull terms
def reference_cross_flow(cross_flow, nu_r, rho, end_strips=False):
    """Strip-theory cross-flow drag (6,) [N, N m]: each strip at x along the hull, dx wide,
    in the local sway flow v_r + x r, gives dY = -1/2 rho T C_D |v_r + x r| (v_r + x r) dx and
    dN = x dY. Strip centres of ``strips`` strips covering the length L; ``end_strips`` (PVS):
    strips + 1 points from -L/2 to +L/2, each L/strips wide."""
    nu_r = np.asarray(nu_r, dtype=float)
    length, strips = cross_flow.length, cross_flow.strips
    dx = length / strips
    if end_strips:
        x = -0.5 * length + dx * np.arange(strips + 1)
    else:
        x = -0.5 * length + dx * (np.arange(strips) + 0.5)
    flow = nu_r[1] + x * nu_r[5]
    dy = -0.5 * rho * cross_flow.draft * cross_flow.drag_coefficient * np.abs(flow) * flow * dx
    out = np.zeros(6)
    out[1], out[5] = dy.sum(), (x * dy).sum()
    return out


def reference_surface_restoring(hull, heave, roll, pitch, gravity=GRAVITY, rho=WATER_DENSITY,
                                angles_linear=False):
    """Hydrostatic restoring (6,) [N, N m] of a surface craft ``heave`` [m] below its
    equilibrium draft (NED z of the body origin), heeled by ``roll`` and trimmed by ``pitch``
    [rad]: the waterplane sinks by heave - x_f sin(pitch) at its centre of flotation x_f, the
    extra displaced water pushes up there, Z = -rho g A_wp (heave - x_f sin(pitch)), with the
    moment -x_f Z; the metacentric heights give K = -rho g V GM_T sin(roll) and a further
    M = -rho g V GM_L sin(pitch) (V the displaced volume at equilibrium). ``angles_linear``
    (PVS): the angles instead of their sines."""
    s = hull.surface
    volume = hull.weight_and_buoyancy(gravity, rho)[0] / (rho * gravity)
    sin_roll, sin_pitch = ((roll, pitch) if angles_linear else (math.sin(roll), math.sin(pitch)))
    z_flotation = heave - s.center_of_flotation_x * sin_pitch
    heave_force = -rho * gravity * s.waterplane_area * z_flotation
    out = np.zeros(6)
    out[2] = heave_force
    out[3] = -rho * gravity * volume * s.gm_t * sin_roll
    out[4] = -s.center_of_flotation_x * heave_force - rho * gravity * volume * s.gm_l * sin_pitch
    return out
