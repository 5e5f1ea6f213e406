"""Wind: a mean speed and direction with gusts, and the loads it puts on a surface craft.

Gusts (the along-wind fluctuation of the 10 m wind) from the Harris spectrum (Harris, "The nature
of the wind", Proc. Seminar on Modern Design of Wind-Sensitive Structures, 1971; as given in
Fossen, "Handbook of Marine Craft Hydrodynamics and Motion Control", 2011, §8.1):

    S(f) = 4 kappa L U10 / (2 + f~^2)^(5/6),  f~ = L f / U10                    [(m/s)^2/Hz]

with the surface drag coefficient kappa = 0.0026 and the length scale L = 1800 m, realised as
a seeded sum of cosines over log-spaced frequencies in [1e-3, 1] Hz.

Loads (Fossen 2011 §8.1.1; 2021 2nd ed. ch. 10, "wind forces and moments"): with the wind's
velocity relative to the craft u_rw = u - u_w, v_rw = v - v_w (body FRD), V_rw = |(u_rw, v_rw)|
and the angle of attack gamma_rw = -atan2(v_rw, u_rw) (0: wind on the bow),

    X = 1/2 rho_a V_rw^2 C_X(gamma_rw) A_F,  Y = 1/2 rho_a V_rw^2 C_Y(gamma_rw) A_L,
    N = 1/2 rho_a V_rw^2 C_N(gamma_rw) A_L L_oa

with the frontal and lateral projected areas A_F, A_L [m^2] above the waterline and the length
overall L_oa [m]. The coefficients are either a table over |gamma_rw| in [0, pi] (C_X even,
C_Y, C_N odd in gamma_rw: a port/starboard-symmetric craft), or Fossen's approximation
C_X = -c_x cos gamma, C_Y = c_y sin gamma, C_N = c_n sin 2 gamma (c_x in 0.5..0.9, c_y in
0.7..0.95, c_n in 0.05..0.2 for ships).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from marine_sim.constants import AIR_DENSITY  # noqa: F401 (the default, re-exported)

HARRIS_KAPPA = 0.0026         # surface drag coefficient
HARRIS_LENGTH = 1800.0        # m
GUST_BAND = (1e-3, 1.0)       # Hz


@dataclass(frozen=True)
class Wind:
    """Mean wind ``speed`` U10 [m/s] at 10 m, ``direction`` it blows FROM [rad, clockwise from
    north: meteorological], ``gusts`` "harris" or None, ``components`` of the gust sum,
    ``seed`` of its phases and frequencies."""

    speed: float
    direction: float = 0.0
    gusts: str | None = "harris"
    components: int = 100
    seed: int = 0

    def __post_init__(self):
        if not (math.isfinite(self.speed) and self.speed >= 0):
            raise ValueError(f"wind speed must be >= 0 m/s, got {self.speed}")
        if not math.isfinite(self.direction):
            raise ValueError(f"wind direction must be finite [rad], got {self.direction}")
        if self.gusts not in (None, "harris"):
            raise ValueError(f"wind gusts must be harris or none, got {self.gusts!r}")
        if int(self.components) != self.components or self.components < 1:
            raise ValueError(f"wind components must be an integer >= 1, got {self.components}")


def harris(f, u10: float) -> np.ndarray:
    """Harris gust spectrum S(f) [(m/s)^2/Hz] at f [Hz] for mean speed U10 [m/s]."""
    f = np.asarray(f, dtype=float)
    if u10 <= 0:
        return np.zeros_like(f)
    x = HARRIS_LENGTH * f / u10
    return 4.0 * HARRIS_KAPPA * HARRIS_LENGTH * u10 / (2.0 + x * x) ** (5.0 / 6.0)


@dataclass(frozen=True)
class GustComponents:
    """Realised gusts: amplitude [m/s], frequency [Hz], phase [rad] per component."""

    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray

    def speed(self, t: float) -> float:
        """Gust speed [m/s] (added to U10) at time t [s]."""
        return float(np.sum(self.amplitude * np.cos(2.0 * math.pi * self.frequency * t
                                                     + self.phase)))


def realise_gusts(wind: Wind) -> GustComponents | None:
    """The seeded gust components of ``wind`` (None without gusts or without wind)."""
    if wind.gusts is None or wind.speed == 0:
        return None
    rng = np.random.default_rng(wind.seed)
    n = int(wind.components)
    edges = np.geomspace(GUST_BAND[0], GUST_BAND[1], n + 1)
    df = np.diff(edges)
    f = edges[:-1] + df * rng.uniform(0.0, 1.0, n)
    amp = np.sqrt(2.0 * harris(f, wind.speed) * df)
    return GustComponents(amp, f, rng.uniform(0.0, 2.0 * math.pi, n))


@dataclass(frozen=True)
class WindLoads:
    """A craft's wind-load data: frontal and lateral projected areas [m^2], length overall
    [m]; ``angles`` (n,) [rad] ascending over [0, pi] with ``cx``, ``cy``, ``cn`` (n,) the
    coefficients there, or ``angles`` None and cx, cy, cn the magnitudes c_x, c_y, c_n of
    Fossen's approximation (module docstring). ``source`` cites where the numbers are from."""

    frontal_area: float
    lateral_area: float
    length: float
    cx: tuple
    cy: tuple
    cn: tuple
    angles: tuple | None = None
    source: str = ""

    def coefficients(self, gamma: float) -> tuple[float, float, float]:
        """(C_X, C_Y, C_N) at angle of attack gamma_rw [rad]."""
        g = math.atan2(math.sin(gamma), math.cos(gamma))
        if self.angles is None:
            return (-self.cx[0] * math.cos(g), self.cy[0] * math.sin(g),
                    self.cn[0] * math.sin(2.0 * g))
        a, s = abs(g), (1.0 if g >= 0 else -1.0)
        return (float(np.interp(a, self.angles, self.cx)),
                s * float(np.interp(a, self.angles, self.cy)),
                s * float(np.interp(a, self.angles, self.cn)))


def wind_velocity_ned(speed: float, direction_from: float) -> np.ndarray:
    """Wind velocity (3, NED) [m/s] of ``speed`` blowing FROM ``direction_from`` [rad]."""
    return np.array([-speed * math.cos(direction_from), -speed * math.sin(direction_from), 0.0])


def wind_wrench(loads: WindLoads, air_density: float, wind_ned: np.ndarray,
                rotation: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Wind wrench (6, body FRD: X, Y, 0, 0, 0, N) [N, N m] on a craft with body velocity nu
    (6) and R (3x3, body -> NED) in the wind ``wind_ned`` (3) [m/s] (module docstring)."""
    w_b = rotation.T @ wind_ned
    u_rw, v_rw = nu[0] - w_b[0], nu[1] - w_b[1]
    v2 = u_rw * u_rw + v_rw * v_rw
    if v2 == 0.0:
        return np.zeros(6)
    cx, cy, cn = loads.coefficients(-math.atan2(v_rw, u_rw))
    q = 0.5 * air_density * v2
    return np.array([q * cx * loads.frontal_area, q * cy * loads.lateral_area, 0.0, 0.0, 0.0,
                     q * cn * loads.lateral_area * loads.length])
