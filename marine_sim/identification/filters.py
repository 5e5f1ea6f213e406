"""Savitzky-Golay smoothing and differentiation (numpy only), and a model-free noise estimate.

A Savitzky-Golay filter fits, in a sliding window of ``window`` (odd) samples, a polynomial of
degree ``order`` by least squares and returns its value or its ``deriv``-th derivative at the
window centre (the ROMEO heave velocity of Indiveri 2004 p. 73 was estimated "off line with a
Savitzky-Golay filter"). At the centre the filter is a fixed linear combination
``sum_j c_j x_{k+j}`` of the samples (:func:`savgol_coefficients`); the first and last
``window // 2`` samples use the same polynomial fitted to the first/last full window
(scipy's ``mode='interp'``). Results equal ``scipy.signal.savgol_filter(..., mode='interp')``.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.identification.errors import IdentificationError


def check_window(window: int, order: int, deriv: int, n: int) -> None:
    """Raise IdentificationError unless ``window`` is odd, > ``order`` >= ``deriv``, <= n."""
    if window % 2 != 1 or window < 3:
        raise IdentificationError(f"Savitzky-Golay window must be an odd number >= 3 of "
                                  f"samples, got {window}")
    if not (deriv <= order < window):
        raise IdentificationError(f"Savitzky-Golay needs derivative {deriv} <= order {order} "
                                  f"< window {window}")
    if window > n:
        raise IdentificationError(f"Savitzky-Golay window {window} is longer than the log "
                                  f"({n} samples); use a smaller window or a longer log")


def _fit_matrix(window: int, order: int, dt: float) -> np.ndarray:
    """P (order+1, window): polynomial coefficients a (in powers of (t - t_c)) = P @ x."""
    half = window // 2
    s = np.arange(-half, half + 1, dtype=float) * dt
    vander = s[:, None] ** np.arange(order + 1)[None, :]
    return np.linalg.pinv(vander)


def savgol_coefficients(window: int, order: int, deriv: int = 0, dt: float = 1.0) -> np.ndarray:
    """Centre-point weights c (window,) so that the estimate at k is sum_j c_j x[k - h + j].

    ``deriv``-th derivative of the local degree-``order`` least-squares polynomial, divided by
    dt**deriv, i.e. in [signal unit / s^deriv] for a step ``dt`` [s].
    """
    check_window(window, order, deriv, window)
    return _fit_matrix(window, order, dt)[deriv] * math.factorial(deriv)


def savgol(x, window: int, order: int, deriv: int = 0, dt: float = 1.0) -> np.ndarray:
    """Savitzky-Golay smoothed signal (deriv=0) or derivative (deriv>=1) of x, same length."""
    x = np.asarray(x, dtype=float)
    n = x.size
    check_window(window, order, deriv, n)
    half = window // 2
    c = savgol_coefficients(window, order, deriv, dt)
    out = np.empty(n)
    out[half:n - half] = np.convolve(x, c[::-1], mode="valid")
    p = _fit_matrix(window, order, dt)
    for start, rows in ((0, range(0, half)), (n - window, range(n - half, n))):
        poly = np.polynomial.Polynomial(p @ x[start:start + window]).deriv(deriv)
        for k in rows:
            out[k] = poly((k - start - half) * dt)
    return out


def autocorrelation(c: np.ndarray) -> np.ndarray:
    """Autocorrelation k_l = sum_j c_j c_{j+l} (l = 0..len-1) of a filter's weights."""
    c = np.asarray(c, dtype=float)
    full = np.correlate(c, c, mode="full")
    return full[c.size - 1:]


def noise_std(x, *, window: int = 7, order: int = 3, mask=None) -> tuple[float, float]:
    """Model-free estimate of the white measurement noise std of x, and its effective dof.

    The residual e = x - S x of a short Savitzky-Golay smoother S is, for a signal smooth over
    ``window`` samples, (I - S) n with n the noise, so E[e_k^2] = sigma^2 ||delta - c||^2 =
    sigma^2 (1 - c_0) (S is a projection at the centre: ||c||^2 = c_0). Samples where ``mask``
    is False (e.g. next to steps of the input, where the signal has a kink) are left out.
    Returns (sigma, nu) with nu = N k_0^2 / sum_l k_l^2 (Satterthwaite) the degrees of freedom
    of sigma^2, for the chi^2 / F test of :mod:`marine_sim.identification.least_squares`.
    """
    x = np.asarray(x, dtype=float)
    half = window // 2
    if x.size < 3 * window:
        return float("nan"), 0.0
    c = savgol_coefficients(window, order, 0)
    e = x[half:x.size - half] - np.convolve(x, c[::-1], mode="valid")
    if mask is not None:
        e = e[np.asarray(mask, dtype=bool)[half:x.size - half]]
    if e.size < window:
        return float("nan"), 0.0
    g = -c.copy()
    g[half] += 1.0
    k = autocorrelation(g)
    var = float(np.mean(e * e)) / k[0]
    nu = e.size * k[0] ** 2 / (k[0] ** 2 + 2.0 * float(np.sum(k[1:] ** 2)))
    return math.sqrt(max(var, 0.0)), float(nu)
