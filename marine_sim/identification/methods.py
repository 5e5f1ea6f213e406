"""The direct and the integral method of the single-DOF identification (model and notation:
:mod:`marine_sim.identification.models`), and the choice of their filter windows.

Direct method: nu and nu_dot from Savitzky-Golay filters (of the velocity, or of the position
when only position was logged); one regression row per SG window (rows `stride` = window
samples apart use disjoint samples, so their errors are independent and sigma^2 (H^T H)^-1 is
the right covariance); rows whose window contains a step of tau are dropped (the polynomial
cannot follow the kink of nu there). Rows are weighted by the predicted std of their error
(filter gains x the measurement noise), so J / (n - m) estimates the sensor noise variance.

Integral method: the equation integrated from the first sample, no acceleration needed:
velocity logged:  nu_k = nu_0 + alpha I[nu] + beta I[nu|nu|] + gamma I[tau] + delta t_k
position only:    x_k = x_0 + v_0' t_k + alpha I[x] + beta II[nu|nu|] + gamma II[tau] + delta t_k^2/2
(I = cumulative trapezoid from t_0; II twice; nu_0, x_0, v_0' are nuisance parameters). Its
error, n_k - I[a n]_k with a = alpha + 2 beta |nu| and n the white sensor noise, is correlated
(a random walk); the fit is therefore generalised least squares: y and H are whitened with
(I - C diag(a))^-1 (C the cumulative trapezoid matrix; a from the previous iterate, starting
from ordinary LS), after which the rows are independent with the sensor noise variance and
the lecture's formulas apply verbatim.
"""
from __future__ import annotations

import math

import numpy as np

from marine_sim.identification import filters
from marine_sim.identification.data import Experiment
from marine_sim.identification.errors import IdentificationError
from marine_sim.identification.least_squares import chi2_sf, f_sf, solve
from marine_sim.identification.regressors import (cum_hold, cumtrapz, jump_mask, near_jumps,
                                                  tau_parts, whiten)

#: what to do when a parameter's regressor is singular (the least-squares error's hint)
HINTS = {
    "alpha": "The velocity never varied independently of the force: use steps or sines of "
             "several amplitudes so the vehicle accelerates and decelerates.",
    "beta": "nu|nu| is indistinguishable from nu (speed in a narrow band or of one sign): use "
            "steps of several amplitudes in both directions, or drop the quadratic term "
            "(--drop quadratic).",
    "gamma": "The force never varied enough: use steps or sines in tau.",
    "gamma_up": "The eta model needs tests with the force in both directions (tau < 0 and "
                "tau > 0); log runs in both directions or use --model standard.",
    "delta": "The bias cannot be told from the force: include tau = 0 periods and both signs "
             "of tau, or drop the bias (--drop bias).",
    "nu0": "", "v0": "", "x0": "",
}


def _core_names(model: str, terms) -> tuple:
    names = []
    if "linear" in terms:
        names.append("alpha")
    if "quadratic" in terms:
        names.append("beta")
    names.append("gamma")
    if model == "eta":
        names.append("gamma_up")
    if "bias" in terms:
        names.append("delta")
    return tuple(names)



# --------------------------------------------------------------------------- direct method
def direct_fit(exp: Experiment, model: str, terms, window: int, order: int, tau_hold: str,
                iterations: int = 2):
    """Returns (LSFit, row times, settings, smoothed nu at the first row)."""
    dt, n = exp.dt, exp.n
    half = window // 2
    if exp.vel is not None:
        sig, dv, dy = exp.vel, 0, 1
    else:
        sig, dv, dy = exp.pos, 1, 2
    if order < dy:
        raise IdentificationError(f"Savitzky-Golay order {order} cannot give derivative {dy}; "
                                  f"use order >= {dy}")
    filters.check_window(window, order, dy, n)
    nu_s = filters.savgol(sig, window, order, dv, dt)
    y_all = filters.savgol(sig, window, order, dy, dt)
    c_v = filters.savgol_coefficients(window, order, dv, dt)
    c_y = filters.savgol_coefficients(window, order, dy, dt)
    vv, yy, vy = float(c_v @ c_v), float(c_y @ c_y), float(c_v @ c_y)
    tau = exp.tau
    if tau_hold == "zoh":  # best point value at t_k of a held input: mean over t_k +- dt/2
        tau = 0.5 * (tau + np.concatenate([tau[:1], tau[:-1]]))
    parts = [filters.savgol(p, window, order, 0, dt) for p in tau_parts(tau, model)]
    rows = np.arange(half, n - half, window)
    near = near_jumps(n, jump_mask(exp.tau), half + 1)
    keep = rows[~near[rows]]
    dropped = rows.size - keep.size
    names = _core_names(model, terms)
    cols = {"alpha": nu_s, "beta": nu_s * np.abs(nu_s), "delta": np.ones(n)}
    cols["gamma"] = parts[0]
    if model == "eta":
        cols["gamma_up"] = parts[1]
    H = np.column_stack([cols[nm][keep] for nm in names])
    y = y_all[keep]
    w = np.full(keep.size, 1.0 / math.sqrt(yy))
    fit = None
    for _ in range(iterations + 1):
        fit = solve(H * w[:, None], y * w, names, where=exp.name, hints=HINTS)
        a = fit.value("alpha") if "alpha" in names else 0.0
        b = fit.value("beta") if "beta" in names else 0.0
        ak = a + 2.0 * b * np.abs(nu_s[keep])
        g2 = yy - 2.0 * ak * vy + ak * ak * vv
        w = 1.0 / np.sqrt(np.maximum(g2, 1e-300))
    settings = {"sg_window": window, "sg_order": order, "sg_window_s": window * dt,
                "stride": window, "rows_dropped_at_steps": int(dropped),
                "signal": "vel" if exp.vel is not None else "pos", "tau_hold": tau_hold}
    return fit, exp.t[keep], settings, float(nu_s[0])


#: fewest regression rows the automatic window choice leaves (the residual variance, and so
#: every sigma, is estimated from n - m rows: with few rows z-scores are t- not normal-like)
MIN_ROWS = 50


def candidate_windows(n: int, order: int, n_params: int) -> list:
    """Odd windows from order+2 up to n / max(MIN_ROWS, 10 n_params), ~geometric."""
    lo = max(order + 2 + (order + 2 + 1) % 2, 5)
    hi = n // max(MIN_ROWS, 10 * n_params)
    if hi % 2 == 0:
        hi -= 1
    if hi < lo:
        return [lo]
    cands = sorted({int(round(v)) | 1 for v in np.geomspace(lo, hi, 10)})
    return [c for c in cands if lo <= c <= hi] or [lo]


#: agreement factor of the window choice (Lepski's rule): estimates of a window must lie
#: within LEPSKI_K sigma of every smaller window's
LEPSKI_K = 3.0


def choose_window(exp, model, terms, order, tau_hold, sigma_ref, ref_dof, source):
    """The Savitzky-Golay window of the direct method, chosen among :func:`candidate_windows`.

    Larger windows give less noisy derivatives but smooth the dynamics away (bias). Lepski's
    rule: the largest window whose estimate agrees, parameter by parameter, within
    LEPSKI_K x the smaller window's sigma with the estimates of all smaller windows, and
    whose fit passes the chi^2 under-fitting test (p >= 0.1 %) when a noise reference exists.
    Returns (window, [(window, p-value or None), ...]).
    """
    names = _core_names(model, terms)
    tried = []
    for w in candidate_windows(exp.n, order, len(names)):
        try:
            fit, _, _, _ = direct_fit(exp, model, terms, w, order, tau_hold)
        except IdentificationError:
            continue
        p = None
        if sigma_ref:
            chi2 = fit.J / sigma_ref ** 2
            p = chi2_sf(chi2, fit.dof) if source == "given" else f_sf(chi2 / fit.dof, fit.dof,
                                                                       ref_dof)
        tried.append((w, p, fit.theta[:len(names)], fit.std[:len(names)]))
    if not tried:
        raise IdentificationError(
            f"{exp.name}: no Savitzky-Golay window gave a usable direct estimate (tried "
            f"{candidate_windows(exp.n, order, len(names))}); the log is too short or too "
            "noisy for the direct method: use --method integral")
    best = tried[0]
    for j, cand in enumerate(tried):
        if cand[1] is not None and cand[1] < 0.001:
            break
        if all(np.all(np.abs(cand[2] - prev[2]) <= LEPSKI_K * prev[3]) for prev in tried[:j]):
            best = cand
        else:
            break
    return best[0], [(c[0], c[1]) for c in tried]


# --------------------------------------------------------------------------- integral method
def integral_fit(exp: Experiment, model: str, terms, tau_hold: str, smooth_window: int,
                  iterations: int = 2):
    """The integral method's fit. Returns (LSFit, settings, nuisance estimates {name: value},
    number of core parameters)."""
    dt, n, t = exp.dt, exp.n, exp.t - exp.t[0]
    names = _core_names(model, terms)
    parts = tau_parts(exp.tau, model)
    if exp.vel is not None:
        nu_s = filters.savgol(exp.vel, smooth_window, 3, 0, dt)
        cols = {"alpha": cumtrapz(exp.vel, dt), "beta": cumtrapz(nu_s * np.abs(nu_s), dt),
                "gamma": cum_hold(parts[0], dt, tau_hold), "delta": t}
        if model == "eta":
            cols["gamma_up"] = cum_hold(parts[1], dt, tau_hold)
        nuis = {"nu0": np.ones(n)}
        y = exp.vel
    else:
        nu_s = filters.savgol(exp.pos, smooth_window, 3, 1, dt)
        cols = {"alpha": cumtrapz(exp.pos, dt),
                "beta": cumtrapz(cumtrapz(nu_s * np.abs(nu_s), dt), dt),
                "gamma": cumtrapz(cum_hold(parts[0], dt, tau_hold), dt), "delta": 0.5 * t * t}
        if model == "eta":
            cols["gamma_up"] = cumtrapz(cum_hold(parts[1], dt, tau_hold), dt)
        nuis = {"v0": t, "x0": np.ones(n)}
        y = exp.pos
    all_names = names + tuple(nuis)
    H = np.column_stack([cols[nm] for nm in names] + list(nuis.values()))
    v = np.ascontiguousarray(np.column_stack([y, H]))
    a = np.zeros(n)
    fit = None
    for it in range(iterations + 1):
        z = whiten(v, a, dt) if it else v
        fit = solve(z[:, 1:], z[:, 0], all_names, where=exp.name, hints=HINTS)
        al = fit.value("alpha") if "alpha" in names else 0.0
        be = fit.value("beta") if "beta" in names else 0.0
        a = np.ascontiguousarray(al + 2.0 * be * np.abs(nu_s))
        if np.any(0.5 * dt * a >= 1.0):
            raise IdentificationError(f"{exp.name}: |alpha| dt >= 2; the log is sampled too "
                                      "slowly for the dynamics")
    nuisance = {nm: fit.value(nm) for nm in nuis}
    if "v0" in nuisance:
        # x_k = x0 + v0' t + alpha I[x] + ...: v0' = nu_0 - alpha x0
        nuisance["nu0"] = nuisance["v0"] + (fit.value("alpha") if "alpha" in names else 0.0) \
            * nuisance["x0"]
    settings = {"signal": "vel" if exp.vel is not None else "pos", "tau_hold": tau_hold,
                "smoothing_window": smooth_window, "whitening_iterations": iterations}
    return fit, settings, nuisance, len(names)


def gcv_window(x: np.ndarray, order: int = 3) -> int:
    """Smoothing window minimising generalised cross-validation RSS/N / (1 - c_0)^2."""
    best = None
    for w in candidate_windows(x.size, order, 4):
        half = w // 2
        c = filters.savgol_coefficients(w, order, 0)
        e = x[half:x.size - half] - np.convolve(x, c[::-1], mode="valid")
        score = float(np.mean(e * e)) / (1.0 - c[half]) ** 2
        if best is None or score < best[1]:
            best = (w, score)
    return best[0]
