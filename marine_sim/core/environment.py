"""The water the vehicle moves in: density, gravity, ocean current, constant disturbance.

Indiveri 2004 pp. 36-38 (currents and disturbances) and Unit 02 ("Ocean currents"): the current is
irrotational, given in NED; the hydrodynamic terms see nu_r = nu - nu_c with
nu_c = (R^T v_c, 0, 0, 0). The disturbance is the notes' constant wind/"bias" term: a force and
moment fixed in NED. The seabed (:mod:`marine_sim.core.seabed`) is a plane below the origin; by
default there is none (deep water).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from marine_sim.core.seabed import Seabed


@dataclass(frozen=True)
class GaussMarkovCurrent:
    """First-order Gauss-Markov variation of each NED current component about its mean.

    v_dot = -(v - v_mean) / time_constant + w, stationary standard deviation ``sigma`` [m/s].
    Discretised exactly over each simulator step, so statistics do not depend on the step.
    """

    time_constant: float = 300.0
    sigma: float = 0.05

    def __post_init__(self):
        if not (self.time_constant > 0 and math.isfinite(self.time_constant)):
            raise ValueError(f"current time_constant must be > 0 s, got {self.time_constant}")
        if not (self.sigma >= 0 and math.isfinite(self.sigma)):
            raise ValueError(f"current sigma must be >= 0 m/s, got {self.sigma}")


@dataclass(frozen=True)
class Environment:
    """Water density [kg/m^3], gravity [m/s^2], current in NED [m/s] and a constant NED
    disturbance (force N,E,D [N]; moment about N,E,D [N m]) applied at the body origin;
    ``seabed``: the plane seabed (default ``Seabed()``: depth math.inf, none)."""

    water_density: float = 1025.0
    gravity: float = 9.81
    current_ned: tuple = (0.0, 0.0, 0.0)
    disturbance_ned: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    current_gauss_markov: GaussMarkovCurrent | None = None
    seabed: Seabed = Seabed()
    current: np.ndarray = field(init=False, repr=False)
    disturbance: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        for name, value in (("water_density", self.water_density), ("gravity", self.gravity)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"environment {name} must be a finite number > 0, got {value}")
        if not isinstance(self.seabed, Seabed):
            raise ValueError(f"environment seabed must be a marine_sim.core.seabed.Seabed, got "
                             f"{self.seabed!r}")
        current = np.asarray(self.current_ned, dtype=float)
        disturbance = np.asarray(self.disturbance_ned, dtype=float)
        if current.shape != (3,) or not np.all(np.isfinite(current)):
            raise ValueError(f"current_ned must be 3 finite numbers (N, E, D) [m/s], got "
                             f"{self.current_ned!r}")
        if disturbance.shape != (6,) or not np.all(np.isfinite(disturbance)):
            raise ValueError("disturbance_ned must be 6 finite numbers (F_N, F_E, F_D [N], "
                             f"M_N, M_E, M_D [N m]), got {self.disturbance_ned!r}")
        object.__setattr__(self, "current", current)
        object.__setattr__(self, "disturbance", disturbance)


def gauss_markov_update(value: np.ndarray, mean: np.ndarray, model: GaussMarkovCurrent,
                        dt: float, rng: np.random.Generator) -> np.ndarray:
    """Exact discrete step of the Gauss-Markov process over dt seconds."""
    a = math.exp(-dt / model.time_constant)
    noise = model.sigma * math.sqrt(1.0 - a * a) * rng.standard_normal(value.shape)
    return mean + a * (value - mean) + noise
