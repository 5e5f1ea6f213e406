"""Single-DOF models and their identification by the direct and the integral method.

Model of DOF i (body FRD, world NED, SI; Unit 02 "Model Identification", Indiveri 2004 p. 66/74):

    m_eff nu_dot + d_l nu + d_q nu|nu| = tau + b                       (physical form)
    nu_dot = alpha nu + beta nu|nu| + gamma tau + delta                (the lecture notes' form)

so alpha = -d_l/m_eff, beta = -d_q/m_eff, gamma = 1/m_eff, delta = b/m_eff (m_eff = rigid term
+ added mass; d_l, d_q positive magnitudes; for heave b = G - B, positive when heavy). Note the
URIS tables print alpha as a magnitude (read as nu_dot = -alpha nu + ...); here alpha
keeps the sign of the equation above, so a damped DOF has alpha < 0.

The eta model (Indiveri 2004 pp. 75-77) scales the force by eta when it is negative (for heave in
NED: pointing up, where the thruster wash hits the hull): tau_eff = tau+ + eta tau-, with
tau+ = max(tau, 0), tau- = min(tau, 0). Splitting the regressor keeps it linear:
nu_dot = alpha nu + beta nu|nu| + gamma tau+ + gamma_up tau- + delta, eta = gamma_up / gamma.

Both are fitted in the lecture notes' form (the measured kinematics is the regressand) and mapped to
the physical form with first-order (delta-method) covariance propagation.

The direct and the integral method: :mod:`marine_sim.identification.methods`; the regressor
and integration kernels they share: :mod:`marine_sim.identification.regressors`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from marine_sim.identification import filters
from marine_sim.identification.data import Experiment, dof_index
from marine_sim.identification.errors import IdentificationError
from marine_sim.identification.least_squares import LSFit, chi2_sf, f_sf, is_significant
from marine_sim.identification.methods import (HINTS, choose_window, direct_fit, gcv_window,
                                               integral_fit)
from marine_sim.identification.regressors import (cumtrapz, jump_mask, near_jumps,
                                                  simulate_velocity)

MODELS = ("standard", "eta")
METHODS = ("direct", "integral")
TERMS = ("linear", "quadratic", "bias")
TAU_HOLDS = ("linear", "zoh")
#: ``tau_hold`` values identify() accepts: a hold, or "auto" (see :func:`detect_tau_hold`)
TAU_HOLD_CHOICES = TAU_HOLDS + ("auto",)
#: auto: tau counts as step-held when at least this fraction of its one-sample changes is zero
HELD_FRACTION = 0.5
PHYSICAL = ("mass_eff", "linear_damping", "quadratic_damping", "bias")


@dataclass
class Identification:
    """The result of one method on one (or several pooled) experiment(s).

    ``core``: the notes' parameters (alpha, beta, gamma[, gamma_up], delta) with ``core_cov``;
    ``physical`` / ``physical_std``: mass_eff [kg | kg m^2], linear_damping, quadratic_damping
    (positive magnitudes), bias [N | N m][, eta]; residual_std: sqrt(J/(n - m)) of the
    whitened rows, an estimate of the sensor noise std [m/s | m | rad/s | rad];
    chi2 = J / sigma_ref^2 with dof_count = n - m (Indiveri 2004 p. 69) and chi2_p its p-value;
    significant: per core parameter, the test of Indiveri 2004 p. 70 (``eta``: eta != 1).
    """

    dof: str
    model: str
    method: str
    core: dict
    core_std: dict
    core_cov: np.ndarray
    core_names: tuple
    physical: dict
    physical_std: dict
    residual_std: float
    J: float
    chi2: float | None
    dof_count: int
    chi2_p: float | None
    sigma_ref: float | None
    sigma_ref_source: str
    significant: dict
    n_rows: int
    settings: dict = field(default_factory=dict)
    nuisance: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    residual_t: np.ndarray | None = None
    residuals: np.ndarray | None = None
    experiments: list = field(default_factory=list)

    @property
    def underfit(self) -> bool | None:
        """True when the chi^2 test rejects the model at 1 % (None without a noise reference)."""
        return None if self.chi2_p is None else self.chi2_p < 0.01


# --------------------------------------------------------------------------- helpers
def _check_options(model, method, terms, tau_hold):
    if model not in MODELS:
        raise IdentificationError(f"unknown model {model!r}; use one of {', '.join(MODELS)}")
    if method not in METHODS:
        raise IdentificationError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
    bad = [t for t in terms if t not in TERMS]
    if bad:
        raise IdentificationError(f"unknown term(s) {bad}; the optional terms are "
                                  f"{', '.join(TERMS)}")
    if tau_hold not in TAU_HOLD_CHOICES:
        raise IdentificationError(f"tau_hold must be one of {', '.join(TAU_HOLD_CHOICES)}")


def detect_tau_hold(tau: np.ndarray) -> tuple[str, str]:
    """(hold, reason): "zoh" when the logged tau is step-held, else "linear".

    A command held between samples (a controller's output, a step experiment) repeats its value
    exactly, so most one-sample changes are zero (to 1e-9 of max |tau|, i.e. rounding); a
    measured or continuously varying tau changes at almost every sample. Rule: zoh when at
    least HELD_FRACTION of the changes are zero. Interpolating a held tau linearly smears each
    step over one sample interval and biases the integral method's m_eff (by a few %).
    """
    tau = np.asarray(tau, dtype=float)
    if tau.size < 2:
        return "linear", "fewer than two samples"
    tiny = 1e-9 * max(float(np.max(np.abs(tau))), np.finfo(float).tiny)
    held = float(np.mean(np.abs(np.diff(tau)) <= tiny))
    if held >= HELD_FRACTION:
        return "zoh", (f"tau is step-held: {held:.0%} of its one-sample changes are zero "
                       f"(>= {HELD_FRACTION:.0%})")
    return "linear", (f"tau varies between samples: only {held:.0%} of its one-sample changes "
                      f"are zero (< {HELD_FRACTION:.0%})")


def choose_tau_hold(exp: Experiment, model: str, terms) -> tuple[str, str]:
    """(hold, reason) for ``tau_hold="auto"``.

    A piecewise-constant tau (:func:`detect_tau_hold`) is held. A tau that changes at most
    samples may still be a command held over each sample (a controller at the log rate), which
    the samples alone cannot tell from a continuous signal; the dynamics can: the integrated
    equation is fitted with both holds (same rows, same parameters) and the one with the
    smaller weighted residual J (the larger likelihood) is kept.
    """
    hold, reason = detect_tau_hold(exp.tau)
    if hold == "zoh":
        return hold, reason
    sig = exp.vel if exp.vel is not None else exp.pos
    try:
        window = gcv_window(sig)
        j = {h: integral_fit(exp, model, terms, h, window)[0].J for h in TAU_HOLDS}
    except IdentificationError as exc:
        return hold, f"{reason}; the hold test fit failed ({exc})"
    best = min(TAU_HOLDS, key=lambda h: j[h])
    return best, (f"{reason}; the integrated equation fits better with tau "
                  f"{'held' if best == 'zoh' else 'interpolated'} (J = {j['zoh']:.4g} held, "
                  f"{j['linear']:.4g} interpolated)")


def _core_full(core: dict) -> tuple:
    g = core["gamma"]
    return (core.get("alpha", 0.0), core.get("beta", 0.0), g, core.get("gamma_up", g),
            core.get("delta", 0.0))


def simulate(result: Identification, exp: Experiment, nu0: float | None = None,
             x0: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(nu, x) of the identified model driven by the experiment's tau from its first sample."""
    a, b, g, gu, d = _core_full(result.core)
    if nu0 is None:
        nu0 = result.nuisance.get("nu0", result.nuisance.get("v0_smoothed"))
    if nu0 is None:
        nu0 = exp.vel[0] if exp.vel is not None else 0.0
    zoh = result.settings.get("tau_hold", "linear") == "zoh"
    nu = simulate_velocity(a, b, g, gu, d, np.ascontiguousarray(exp.tau), exp.dt, float(nu0),
                           zoh)
    if x0 is None:
        x0 = result.nuisance.get("x0", exp.pos[0] if exp.pos is not None else 0.0)
    return nu, x0 + cumtrapz(nu, exp.dt)


def _physical(core: dict, cov: np.ndarray, names: tuple, model: str) -> tuple[dict, dict]:
    """m_eff = 1/gamma, d_l = -alpha/gamma, d_q = -beta/gamma, b = delta/gamma, eta =
    gamma_up/gamma with first-order covariance propagation J cov J^T."""
    val, out_names, pcov = physical_covariance(core, cov, names, model)
    std = {k: float(math.sqrt(max(pcov[i, i], 0.0))) for i, k in enumerate(out_names)}
    return val, std


def physical_covariance(core: dict, cov: np.ndarray, names: tuple, model: str) -> tuple:
    """(physical values, their names, their covariance J cov J^T) of the core parameters
    (first order; J the Jacobian of the physical form, see :func:`_physical`)."""
    g = core["gamma"]
    idx = {nm: i for i, nm in enumerate(names)}
    out_names = list(PHYSICAL) + (["eta"] if model == "eta" else [])
    jac = np.zeros((len(out_names), len(names)))
    val = {}
    gi = idx["gamma"]
    val["mass_eff"] = 1.0 / g
    jac[0, gi] = -1.0 / g ** 2
    for row, (key, src, sign) in enumerate((("linear_damping", "alpha", -1.0),
                                            ("quadratic_damping", "beta", -1.0),
                                            ("bias", "delta", 1.0)), start=1):
        if src in idx:
            val[key] = sign * core[src] / g
            jac[row, idx[src]] = sign / g
            jac[row, gi] = -sign * core[src] / g ** 2
        else:
            val[key] = 0.0
    if model == "eta":
        val["eta"] = core["gamma_up"] / g
        jac[4, idx["gamma_up"]] = 1.0 / g
        jac[4, gi] = -core["gamma_up"] / g ** 2
    return val, out_names, jac @ cov @ jac.T


def _finish(fit: LSFit, exp_name: str, dof: str, model: str, method: str, n_core: int,
            sigma_ref: float | None, sigma_ref_dof: float, sigma_source: str, level: float,
            settings: dict, nuisance: dict, notes: list, residual_t) -> Identification:
    names = fit.names[:n_core]
    cov = fit.cov[:n_core, :n_core]
    core = {nm: float(fit.theta[i]) for i, nm in enumerate(names)}
    core_std = {nm: float(math.sqrt(max(cov[i, i], 0.0))) for i, nm in enumerate(names)}
    if not core["gamma"] > 0:
        raise IdentificationError(
            f"{exp_name}: the estimated gamma = 1/m_eff is {core['gamma']:.4g} (not positive): "
            f"the {dof} response does not follow the force; check the sign convention of tau "
            "and vel/pos (NED/FRD), that the right DOF was logged, and that tau was excited "
            "enough above the noise")
    phys, phys_std = _physical(core, cov, names, model)
    sig = {nm: is_significant(core[nm], core_std[nm], level) for nm in names}
    if model == "eta":
        sig["eta"] = is_significant(phys["eta"] - 1.0, phys_std["eta"], level)
    chi2 = chi2_p = None
    if sigma_ref is not None and sigma_ref > 0 and math.isfinite(sigma_ref):
        chi2 = fit.J / sigma_ref ** 2
        if sigma_source == "given":
            chi2_p = chi2_sf(chi2, fit.dof)
        elif sigma_ref_dof > 0:
            chi2_p = f_sf(chi2 / fit.dof, fit.dof, sigma_ref_dof)
    return Identification(
        dof=dof, model=model, method=method, core=core, core_std=core_std, core_cov=cov,
        core_names=names, physical=phys, physical_std=phys_std,
        residual_std=math.sqrt(fit.residual_var), J=fit.J, chi2=chi2, dof_count=fit.dof,
        chi2_p=chi2_p, sigma_ref=sigma_ref, sigma_ref_source=sigma_source, significant=sig,
        n_rows=fit.n, settings=settings, nuisance=nuisance, notes=notes,
        residual_t=residual_t, residuals=fit.residuals)


# --------------------------------------------------------------------------- entry point
def identify(exp: Experiment, *, model: str = "standard", method: str = "direct",
             terms=TERMS, sg_window: int | None = None, sg_order: int = 3,
             noise_std: float | None = None, tau_hold: str = "auto",
             level: float = 0.05) -> Identification:
    """Identify the single-DOF model of ``exp`` (see the module docstring).

    ``terms``: optional terms kept (linear, quadratic, bias); ``sg_window`` [samples, odd] and
    ``sg_order`` of the direct method's Savitzky-Golay filter (None: the window whose estimate,
    simulated, best reproduces the measured signal); ``noise_std``: the sensor noise std of the
    logged signal (vel, or pos when there is no vel) for the chi^2 test; None estimates it
    model-free from the signal (then the test is an F test); ``tau_hold``: how tau acts between
    samples (linear | zoh | auto: :func:`choose_tau_hold`; the hold used is in
    ``settings['tau_hold']``, "auto" or "given" in ``settings['tau_hold_choice']`` and the
    reason in the notes); ``level``: significance level of the parameter test.
    """
    terms = tuple(terms)
    _check_options(model, method, terms, tau_hold)
    dof_index(exp.dof)
    notes = list(exp.notes)
    choice = "auto" if tau_hold == "auto" else "given"
    if tau_hold == "auto":
        tau_hold, reason = choose_tau_hold(exp, model, terms)
        notes.append(f"tau between samples: {tau_hold} (auto: {reason})")
    sig = exp.vel if exp.vel is not None else exp.pos
    jumps = jump_mask(exp.tau)
    if noise_std is not None:
        if not (noise_std > 0 and math.isfinite(noise_std)):
            raise IdentificationError(f"noise std must be > 0, got {noise_std}")
        sigma_ref, ref_dof, source = float(noise_std), math.inf, "given"
    else:
        sigma_ref, ref_dof = filters.noise_std(sig, mask=~near_jumps(exp.n, jumps, 5))
        source = "estimated"
        if not sigma_ref > 0:
            sigma_ref = None
            notes.append("the logged signal looks noise-free: no chi^2 test")
    if model == "eta":
        if not (np.any(exp.tau > 0) and np.any(exp.tau < 0)):
            raise IdentificationError(f"{exp.name}: singular regressor: {HINTS['gamma_up']}")
    if method == "direct":
        tried = None
        if sg_window is None:
            sg_window, tried = choose_window(exp, model, terms, sg_order, tau_hold,
                                              sigma_ref, ref_dof, source)
        fit, rt, settings, nu0 = direct_fit(exp, model, terms, int(sg_window), sg_order,
                                             tau_hold)
        if tried is not None:
            settings["sg_window_chosen_from"] = [c[0] for c in tried]
        n_core = fit.m
        nuisance = {"v0_smoothed": nu0}
    else:
        fit, settings, nuisance, n_core = integral_fit(exp, model, terms, tau_hold,
                                                        gcv_window(sig))
        rt = exp.t
    settings["tau_hold_choice"] = choice
    res = _finish(fit, exp.name, exp.dof, model, method, n_core, sigma_ref, ref_dof, source,
                  level, settings, nuisance, notes, rt)
    res.experiments = [exp.name]
    return res


def pool(results: list) -> Identification:
    """Pool several experiments' results of one DOF/model/method as the lecture notes' "Mean" rows.

    Values and stds are the arithmetic means over the experiments (Unit 02 tables); the
    inverse-variance weighted means, and the spread across experiments, are in
    ``settings['weighted']`` / ``settings['spread']``. J, chi2 and dof_count are summed.
    """
    from marine_sim.identification.least_squares import pooled_mean

    if not results:
        raise IdentificationError("no experiments to pool")
    first = results[0]
    for r in results[1:]:
        if (r.dof, r.model, r.method, r.core_names) != (first.dof, first.model, first.method,
                                                       first.core_names):
            raise IdentificationError("cannot pool results of different DOFs, models, methods "
                                      "or terms")
    if len(results) == 1:
        return first
    names = first.core_names
    core_p = pooled_mean(np.array([[r.core[n] for n in names] for r in results]),
                         np.array([[r.core_std[n] for n in names] for r in results]))
    pnames = list(first.physical)
    phys_p = pooled_mean(np.array([[r.physical[n] for n in pnames] for r in results]),
                         np.array([[r.physical_std[n] for n in pnames] for r in results]))
    core = {n: float(core_p["mean"][i]) for i, n in enumerate(names)}
    core_std = {n: float(core_p["mean_std"][i]) for i, n in enumerate(names)}
    phys = {n: float(phys_p["mean"][i]) for i, n in enumerate(pnames)}
    phys_std = {n: float(phys_p["mean_std"][i]) for i, n in enumerate(pnames)}
    level = 0.05
    sig = {n: is_significant(core[n], core_std[n], level) for n in names}
    if first.model == "eta":
        sig["eta"] = is_significant(phys["eta"] - 1.0, phys_std["eta"], level)
    J = sum(r.J for r in results)
    dof_count = sum(r.dof_count for r in results)
    chi2 = (sum(r.chi2 for r in results) if all(r.chi2 is not None for r in results)
            else None)
    chi2_p = None
    if chi2 is not None and all(r.sigma_ref_source == "given" for r in results):
        chi2_p = chi2_sf(chi2, dof_count)
    holds = {r.settings.get("tau_hold") for r in results}
    choices = {r.settings.get("tau_hold_choice") for r in results}
    settings = {"pooled": len(results), "weighted": {
        "core": {n: float(core_p["weighted"][i]) for i, n in enumerate(names)},
        "core_std": {n: float(core_p["weighted_std"][i]) for i, n in enumerate(names)},
        "physical": {n: float(phys_p["weighted"][i]) for i, n in enumerate(pnames)},
        "physical_std": {n: float(phys_p["weighted_std"][i]) for i, n in enumerate(pnames)}},
        "spread": {n: float(core_p["spread"][i]) for i, n in enumerate(names)}}
    settings["tau_hold"] = holds.pop() if len(holds) == 1 else "mixed"
    settings["tau_hold_choice"] = "auto" if "auto" in choices else "given"
    return Identification(
        dof=first.dof, model=first.model, method=first.method, core=core, core_std=core_std,
        core_cov=np.diag([core_std[n] ** 2 for n in names]), core_names=names,
        physical=phys, physical_std=phys_std,
        residual_std=math.sqrt(J / dof_count), J=J, chi2=chi2, dof_count=dof_count,
        chi2_p=chi2_p, sigma_ref=None, sigma_ref_source="pooled", significant=sig,
        n_rows=sum(r.n_rows for r in results), settings=settings, notes=[],
        experiments=[e for r in results for e in r.experiments])
