"""Restoring forces g(eta): gravity and buoyancy (Unit 02 "Restoring forces"; Indiveri 2004 p. 30).

Written as the generalised force acting on the vehicle (the lecture notes' -g(eta)), body FRD.
"""
from __future__ import annotations

import math

from marine_sim.actuators.point_force import add_point_force
from marine_sim.constants import GRAVITY, WATER_DENSITY
from marine_sim.jit import jit


@jit(inline=True)
def restoring_submerged(weight, buoyancy, hull, rg0, rb0, work, rot0, depth, height, dst):
    """Adds weight W at r_g = hull[rg0:rg0+3] and buoyancy B at r_b = hull[rb0:rb0+3] (body FRD, m)
    into work[dst]; R = R(q) is in work[rot0:rot0+3, 0:3].

    depth [m] is the body origin's z (NED); with height > 0 [m] the buoyancy is scaled by the
    submerged fraction clamp(1/2 + z_cb / height, 0, 1) of a hull of that vertical extent, z_cb
    the depth of the centre of buoyancy (height 0: always fully submerged).

    f_g = R^T (0, 0, W), f_b = -R^T (0, 0, B) with R = R(q) body->NED; force f_g + f_b,
    moment r_g x f_g + r_b x f_b. For ZYX Euler angles this is minus the lecture notes' formula
    g(eta) = [(W-B) s_theta, -(W-B) c_theta s_phi, -(W-B) c_theta c_phi,
              -(y_g W - y_b B) c_theta c_phi + (z_g W - z_b B) c_theta s_phi, ...].
    """
    # third row of R is the world "down" axis seen in the body frame
    dx, dy, dz = work[rot0 + 2, 0], work[rot0 + 2, 1], work[rot0 + 2, 2]
    gx, gy, gz = hull[rg0], hull[rg0 + 1], hull[rg0 + 2]
    bx, by, bz = hull[rb0], hull[rb0 + 1], hull[rb0 + 2]
    if height > 0.0:  # free surface: the submerged fraction of a hull of that height
        z_cb = depth + dx * bx + dy * by + dz * bz
        fraction = 0.5 + z_cb / height
        if fraction < 0.0:
            fraction = 0.0
        elif fraction > 1.0:
            fraction = 1.0
        buoyancy = buoyancy * fraction
    fgx, fgy, fgz = weight * dx, weight * dy, weight * dz
    fbx, fby, fbz = -buoyancy * dx, -buoyancy * dy, -buoyancy * dz
    work[dst, 0] += fgx + fbx
    work[dst, 1] += fgy + fby
    work[dst, 2] += fgz + fbz
    work[dst, 3] += gy * fgz - gz * fgy + by * fbz - bz * fby
    work[dst, 4] += gz * fgx - gx * fgz + bz * fbx - bx * fbz
    work[dst, 5] += gx * fgy - gy * fgx + bx * fby - by * fbx


@jit(inline=True)
def restoring_surface(matrices, k, z, roll, pitch, linear, work, dst):
    """Adds linear hydrostatic restoring of a surface craft about its equilibrium draft into
    work[dst], with G = matrices[k].

    -G s with s = (0, 0, z, sin(roll), sin(pitch), 0): z [m] is the heave of the body origin
    below its equilibrium (NED), G (6x6) from the waterplane area and the metacentric heights
    (G33 = rho g A_wp, G44 = rho g V GM_T, G55 = rho g V GM_L, plus the heave-pitch coupling of
    a centre of flotation off the origin; Fossen 2011 §4.2). Weight and buoyancy balance at
    z = 0 by construction, so a boat at rest floats level and stays put. ``linear`` (PVS
    compatibility): s = (0, 0, z, roll, pitch, 0), PVS's G eta.
    """
    s2 = z
    s3 = roll if linear else math.sin(roll)
    s4 = pitch if linear else math.sin(pitch)
    for i in range(6):
        work[dst, i] -= matrices[k, i, 2] * s2 + matrices[k, i, 3] * s3 + matrices[k, i, 4] * s4


@jit(inline=True)
def payload_force(mass_g, hull, rp0, work, rot0, dst):
    """PVS's Otter payload (compatibility only): adds its weight f = R^T (0, 0, m_p g) and the
    moment r_p x f into work[dst]; mass_g = m_p g [N], r_p = hull[rp0:rp0+3], R in
    work[rot0:rot0+3, :3]."""
    fx = mass_g * work[rot0 + 2, 0]
    fy = mass_g * work[rot0 + 2, 1]
    fz = mass_g * work[rot0 + 2, 2]
    add_point_force(work, dst, fx, fy, fz, hull[rp0], hull[rp0 + 1], hull[rp0 + 2])


REST_MARGIN = 1.0   # m below the depth where a not positively buoyant hull is fully submerged


def launch_depth(hull, gravity: float = GRAVITY, rho: float = WATER_DENSITY) -> float:
    """Depth [m] of the body origin (NED z) of the vehicle, level, launched at the surface.

    A positively buoyant vehicle at its floating equilibrium (submerged fraction 1/2 +
    z_cb/height = W/B, see :func:`restoring_submerged`); a not positively buoyant one held
    (tether, crane, hand) where its hull is just fully submerged (z_cb = height/2), the pose a
    neutral one floats at. Surface craft, and a hull without a ``height`` (no free surface): 0.
    """
    if hull.surface is not None or not hull.height:
        return 0.0
    w, b = hull.weight_and_buoyancy(gravity, rho)
    z_b = float(hull.center_of_buoyancy[2])
    if b > w:
        return hull.height * (w / b - 0.5) - z_b
    return 0.5 * hull.height - z_b


def rest_depth(hull, gravity: float = GRAVITY, rho: float = WATER_DENSITY) -> float:
    """Depth [m] of the body origin (NED z) where the vehicle, level, can start at rest.

    Surface craft: 0 (the equilibrium draft). Submerged with a ``height``: a positively
    buoyant vehicle at its floating equilibrium, :func:`launch_depth`; otherwise REST_MARGIN
    below the depth where the hull is just fully submerged (z_cb = height/2). Without a
    height (no free surface) REST_MARGIN.
    """
    if hull.surface is not None:
        return 0.0
    if not hull.height:
        return REST_MARGIN
    w, b = hull.weight_and_buoyancy(gravity, rho)
    return launch_depth(hull, gravity, rho) + (0.0 if b > w else REST_MARGIN)
