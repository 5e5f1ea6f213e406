"""Regressor and integration kernels of the single-DOF identification: steps of tau, the
eta model's split force, cumulative integrals of sampled signals, the GLS whitening of the
integral method and the RK4 simulation of the identified model (compiled with numba where
available; see :mod:`marine_sim.jit`).
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.jit import jit

#: relative size of a one-sample change of tau that counts as a step (and the ratio to the
#: median one-sample change it must also exceed)
JUMP_FRACTION, JUMP_RATIO = 0.02, 10.0


def jump_mask(tau: np.ndarray) -> np.ndarray:
    """Boolean (n-1,): True where tau steps between samples k and k+1 (see JUMP_FRACTION)."""
    d = np.abs(np.diff(tau))
    span = float(np.ptp(tau))
    return (d > JUMP_FRACTION * span) & (d > JUMP_RATIO * float(np.median(d)))


def near_jumps(n: int, jumps: np.ndarray, half: int) -> np.ndarray:
    """Boolean (n,): samples within ``half`` samples of a step of tau."""
    near = np.zeros(n + 1)
    for j in np.flatnonzero(jumps):
        near[max(0, j - half + 1)] += 1
        near[min(n, j + half + 1)] -= 1
    return np.cumsum(near)[:n] > 0


def tau_parts(tau: np.ndarray, model: str) -> list:
    """The input's regressor columns: [tau], or for the ``eta`` model (a thrust efficiency per
    direction) [max(tau, 0), min(tau, 0)]."""
    if model == "eta":
        return [np.maximum(tau, 0.0), np.minimum(tau, 0.0)]
    return [tau]


def cumtrapz(f: np.ndarray, dt: float) -> np.ndarray:
    """I[f]_k = integral from t_0 to t_k, trapezoid rule, I[f]_0 = 0 (uniform step dt)."""
    out = np.zeros(f.size)
    out[1:] = np.cumsum(0.5 * dt * (f[1:] + f[:-1]))
    return out


def cum_hold(f: np.ndarray, dt: float, tau_hold: str) -> np.ndarray:
    """Integral of an input sampled with ``tau_hold`` (zoh: f_k held on [t_k, t_k+1))."""
    if tau_hold == "zoh":
        out = np.zeros(f.size)
        out[1:] = np.cumsum(dt * f[:-1])
        return out
    return cumtrapz(f, dt)


@jit
def whiten(v, a, dt):  # pragma: no cover - compiled; exercised through identify()
    """z = (I - C diag(a))^-1 v column by column (C: cumulative trapezoid matrix)."""
    n, q = v.shape
    z = np.empty((n, q))
    s = np.empty(q)
    for j in range(q):
        z[0, j] = v[0, j]
        s[j] = 0.5 * dt * a[0] * z[0, j]
    for k in range(1, n):
        den = 1.0 - 0.5 * dt * a[k]
        for j in range(q):
            z[k, j] = (v[k, j] + s[j]) / den
            s[j] += dt * a[k] * z[k, j]
    return z


@jit
def simulate_velocity(alpha, beta, gamma, gamma_up, delta, tau, dt, nu0, zoh):
    """Simulate nu_dot = alpha nu + beta nu|nu| + gamma tau+ + gamma_up tau- + delta with RK4
    on the sample grid (tau linear between samples, or held when ``zoh``); returns nu (n,).
    Used for the plots and to choose the Savitzky-Golay window."""
    n = tau.size
    nu = np.empty(n)
    nu[0] = nu0
    x = nu0
    for k in range(n - 1):
        t0 = tau[k]
        t1 = tau[k] if zoh else tau[k + 1]
        tm = 0.5 * (t0 + t1)
        f0 = gamma * max(t0, 0.0) + gamma_up * min(t0, 0.0) + delta
        fm = gamma * max(tm, 0.0) + gamma_up * min(tm, 0.0) + delta
        f1 = gamma * max(t1, 0.0) + gamma_up * min(t1, 0.0) + delta
        k1 = alpha * x + beta * x * abs(x) + f0
        xa = x + 0.5 * dt * k1
        k2 = alpha * xa + beta * xa * abs(xa) + fm
        xb = x + 0.5 * dt * k2
        k3 = alpha * xb + beta * xb * abs(xb) + fm
        xc = x + dt * k3
        k4 = alpha * xc + beta * xc * abs(xc) + f1
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if not math.isfinite(x) or abs(x) > 1e12:
            for j in range(k + 1, n):
                nu[j] = math.nan
            return nu
        nu[k + 1] = x
    return nu
