"""Strap-down IMU model: specific force and angular rate at an offset, rotated sensor.

Kinematics (Fossen 2021, §2.5 / eq. 3.8 lever arm; body FRD, world NED, flat Earth):

    a_o   = v_dot + omega x v                       inertial acceleration of the body origin,
                                                     expressed in body axes
    a_s   = a_o + omega_dot x r + omega x (omega x r)  at the sensor position r (tangential and
                                                     centripetal terms)
    f_b   = a_s - R^T g_n,  g_n = (0, 0, g)          specific force (what an accelerometer reads)
    f_s   = R_bs^T f_b,  omega_s = R_bs^T omega      in the sensor axes (R_bs: sensor -> body)

At rest and level f_b = (0, 0, -g) in FRD, i.e. +g on the up axis of an FLU IMU (REP-145).
The orientation output is the sensor frame w.r.t. NED: q_ns = q_nb (x) q_bs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from marine_sim.constants import GRAVITY
from marine_sim.core.kinematics import (canonical_quaternion, euler_to_quaternion,  # noqa: F401
                                        quaternion_from_rotation_vector, quaternion_multiply,
                                        rotation_matrix)
from marine_sim.sensors.config import Mount
from marine_sim.sensors.noise import NoiseProcess, NoiseSpec


@dataclass(frozen=True)
class ImuSample:
    """One IMU output in the sensor frame (FRD-type axes of the mounted sensor).

    specific_force [m/s^2], angular_velocity [rad/s], quaternion (w, x, y, z) sensor -> NED,
    and the per-axis variances [u^2] to report in covariances.
    """

    specific_force: np.ndarray
    angular_velocity: np.ndarray
    quaternion: np.ndarray
    accel_variance: float
    gyro_variance: float
    orientation_variance: float


def specific_force_body(quaternion, nu, nu_dot, r_sensor, gravity: float) -> np.ndarray:
    """True specific force [m/s^2] at body position ``r_sensor`` (m, FRD), in body FRD axes.

    quaternion: body FRD -> NED (w, x, y, z); nu = [u v w p q r] (m/s, rad/s, FRD);
    nu_dot its time derivative; gravity [m/s^2] along +z NED.
    """
    return np.array(_specific_force_list(quaternion, nu, nu_dot, r_sensor, gravity))


def _specific_force_list(quaternion, nu, nu_dot, r_sensor, gravity: float) -> list:
    """:func:`specific_force_body` as a list of Python floats."""
    return _specific_force_values(np.asarray(quaternion, dtype=float).tolist(),
                                  np.asarray(nu, dtype=float).tolist(),
                                  np.asarray(nu_dot, dtype=float).tolist(),
                                  np.asarray(r_sensor, dtype=float).tolist(), gravity)


def _specific_force_values(quaternion, nu, nu_dot, r_sensor, gravity: float) -> list:
    """:func:`specific_force_body` on sequences of Python floats (quaternion 4, nu 6,
    nu_dot 6, r_sensor 3), as a list of Python floats."""
    # a = v_dot + w x v + w_dot x r + w x (w x r), written out on scalars: np.cross costs
    # ~20 us a call, four of them were a quarter of the node's time per IMU sample
    u, v, w_, p, q, r_ = nu
    ud, vd, wd, pd, qd, rd = nu_dot
    x, y, z = r_sensor
    cx, cy, cz = q * z - r_ * y, r_ * x - p * z, p * y - q * x          # w x r
    ax = ud + (q * w_ - r_ * v) + (qd * z - rd * y) + (q * cz - r_ * cy)
    ay = vd + (r_ * u - p * w_) + (rd * x - pd * z) + (r_ * cx - p * cz)
    az = wd + (p * v - q * u) + (pd * y - qd * x) + (p * cy - q * cx)
    # gravity times the last row of R(q) (core.kinematics.rotation_matrix_into's terms)
    qw, qx, qy, qz = quaternion
    gx = gravity * (2.0 * (qx * qz - qw * qy))
    gy = gravity * (2.0 * (qy * qz + qw * qx))
    gz = gravity * (1.0 - 2.0 * (qx * qx + qy * qy))
    return [ax - gx, ay - gy, az - gz]                      # minus gravity seen in the body


OWED_LIMIT = 1024   # unfinished samples whose orientation draws are made in one call


class ImuModel:
    """Seeded IMU: true kinematics + :class:`NoiseProcess` per accelerometer/gyro triad.

    ``accel`` / ``gyro`` are :class:`NoiseSpec`; ``orientation_noise`` [rad] is the per-axis std
    of a small random rotation applied to the true orientation; ``dt`` the sample period [s].
    """

    def __init__(self, mount: Mount, accel: NoiseSpec, gyro: NoiseSpec,
                 orientation_noise: float, dt: float, rngs, gravity: float = GRAVITY):
        self.mount = mount
        self.gravity = float(gravity)
        self.dt = float(dt)
        self._specs = (accel, gyro)
        self._R_bs = rotation_matrix(mount.quaternion)
        # mounted square (sensor axes = body axes): the per-sample path skips the rotations
        self._square = bool(np.allclose(mount.quaternion, (1.0, 0.0, 0.0, 0.0)))
        self._r = np.asarray(mount.position, dtype=float).tolist()
        self._accel = NoiseProcess(accel, dt, 3, rngs[0])
        self._gyro = NoiseProcess(gyro, dt, 3, rngs[1])
        self._orng = rngs[2]
        # sample_triads' sample until finish() builds it; the orientation draws (3 each) owed
        # by samples never finished, drawn before the stream's next use
        self._open = None
        self._owed = 0
        self.orientation_noise = float(orientation_noise)
        self.accel_variance = accel.sample_variance(dt)
        self.gyro_variance = gyro.sample_variance(dt)
        self.orientation_variance = self.orientation_noise ** 2

    @property
    def mount_is_square(self) -> bool:
        """Sensor axes = body axes (the scalar path: :meth:`sample_triads`, :meth:`finish`)."""
        return self._square

    def reset(self) -> None:
        self._accel.reset()
        self._gyro.reset()

    def set_sample_period(self, dt: float, floor=(0.0, 0.0)) -> None:
        """Re-discretise the noise for one sample every ``dt`` [s] (an autopilot's frame),
        keeping the same generators (one noise stream); ``floor`` (accel [m/s^2], gyro
        [rad/s]) is a per-sample white std below which the noise is raised (an autopilot may
        stall on noise-free data)."""
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"sample period must be > 0 s, got {dt!r}")
        specs = [replace(sp, noise_density=max(sp.noise_density, fl * math.sqrt(dt)))
                 for sp, fl in zip(self._specs, floor)]
        self.dt = float(dt)
        self._accel = NoiseProcess(specs[0], dt, 3, self._accel.rng)
        self._gyro = NoiseProcess(specs[1], dt, 3, self._gyro.rng)
        self.accel_variance = specs[0].sample_variance(dt)
        self.gyro_variance = specs[1].sample_variance(dt)

    def true_outputs(self, quaternion, nu, nu_dot):
        """Noise-free (specific force, angular velocity, orientation) in the sensor frame."""
        f_b = specific_force_body(quaternion, nu, nu_dot, self.mount.position, self.gravity)
        w_b = np.asarray(nu, dtype=float)[3:]
        q_ns = canonical_quaternion(quaternion_multiply(np.asarray(quaternion, dtype=float),
                                                        self.mount.quaternion))
        return self._R_bs.T @ f_b, self._R_bs.T @ w_b, q_ns

    def sample(self, quaternion, nu, nu_dot) -> ImuSample:
        if self._square:
            return self.sample_values(np.asarray(quaternion, dtype=float).tolist(),
                                      np.asarray(nu, dtype=float).tolist(),
                                      np.asarray(nu_dot, dtype=float).tolist())[0]
        f, w, q = self.true_outputs(quaternion, nu, nu_dot)
        f = self._accel.apply(f)
        w = self._gyro.apply(w)
        if self.orientation_noise > 0:
            self._settle()
            dq = quaternion_from_rotation_vector(self._orng.normal(0.0, self.orientation_noise, 3))
            q = canonical_quaternion(quaternion_multiply(q, dq))
        return ImuSample(f, w, q, self.accel_variance, self.gyro_variance,
                         self.orientation_variance)

    def sample_values(self, quaternion, nu, nu_dot):
        """:meth:`sample` of Python float sequences (quaternion 4, nu 6, nu_dot 6: an
        autopilot link's frame): (ImuSample, specific force, angular velocity), the two also
        as lists of floats.  A square mount is sampled on scalars (the links sample every
        frame): the same values and the same draws from the same generators as any mount.
        It is :meth:`sample_triads` then :meth:`finish`."""
        if not self._square:
            s = self.sample(quaternion, nu, nu_dot)
            return s, s.specific_force.tolist(), s.angular_velocity.tolist()
        f, w = self.sample_triads(quaternion, nu, nu_dot)
        return self.finish(), f, w

    def sample_triads(self, quaternion, nu, nu_dot):
        """The first half of :meth:`sample_values` for a square mount: (specific force,
        angular velocity) as lists, their noise drawn.  :meth:`finish` builds the ImuSample
        (orientation noise drawn then); a sample never finished, by the next sample_triads,
        still takes its orientation draw from the stream (owed, drawn before the stream's
        next use), so every later sample has the values it would have had."""
        if self._open is not None and self.orientation_noise > 0:
            self._owed += 1
            if self._owed >= OWED_LIMIT:
                self._settle()
        f = self._accel.apply_list(_specific_force_values(quaternion, nu, nu_dot, self._r,
                                                          self.gravity))
        w = self._gyro.apply_list(nu[3:])
        self._open = (quaternion, f, w, self.accel_variance, self.gyro_variance)
        return f, w

    def finish(self) -> ImuSample:
        """The ImuSample of the last :meth:`sample_triads` (square mount), with the
        orientation noise and the variances it was drawn with."""
        (qw, qx, qy, qz), f, w, accel_var, gyro_var = self._open
        self._open = None
        if self.orientation_noise > 0:
            self._settle()
            px, py, pz = self._orng.normal(0.0, self.orientation_noise, 3).tolist()
            angle = math.sqrt(px * px + py * py + pz * pz)
            if angle < 1e-12:
                dw, dx, dy, dz = 1.0, 0.5 * px, 0.5 * py, 0.5 * pz
            else:
                k = math.sin(angle / 2) / angle
                dw, dx, dy, dz = math.cos(angle / 2), k * px, k * py, k * pz
            qw, qx, qy, qz = (qw * dw - qx * dx - qy * dy - qz * dz,
                              qw * dx + qx * dw + qy * dz - qz * dy,
                              qw * dy - qx * dz + qy * dw + qz * dx,
                              qw * dz + qx * dy - qy * dx + qz * dw)
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        sign = -1.0 / n if qw < 0 else 1.0 / n
        q = np.array([qw * sign, qx * sign, qy * sign, qz * sign])
        return ImuSample(np.array(f), np.array(w), q, accel_var, gyro_var,
                         self.orientation_variance)

    def _settle(self) -> None:
        """Draw the owed orientation noise: k calls of normal(0, s, 3) take one standard
        normal each, as standard_normal(3k) does, so the stream ends where they leave it."""
        if self._owed:
            self._orng.standard_normal(3 * self._owed)
            self._owed = 0
