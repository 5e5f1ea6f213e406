"""Odometry (pose + twist) with optional seeded Gaussian noise; all zeros = ground truth.

Outputs in the core frames: position NED [m], orientation body FRD -> NED, twist in body FRD
(m/s, rad/s).  Variances are the injected per-sample variances (0 for ground truth).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marine_sim.core.kinematics import (canonical_quaternion, quaternion_from_rotation_vector,
                                        quaternion_multiply)


@dataclass(frozen=True)
class OdomSample:
    position: np.ndarray
    quaternion: np.ndarray
    linear: np.ndarray
    angular: np.ndarray
    variances: np.ndarray  # (6,) pose [x y z roll pitch yaw]; twist uses twist_variances
    twist_variances: np.ndarray


class OdometryModel:
    def __init__(self, *, position_noise: float = 0.0, orientation_noise: float = 0.0,
                 velocity_noise: float = 0.0, angular_velocity_noise: float = 0.0,
                 rng: np.random.Generator | None = None):
        self.sp, self.so = float(position_noise), float(orientation_noise)
        self.sv, self.sw = float(velocity_noise), float(angular_velocity_noise)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.variances = np.array([self.sp] * 3 + [self.so] * 3) ** 2
        self.twist_variances = np.array([self.sv] * 3 + [self.sw] * 3) ** 2

    def _n(self, s: float) -> np.ndarray:
        return self.rng.normal(0.0, s, 3) if s > 0 else np.zeros(3)

    def sample(self, position, quaternion, nu) -> OdomSample:
        nu = np.asarray(nu, dtype=float)
        q = np.asarray(quaternion, dtype=float)
        if self.so > 0:
            q = quaternion_multiply(q, quaternion_from_rotation_vector(self._n(self.so)))
        return OdomSample(np.asarray(position, dtype=float) + self._n(self.sp),
                          canonical_quaternion(q),
                          nu[:3] + self._n(self.sv), nu[3:] + self._n(self.sw),
                          self.variances, self.twist_variances)
