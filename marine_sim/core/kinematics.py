"""Kinematics: skew matrices, unit quaternions and the transformation J(eta).

Frames: world NED, body FRD. A quaternion q = (w, x, y, z) rotates body vectors into the world:
``v_ned = R(q) v_frd``. Euler angles are the ZYX (yaw-pitch-roll) convention of the lecture
notes (Unit 02, "6-DOF pose and J(eta)"; docs/sources.md): R = Rz(psi) Ry(theta) Rx(phi).
The attitude is integrated as a quaternion (q_dot = 1/2 q x [0, omega]), which has no
singularity at pitch +-90 deg, unlike the Euler-angle rate matrix T(Theta).
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.jit import jit


@jit
def skew(a):
    """S(a) with S(a) b = a x b."""
    s = np.zeros((3, 3))
    s[0, 1] = -a[2]
    s[0, 2] = a[1]
    s[1, 0] = a[2]
    s[1, 2] = -a[0]
    s[2, 0] = -a[1]
    s[2, 1] = a[0]
    return s


@jit
def rotation_matrix(q):
    """R(q) (3x3) body FRD -> world NED for a unit quaternion q = (w, x, y, z)."""
    r = np.empty((3, 3))
    rotation_matrix_into(q, 0, r, 0)
    return r


@jit(inline=True)
def rotation_matrix_into(v, q0, out, r0):
    """R(q) of the quaternion q = v[q0:q0+4], written into out[r0:r0+3, 0:3].

    Offsets instead of sub-arrays: see "Hot-path calling convention" in
    :mod:`marine_sim.core.dynamics`.
    """
    w, x, y, z = v[q0], v[q0 + 1], v[q0 + 2], v[q0 + 3]
    out[r0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[r0, 1] = 2.0 * (x * y - w * z)
    out[r0, 2] = 2.0 * (x * z + w * y)
    out[r0 + 1, 0] = 2.0 * (x * y + w * z)
    out[r0 + 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[r0 + 1, 2] = 2.0 * (y * z - w * x)
    out[r0 + 2, 0] = 2.0 * (x * z - w * y)
    out[r0 + 2, 1] = 2.0 * (y * z + w * x)
    out[r0 + 2, 2] = 1.0 - 2.0 * (x * x + y * y)


@jit(inline=True)
def quaternion_rate(v, q0, w0, out, o0):
    """q_dot = 1/2 q x (0, omega) for q = v[q0:q0+4] and body rates omega = (p, q, r) =
    v[w0:w0+3] [rad/s], written into out[o0:o0+4]."""
    p, qq, r = v[w0], v[w0 + 1], v[w0 + 2]
    w, x, y, z = v[q0], v[q0 + 1], v[q0 + 2], v[q0 + 3]
    out[o0] = 0.5 * (-x * p - y * qq - z * r)
    out[o0 + 1] = 0.5 * (w * p + y * r - z * qq)
    out[o0 + 2] = 0.5 * (w * qq + z * p - x * r)
    out[o0 + 3] = 0.5 * (w * r + x * qq - y * p)


@jit
def euler_to_quaternion(roll, pitch, yaw):
    """Unit quaternion (w, x, y, z) of ZYX Euler angles [rad]."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    q = np.empty(4)
    q[0] = cr * cp * cy + sr * sp * sy
    q[1] = sr * cp * cy - cr * sp * sy
    q[2] = cr * sp * cy + sr * cp * sy
    q[3] = cr * cp * sy - sr * sp * cy
    return q


@jit
def quaternion_to_euler(q):
    """ZYX Euler angles (roll, pitch, yaw) [rad] of a unit quaternion; yaw in (-pi, pi]."""
    out = np.empty(3)
    quaternion_to_euler_into(q[0], q[1], q[2], q[3], out, 0)
    return out


@jit(inline=True)
def quaternion_to_euler_into(w, x, y, z, out, at):
    """:func:`quaternion_to_euler` of (w, x, y, z), written to ``out[at:at + 3]`` (the lockstep
    frame kernel's way: no array allocated)."""
    out[at] = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    out[at + 1] = math.asin(s)
    out[at + 2] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def euler_rate_matrix(roll: float, pitch: float) -> np.ndarray:
    """T(Theta): Euler-angle rates = T(Theta) (p, q, r). Singular at pitch = +-90 deg."""
    sr, cr = math.sin(roll), math.cos(roll)
    tp, cp = math.tan(pitch), math.cos(pitch)
    return np.array([[1.0, sr * tp, cr * tp],
                     [0.0, cr, -sr],
                     [0.0, sr / cp, cr / cp]])


def transformation_matrix(eta: np.ndarray) -> np.ndarray:
    """J(eta) (6x6) of Unit 02: eta_dot = J(eta) nu, eta = (x, y, z, roll, pitch, yaw)."""
    j = np.zeros((6, 6))
    j[:3, :3] = rotation_matrix(euler_to_quaternion(eta[3], eta[4], eta[5]))
    j[3:, 3:] = euler_rate_matrix(eta[3], eta[4])
    return j


def quaternion_product(a, b) -> tuple:
    """Hamilton product a (x) b of two (w, x, y, z) quaternions given as sequences of floats,
    as a tuple of floats: the one copy of the formula (:func:`quaternion_multiply`, the IMU
    model and the frame conversions call it; Python floats keep per-sample callers off
    numpy's per-call cost)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quaternion_multiply(a, b) -> np.ndarray:
    """Hamilton product a (x) b of (w, x, y, z) quaternions (composition of rotations)."""
    return np.array(quaternion_product(a, b))


def rotation_vector_quaternion(px: float, py: float, pz: float) -> tuple:
    """Unit quaternion (w, x, y, z) of the rotation vector (px, py, pz) = axis * angle [rad],
    as a tuple of floats (the one copy: :func:`quaternion_from_rotation_vector` calls it)."""
    angle = math.sqrt(px * px + py * py + pz * pz)
    if angle < 1e-12:  # first-order expansion, renormalised
        n = math.sqrt(1.0 + 0.25 * angle * angle)
        return 1.0 / n, 0.5 * px / n, 0.5 * py / n, 0.5 * pz / n
    k = math.sin(angle / 2) / angle
    return math.cos(angle / 2), k * px, k * py, k * pz


def quaternion_from_rotation_vector(phi) -> np.ndarray:
    """Unit quaternion of the rotation vector phi = axis * angle [rad]."""
    return np.array(rotation_vector_quaternion(*np.asarray(phi, dtype=float).reshape(3).tolist()))


def canonical_quaternion(q) -> np.ndarray:
    """The unit quaternion with w >= 0 among q and -q (the same rotation)."""
    q = np.asarray(q, dtype=float)
    v = q.ravel(order="K")
    # np.linalg.norm's own definition for a real vector (sqrt of the dot product), without its
    # argument checks: the same bits, a third of the time (every published orientation)
    q = q / math.sqrt(v.dot(v))
    return -q if q[0] < 0 else q
