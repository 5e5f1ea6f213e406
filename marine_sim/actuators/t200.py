"""Blue Robotics T200 bollard data and the dc-motor fit used in config/bluerov2_heavy.yaml.

Data: Blue Robotics "T200-Public-Performance-Data-10-20V-September-2019" (docs/sources.md,
"T200 data"; PWM [us]; thrust [kgf], battery current [A], speed [rpm] at 12 V
and 16 V; reverse rows negative). Model fitted (:func:`fit`): ESC as an ideal buck converter
(V_motor = u V_supply, u the ESC output of the data's 1100-1900 us window, neutral 1500 us:
``DATA_ESC``; battery current |u| i), a voltage dead zone, the dc
motor R, K, b and the propeller load Q = c n|n| at steady state (kernel.steady_speed_dc).
"""
from __future__ import annotations

import numpy as np

from marine_sim.actuators.parts import Esc
from marine_sim.constants import STANDARD_GRAVITY

KGF = STANDARD_GRAVITY     # N per kgf (the data are in kgf)
# the ESC the data was taken with (Blue Robotics Basic ESC): the same ESC map as every thruster's
DATA_ESC = Esc(pwm_min=1100.0, pwm_max=1900.0, neutral=1500.0)
# pwm, 12 V: kgf, A, rpm, 16 V: kgf, A, rpm
TABLE = np.array([
    [1100, -2.90, 17.03, -2976, -4.07, 24.30, -3465],
    [1200, -1.95, 8.90, -2457, -2.71, 11.93, -2865],
    [1300, -1.02, 3.30, -1815, -1.44, 4.40, -2140],
    [1400, -0.32, 0.50, -1023, -0.48, 0.70, -1246],
    [1468, 0.00, 0.00, 0, -0.04, 0.05, -317],
    [1500, 0.00, 0.00, 0, 0.00, 0.00, 0],
    [1532, 0.00, 0.00, 0, 0.04, 0.05, 308],
    [1600, 0.39, 0.50, 1009, 0.60, 0.80, 1237],
    [1700, 1.28, 3.30, 1796, 1.82, 4.58, 2129],
    [1800, 2.46, 8.90, 2456, 3.42, 11.93, 2888],
    [1900, 3.71, 16.91, 2995, 5.25, 23.83, 3533],
])
COLUMNS = {12.0: (1, 2, 3), 16.0: (4, 5, 6)}


def bollard_coefficients(supply: float = 12.0) -> tuple[float, float]:
    """Least-squares k in T = k n|n| [N/(rev/s)^2], forward and reverse, at one supply voltage."""
    ci, _, ri = COLUMNS[supply]
    t = TABLE[:, ci] * KGF
    n = TABLE[:, ri] / 60.0
    f, r = n > 0, n < 0
    kf = float(np.sum(t[f] * n[f] ** 2) / np.sum(n[f] ** 4))
    kr = float(np.sum(-t[r] * n[r] ** 2) / np.sum(n[r] ** 4))
    return kf, kr


def model_speed_current(p, supply, pwm):
    """Steady speed [rev/s] and battery current [A] of the fitted model p = (K, R, c_f, c_r, dz, b)
    at the given supply voltage and PWM values (independent re-implementation for the fit)."""
    kk, r, cqf, cqr, dz, b = p
    u = np.array([DATA_ESC.unit(p) for p in np.asarray(pwm, dtype=float).reshape(-1)])
    n = np.zeros_like(u)
    ib = np.zeros_like(u)
    for j, uu in enumerate(u):
        v = uu * supply
        ve = v - dz if v > dz else (v + dz if v < -dz else 0.0)
        cq = cqf if ve >= 0 else cqr
        bb = 2 * np.pi * (b + kk * kk / r)
        c = kk * abs(ve) / r
        m = (-bb + np.sqrt(bb * bb + 4 * cq * c)) / (2 * cq)
        n[j] = np.sign(ve) * m
        ib[j] = abs(uu) * max((abs(ve) - kk * 2 * np.pi * m) / r, 0.0)
    return n, ib


def fit():
    """Least-squares fit (needs scipy) of (K, R, c_f, c_r, dz, b) to the rpm and current data."""
    from scipy.optimize import least_squares

    def res(p):
        out = []
        for supply, (_, ai, ri) in COLUMNS.items():
            n, ib = model_speed_current(p, supply, TABLE[:, 0])
            out += list((n * 60 - TABLE[:, ri]) / 300.0) + list((ib - TABLE[:, ai]) / 2.0)
        return np.array(out)

    p0 = [0.0127, 0.47, 9e-5, 9e-5, 1.0, 1e-6]
    sol = least_squares(res, p0, bounds=([1e-4, 0.01, 1e-6, 1e-6, 0, 0],
                                         [1, 10, 1, 1, 5, 1e-2]))
    return sol.x
