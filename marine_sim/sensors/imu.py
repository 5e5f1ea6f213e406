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
from marine_sim.core.kinematics import (canonical_quaternion, quaternion_product,
                                        rotation_matrix, rotation_vector_quaternion)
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
    return np.array(_specific_force_values(*(np.asarray(v, dtype=float).tolist() for v in
                                             (quaternion, nu, nu_dot, r_sensor)), gravity))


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


# Orientation-noise triples drawn from the generator per call: the draws are read ahead in
# blocks (one generator call per block instead of one per sample), and every sample takes
# its triple when it is sampled, built or not, so the stream is the same either way.
ORIENTATION_DRAW_BLOCK = 1024


class ImuModel:
    """Seeded IMU: true kinematics + :class:`NoiseProcess` per accelerometer/gyro triad.

    ``accel`` / ``gyro`` are :class:`NoiseSpec`; ``orientation_noise`` [rad] is the per-axis std
    of a small random rotation applied to the true orientation; ``dt`` the sample period [s].
    One implementation on Python floats for every mount (the autopilot links sample every
    frame, where numpy's per-call cost on 3-vectors dominated): :meth:`sample_triads` draws
    the noise of a sample, :meth:`finish` builds its :class:`ImuSample`; :meth:`sample` and
    :meth:`sample_values` are the two in turn.
    """

    def __init__(self, mount: Mount, accel: NoiseSpec, gyro: NoiseSpec,
                 orientation_noise: float, dt: float, rngs, gravity: float = GRAVITY):
        self.mount = mount
        self.gravity = float(gravity)
        self.dt = float(dt)
        self._specs = (accel, gyro)
        self._q_bs = tuple(float(c) for c in mount.quaternion)
        # rows of R_bs^T (R_bs: sensor -> body): body vectors into the sensor axes
        self._r_sb = tuple(tuple(row) for row in rotation_matrix(mount.quaternion).T.tolist())
        # mounted square (sensor axes = body axes): no rotation to apply
        self._square = bool(np.allclose(mount.quaternion, (1.0, 0.0, 0.0, 0.0)))
        self._r = np.asarray(mount.position, dtype=float).tolist()
        self._accel = NoiseProcess(accel, dt, 3, rngs[0])
        self._gyro = NoiseProcess(gyro, dt, 3, rngs[1])
        self._orng = rngs[2]
        self._draws, self._next = [], 0     # the block of orientation draws read ahead
        self._open = None                   # sample_triads' sample until finish() builds it
        self.orientation_noise = float(orientation_noise)
        self.accel_variance = accel.sample_variance(dt)
        self.gyro_variance = gyro.sample_variance(dt)
        self.orientation_variance = self.orientation_noise ** 2

    @property
    def mount_is_square(self) -> bool:
        """Sensor axes = body axes (no rotation between them)."""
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
        q, nu, nu_dot = (np.asarray(v, dtype=float).tolist() for v in (quaternion, nu, nu_dot))
        f, w = self._true_triads(q, nu, nu_dot)
        return np.array(f), np.array(w), self._orientation(q, None)

    def sample(self, quaternion, nu, nu_dot) -> ImuSample:
        """One noisy sample of the state (arrays or sequences; module docstring)."""
        return self.sample_values(*(np.asarray(v, dtype=float).tolist()
                                    for v in (quaternion, nu, nu_dot)))[0]

    def sample_values(self, quaternion, nu, nu_dot):
        """:meth:`sample` of Python float sequences (quaternion 4, nu 6, nu_dot 6: an
        autopilot link's frame): (ImuSample, specific force, angular velocity), the two also
        as lists of floats. It is :meth:`sample_triads` then :meth:`finish`."""
        f, w = self.sample_triads(quaternion, nu, nu_dot)
        return self.finish(), f, w

    def sample_triads(self, quaternion, nu, nu_dot):
        """The first half of :meth:`sample_values`: (specific force, angular velocity) in the
        sensor axes as lists, every noise of the sample drawn (its orientation draws too);
        :meth:`finish` builds the ImuSample. A sample never finished leaves the streams where
        a finished one would, so every later sample has the values it would have had."""
        f, w = self._true_triads(quaternion, nu, nu_dot)
        f = self._accel.apply_list(f)
        w = self._gyro.apply_list(w)
        self._open = (quaternion, f, w, self.accel_variance, self.gyro_variance,
                      self._orientation_draw())
        return f, w

    def finish(self) -> ImuSample:
        """The ImuSample of the last :meth:`sample_triads`, with its orientation noise and
        the variances it was drawn with."""
        q_nb, f, w, accel_var, gyro_var, draw = self._open
        self._open = None
        return ImuSample(np.array(f), np.array(w), self._orientation(q_nb, draw), accel_var,
                         gyro_var, self.orientation_variance)

    # ----------------------------------------------------------------------------- internals
    def _true_triads(self, q, nu, nu_dot):
        """Noise-free (specific force, angular velocity) in the sensor axes, lists of floats."""
        f = _specific_force_values(q, nu, nu_dot, self._r, self.gravity)
        if self._square:
            return f, nu[3:]
        return self._to_sensor(f), self._to_sensor(nu[3:])

    def _to_sensor(self, v) -> list:
        """R_bs^T v: a body-axes vector in the sensor axes."""
        x, y, z = v
        return [a * x + b * y + c * z for a, b, c in self._r_sb]

    def _orientation(self, q_nb, draw) -> np.ndarray:
        """q_ns = q_nb (x) q_bs, turned by the rotation vector orientation_noise * draw (none
        for draw None), canonical."""
        q = q_nb if self._square else quaternion_product(q_nb, self._q_bs)
        if draw is not None:
            s = self.orientation_noise
            q = quaternion_product(q, rotation_vector_quaternion(s * draw[0], s * draw[1],
                                                                 s * draw[2]))
        return canonical_quaternion(q)

    def _orientation_draw(self):
        """This sample's three standard normals of the orientation noise (None without any):
        normal(0, s, 3) is s times three standard normals of the stream, taken here from the
        block read ahead."""
        if self.orientation_noise <= 0:
            return None
        if self._next >= len(self._draws):
            self._draws = self._orng.standard_normal(3 * ORIENTATION_DRAW_BLOCK).tolist()
            self._next = 0
        i = self._next
        self._next = i + 3
        return self._draws[i:i + 3]
