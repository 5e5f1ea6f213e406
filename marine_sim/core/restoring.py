"""Restoring forces g(eta): gravity and buoyancy (seed 001 "Restoring forces"; seed 000 p. 30).

Written as the generalised force acting on the vehicle (the seeds' -g(eta)), body FRD.
"""
from __future__ import annotations

import math

from marine_sim.core._jit import jit


@jit(inline=True)
def restoring_submerged(weight, buoyancy, r_g, r_b, rot, depth, height, out):
    """Adds weight W at r_g and buoyancy B at r_b (body FRD, m) into out.

    depth [m] is the body origin's z (NED); with height > 0 [m] the buoyancy is scaled by the
    submerged fraction clamp(1/2 + z_cb / height, 0, 1) of a hull of that vertical extent, z_cb
    the depth of the centre of buoyancy (height 0: always fully submerged).

    f_g = R^T (0, 0, W), f_b = -R^T (0, 0, B) with R = R(q) body->NED; force f_g + f_b,
    moment r_g x f_g + r_b x f_b. For ZYX Euler angles this is minus the seed formula
    g(eta) = [(W-B) s_theta, -(W-B) c_theta s_phi, -(W-B) c_theta c_phi,
              -(y_g W - y_b B) c_theta c_phi + (z_g W - z_b B) c_theta s_phi, ...].
    """
    # third row of R is the world "down" axis seen in the body frame
    dx, dy, dz = rot[2, 0], rot[2, 1], rot[2, 2]
    if height > 0.0:  # free surface: the submerged fraction of a hull of that height
        z_cb = depth + dx * r_b[0] + dy * r_b[1] + dz * r_b[2]
        fraction = 0.5 + z_cb / height
        if fraction < 0.0:
            fraction = 0.0
        elif fraction > 1.0:
            fraction = 1.0
        buoyancy = buoyancy * fraction
    fgx, fgy, fgz = weight * dx, weight * dy, weight * dz
    fbx, fby, fbz = -buoyancy * dx, -buoyancy * dy, -buoyancy * dz
    out[0] += fgx + fbx
    out[1] += fgy + fby
    out[2] += fgz + fbz
    out[3] += r_g[1] * fgz - r_g[2] * fgy + r_b[1] * fbz - r_b[2] * fby
    out[4] += r_g[2] * fgx - r_g[0] * fgz + r_b[2] * fbx - r_b[0] * fbz
    out[5] += r_g[0] * fgy - r_g[1] * fgx + r_b[0] * fby - r_b[1] * fbx


@jit(inline=True)
def restoring_surface(g_matrix, z, roll, pitch, out):
    """Adds linear hydrostatic restoring of a surface craft about its equilibrium draft.

    -G s with s = (0, 0, z, sin(roll), sin(pitch), 0): z [m] is the heave of the body origin
    below its equilibrium (NED), G (6x6) from the waterplane area and the metacentric heights
    (G33 = rho g A_wp, G44 = rho g V GM_T, G55 = rho g V GM_L, plus the heave-pitch coupling of
    a centre of flotation off the origin; Fossen 2011 §4.2). Weight and buoyancy balance at
    z = 0 by construction, so a boat at rest floats level and stays put.
    """
    s2 = z
    s3 = math.sin(roll)
    s4 = math.sin(pitch)
    for i in range(6):
        out[i] -= g_matrix[i, 2] * s2 + g_matrix[i, 3] * s3 + g_matrix[i, 4] * s4
