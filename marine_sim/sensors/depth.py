"""Pressure / depth meter at a body-mounted port.

    depth_true = z_n + (R_nb r_port)_z                        [m, positive down]
    p_true     = p_atm + rho g max(depth_true, 0)            [Pa, absolute]
    p_meas     = quantise(p_true + bias + N(0, sigma_p), resolution)
    depth_meas = (p_meas - p_atm) / (rho g)                  [m, positive down]

Above the surface the port reads atmospheric pressure (depth 0 plus noise).  Reported
variances: pressure sigma_p^2 + res^2/12 [Pa^2], depth that over (rho g)^2 [m^2].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from marine_sim.core.kinematics import rotation_matrix
from marine_sim.sensors.config import Mount


@dataclass(frozen=True)
class DepthSample:
    pressure: float          # Pa, absolute
    pressure_variance: float  # Pa^2
    depth: float             # m, positive down (below the surface)
    depth_variance: float    # m^2
    true_depth: float        # m, of the port, for diagnostics/tests


class DepthMeter:
    def __init__(self, mount: Mount, *, noise: float, resolution: float, bias: float,
                 atmospheric_pressure: float, water_density: float, gravity: float,
                 rng: np.random.Generator):
        self.mount = mount
        self.noise, self.resolution, self.bias = float(noise), float(resolution), float(bias)
        self.p_atm = float(atmospheric_pressure)
        self.rho_g = float(water_density) * float(gravity)
        self.rng = rng
        self.pressure_variance = self.noise ** 2 + self.resolution ** 2 / 12.0
        self.depth_variance = self.pressure_variance / self.rho_g ** 2

    def port_depth(self, position_ned, quaternion) -> float:
        """True depth [m, +down] of the pressure port."""
        rot = rotation_matrix(np.asarray(quaternion, dtype=float))
        return float(position_ned[2] + (rot @ self.mount.position)[2])

    def sample(self, position_ned, quaternion) -> DepthSample:
        d = self.port_depth(position_ned, quaternion)
        p = self.p_atm + self.rho_g * max(d, 0.0) + self.bias
        if self.noise > 0:
            p += self.rng.normal(0.0, self.noise)
        # quantise() on a Python float: round() is round-half-even like np.round, and the
        # integer it returns is exact, so the same value without numpy's per-call cost
        p = float(round(p / self.resolution)) * self.resolution if self.resolution > 0 \
            else float(p)
        return DepthSample(p, self.pressure_variance, (p - self.p_atm) / self.rho_g,
                           self.depth_variance, d)
