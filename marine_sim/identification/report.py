"""Presenting identification results: the JSON object of `marine-sim identify --json`, a text
report in the layout of the URIS tables of Unit 02, and the fit plot (measured vs simulated)."""
from __future__ import annotations

import math


from marine_sim.identification.data import Experiment
from marine_sim.identification.models import Identification, simulate
from marine_sim.identification.regressors import cumtrapz

CORE = ("alpha", "beta", "gamma", "delta")


def _num(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def chi2_verdict(res: Identification) -> str | None:
    """The chi^2 test's verdict at 1 % (Indiveri 2004 p. 69): "under-fitting" (the model misses
    something), "moderately good fit", or None without a p-value (no noise reference)."""
    if res.chi2_p is None:
        return None
    return "under-fitting" if res.chi2_p < 0.01 else "moderately good fit"


def to_json(res: Identification) -> dict:
    """The issue's JSON object (SI; damping as positive magnitudes; bias b of
    m_eff nu_dot + d_l nu + d_q nu|nu| = tau + b; alpha..delta of
    nu_dot = alpha nu + beta nu|nu| + gamma tau + delta, a dropped term reported as 0);
    chi2_p / chi2_verdict: the chi^2 test (null without a noise reference); tau_hold: how tau
    was taken between samples (linear | zoh | mixed when pooled), tau_hold_choice: auto | given;
    covariance: names and matrix of the physical parameters' first-order covariance (what
    `marine-sim sweep` draws correlated parameters from)."""
    out = {}
    for k in ("mass_eff", "linear_damping", "quadratic_damping", "bias"):
        out[k] = _num(res.physical[k])
        out[k + "_std"] = _num(res.physical_std.get(k, 0.0))
    for k in CORE:
        out[k] = _num(res.core.get(k, 0.0))
    out["residual_std"] = _num(res.residual_std)
    out["chi2"] = _num(res.chi2)
    out["dof_count"] = int(res.dof_count)
    out["chi2_p"] = _num(res.chi2_p)
    out["chi2_verdict"] = chi2_verdict(res)
    out["tau_hold"] = res.settings.get("tau_hold")
    out["tau_hold_choice"] = res.settings.get("tau_hold_choice")
    out["method"] = res.method
    if "sg_window" in res.settings:  # the direct method's Savitzky-Golay choice, reported
        out["sg_window"] = int(res.settings["sg_window"])
        out["sg_order"] = int(res.settings["sg_order"])
    sig = {k: bool(res.significant.get(k, False)) for k in CORE}
    if res.model == "eta":
        sig["gamma_up"] = bool(res.significant.get("gamma_up", False))
        sig["eta"] = bool(res.significant.get("eta", False))
        out["eta"] = _num(res.physical["eta"])
        out["eta_std"] = _num(res.physical_std["eta"])
    out["significant"] = sig
    from marine_sim.identification.models import physical_covariance

    _, names, pcov = physical_covariance(res.core, res.core_cov, res.core_names, res.model)
    out["covariance"] = {"names": names, "matrix": [[_num(v) for v in row] for row in pcov]}
    return out


def _fmt(v, s=None):
    if s is None:
        return f"{v:.6g}"
    return f"{v:.6g} ± {s:.2g}"


def _settings_lines(res: Identification) -> list:
    """The report lines saying how the method was run (filter window or integration, tau
    hold)."""
    lines = []
    s = res.settings
    if res.method == "direct" and "sg_window" in s:
        lines.append(f"  Savitzky-Golay window {s['sg_window']} samples ({s['sg_window_s']:.3g} s), "
                     f"order {s['sg_order']}, on {s['signal']}"
                     + (f" (chosen from {s['sg_window_chosen_from']})"
                        if "sg_window_chosen_from" in s else "")
                     + f"; one row per window, {s['rows_dropped_at_steps']} row(s) at steps "
                       "of tau dropped")
    elif res.method == "integral" and "signal" in s:
        lines.append(f"  integrated on {s['signal']} (GLS, {s['whitening_iterations']} whitening "
                     "iterations)")
    if "tau_hold" in s:
        lines.append(f"  tau between samples: {s['tau_hold']} "
                     f"({'chosen automatically' if s.get('tau_hold_choice') == 'auto' else 'given'}"
                     "; --tau-hold linear|zoh|auto)")
    return lines


def text_report(res: Identification, per_experiment: list | None = None) -> str:
    """Human-readable report: seed-style parameter table (one row per experiment, then Mean),
    the physical coefficients, fit statistics and the two tests of Indiveri 2004 pp. 69-70."""
    from marine_sim.identification.data import UNITS
    from marine_sim.identification.least_squares import significance_threshold

    f_unit, v_unit, _ = UNITS[res.dof]
    m_unit = "kg" if f_unit == "N" else "kg m^2"
    lines = [f"{res.dof}: {res.model} model, {res.method} method"]
    lines += _settings_lines(res)
    names = res.core_names
    head = "  " + "experiment".ljust(14) + "".join(n.rjust(22) for n in names) + "J".rjust(12)
    lines.append(head)
    rows = per_experiment if per_experiment else [res]
    for i, r in enumerate(rows):
        from pathlib import Path

        label = (Path(r.experiments[0]).name if r.experiments else str(i + 1))[-14:]
        lines.append("  " + label.ljust(14) + "".join(_fmt(r.core[n], r.core_std[n]).rjust(22)
                                                      for n in names) + f"{r.J:12.4g}")
    if per_experiment and len(per_experiment) > 1:
        lines.append("  " + "Mean".ljust(14) + "".join(
            _fmt(res.core[n], res.core_std[n]).rjust(22) for n in names) + f"{res.J:12.4g}")
    units = {"mass_eff": m_unit, "linear_damping": f"{f_unit}/({v_unit})",
             "quadratic_damping": f"{f_unit}/({v_unit})^2", "bias": f_unit, "eta": "-"}
    lines.append("  physical form m_eff nu_dot + d_l nu + d_q nu|nu| = tau + b:")
    for k, v in res.physical.items():
        lines.append(f"    {k:18s} {_fmt(v, res.physical_std.get(k))} {units[k]}")
    thr = significance_threshold()
    lines.append(f"  significance (Indiveri 2004 p. 70, 5 %: keep when sigma/|theta| < {thr:.2%}):")
    for n in names:
        ratio = res.core_std[n] / abs(res.core[n]) if res.core[n] else math.inf
        lines.append(f"    {n:9s} sigma/|theta| = {ratio:8.2%}  "
                     + ("significant" if res.significant[n] else "NOT significant: drop it"))
    if "eta" in res.significant:
        lines.append("    eta       " + ("differs significantly from 1" if res.significant["eta"]
                                         else "not distinguishable from 1: use the standard model"))
    lines.append(f"  residual std {res.residual_std:.4g} (an estimate of the sensor noise), "
                 f"J = {res.J:.4g}, rows {res.n_rows}, dof {res.dof_count}")
    if res.chi2 is not None:
        verdict = ("" if res.chi2_p is None else
                   f", p = {res.chi2_p:.3g}: " + ("UNDER-FITTING (the model misses something)"
                                                 if chi2_verdict(res) == "under-fitting"
                                                 else "moderately good fit"))
        ref = (f" (noise reference {res.sigma_ref:.4g}, {res.sigma_ref_source})"
               if res.sigma_ref else "")
        lines.append(f"  chi2 = {res.chi2:.4g} for {res.dof_count} dof "
                     f"(chi2/dof = {res.chi2 / res.dof_count:.3f}){ref}{verdict}")
    for note in res.notes:
        lines.append(f"  note: {note}")
    return "\n".join(lines)


def plot_fit(path, exp: Experiment, results: dict) -> None:
    """Measured vs simulated-with-the-estimate velocity and position for each method (seed
    001's URIS figures), and the residuals; fit statistics in the legends. PNG/PDF/SVG by
    the file name."""
    from marine_sim.identification import filters
    from marine_sim.identification.data import UNITS
    from marine_sim.plotting import pyplot

    plt = pyplot()
    _, v_unit, p_unit = UNITS[exp.dof]
    fig, ax = plt.subplots(3, 1, figsize=(9, 9), sharex=False)
    t = exp.t
    if exp.vel is not None:
        ax[0].plot(t, exp.vel, color="0.6", lw=0.8, label="measured velocity")
        pos_meas = exp.pos if exp.pos is not None else cumtrapz(exp.vel, exp.dt)
        pos_label = "measured position" if exp.pos is not None else "integrated measured velocity"
    else:
        w = min(31, exp.n - (1 - exp.n % 2))
        ax[0].plot(t, filters.savgol(exp.pos, w, 3, 1, exp.dt), color="0.6", lw=0.8,
                   label=f"SG velocity from position (window {w})")
        pos_meas, pos_label = exp.pos, "measured position"
    ax[1].plot(t, pos_meas - pos_meas[0], color="0.6", lw=0.8, label=pos_label)
    styles = {"direct": dict(color="C0", ls="--"), "integral": dict(color="C3", ls="-")}
    for method, res in results.items():
        nu, x = simulate(res, exp, x0=0.0)
        stats = (f"{method}: m_eff {res.physical['mass_eff']:.4g}, d_l "
                 f"{res.physical['linear_damping']:.4g}, d_q {res.physical['quadratic_damping']:.4g}"
                 + (f", eta {res.physical['eta']:.3g}" if "eta" in res.physical else ""))
        ax[0].plot(t, nu, lw=1.2, label=f"simulated, {stats}", **styles.get(method, {}))
        ax[1].plot(t, x, lw=1.2, label=f"simulated with the {method} estimate",
                   **styles.get(method, {}))
        if res.residuals is not None and res.residual_t is not None:
            chi = ("" if res.chi2 is None else f", chi2/dof {res.chi2 / res.dof_count:.3g}")
            ax[2].plot(res.residual_t, res.residuals, "o" if method == "direct" else ".",
                       ms=4 if method == "direct" else 2, zorder=3 if method == "direct" else 2,
                       color=styles.get(
                method, {}).get("color"), label=f"{method}: residual std "
                f"{res.residual_std:.3g}{chi}, {res.n_rows} rows")
    ax[0].set_ylabel(f"velocity [{v_unit}]")
    ax[1].set_ylabel(f"position - start [{p_unit}]")
    ax[2].set_ylabel(f"whitened residual [{v_unit if exp.vel is not None else p_unit}]")
    ax[2].set_xlabel("time [s]")
    ax[0].set_title(f"{exp.dof} identification: {exp.name}")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
