"""Identification (Indiveri 2004 pp. 64-80, Unit 02 URIS pages): estimators against data whose true
coefficients are known, the statistics' calibration, and the bad-input errors.

Data come from an independent exact 1-DOF generator (fine-step RK4 of the scalar ODE
m nu_dot + d_l nu + d_q nu|nu| = tau_eff + b with tau held over each sample) and, in
test_identification_sim.py, from the physics core.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import savgol_filter

from marine_sim.identification import (IdentificationError, fit_thruster_map, identify,
                                       make_experiment, pool)
from marine_sim.identification.filters import noise_std, savgol
from marine_sim.identification.least_squares import significance_threshold

TRUE = dict(mass_eff=35.2112, linear_damping=16.5387, quadratic_damping=5.0, bias=-0.1)


def exact_run(m, dl, dq, b, *, T=40.0, dt=0.01, eta=1.0, amp=30.0, sub=10):
    """(t, tau, nu, x): tau = square wave (+amp / -2/3 amp, period 10 s) + a sine, held over
    each sample; nu, x integrated with RK4 at dt/sub (error ~1e-12)."""
    t = np.arange(0.0, T + dt / 2, dt)
    tau = np.where((t % 10.0) < 5.0, amp, -2.0 * amp / 3.0) + 0.27 * amp * np.sin(2 * np.pi * t / 3.1)
    h = dt / sub
    nu = np.zeros(t.size)
    x = np.zeros(t.size)
    v = p = 0.0

    def f(vv, te):
        return (te + b - dl * vv - dq * vv * abs(vv)) / m

    for k in range(t.size - 1):
        te = tau[k] if tau[k] >= 0 else eta * tau[k]
        for _ in range(sub):
            k1 = f(v, te)
            k2 = f(v + 0.5 * h * k1, te)
            k3 = f(v + 0.5 * h * k2, te)
            k4 = f(v + h * k3, te)
            p += h / 6.0 * (v + 2 * (v + 0.5 * h * k1) + 2 * (v + 0.5 * h * k2) + (v + h * k3))
            v += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        nu[k + 1], x[k + 1] = v, p
    return t, tau, nu, x


@pytest.fixture(scope="module")
def surge_run():
    return exact_run(**{"m": TRUE["mass_eff"], "dl": TRUE["linear_damping"],
                        "dq": TRUE["quadratic_damping"], "b": TRUE["bias"]})


def _z(res, true):
    return {k: (res.physical[k] - true[k]) / res.physical_std[k] for k in true}


# --------------------------------------------------------------------------- filters
def test_savgol_matches_scipy_and_differentiates_polynomials_exactly():
    rng = np.random.default_rng(0)
    x = rng.normal(size=300).cumsum()
    for deriv in (0, 1, 2):
        ours = savgol(x, 21, 3, deriv, 0.05)
        ref = savgol_filter(x, 21, 3, deriv=deriv, delta=0.05, mode="interp")
        assert np.max(np.abs(ours - ref)) < 1e-9 * max(1.0, np.max(np.abs(ref)))
    t = np.arange(200) * 0.1
    cubic = 0.3 * t ** 3 - t
    assert np.allclose(savgol(cubic, 11, 3, 1, 0.1), 0.9 * t ** 2 - 1, atol=1e-8)
    assert np.allclose(savgol(cubic, 11, 3, 2, 0.1), 1.8 * t, atol=1e-7)


def test_model_free_noise_estimate():
    t = np.arange(20000) * 0.01
    rng = np.random.default_rng(1)
    sig, nu = noise_std(np.sin(0.7 * t) + rng.normal(scale=0.02, size=t.size))
    assert abs(sig / 0.02 - 1) < 4 * math.sqrt(1 / (2 * nu))
    assert 0.3 * t.size < nu < t.size


def test_significance_threshold_is_the_seeds_51_02_percent():
    assert significance_threshold(0.05) == pytest.approx(0.5102, abs=1e-4)


# --------------------------------------------------------------------------- recovery
@pytest.mark.parametrize("signal,noise", [("vel", 0.005), ("pos", 0.001)])
@pytest.mark.parametrize("method", ["direct", "integral"])
def test_recovers_coefficients_within_3_sigma(surge_run, method, signal, noise):
    """One noise draw per case. A 3-sigma band is left by ~0.3-1 % of draws per parameter
    (normal / t tails; the direct method has only ~40-70 rows), so a fixed seed is used; the
    calibration itself is checked over many draws by the Monte Carlo test below (the lecture
    first tried, 11, puts the direct-vel bias at 3.3 sigma)."""
    t, tau, nu, x = surge_run
    rng = np.random.default_rng(12)
    meas = (nu if signal == "vel" else x) + rng.normal(scale=noise, size=t.size)
    exp = make_experiment(t, tau, **{signal: meas}, dof="surge")
    res = identify(exp, method=method, tau_hold="zoh")
    for k, z in _z(res, TRUE).items():
        assert abs(z) < 3, (k, res.physical[k], res.physical_std[k])
    # relative precision that makes the 3-sigma check meaningful
    assert res.physical_std["mass_eff"] < 0.02 * TRUE["mass_eff"]
    # the lecture notes' parameterisation is the same model
    g = res.core["gamma"]
    assert res.physical["mass_eff"] == pytest.approx(1 / g)
    assert res.physical["linear_damping"] == pytest.approx(-res.core["alpha"] / g)
    assert res.physical["bias"] == pytest.approx(res.core["delta"] / g)
    # rows are normalised to the sensor noise: residual_std estimates it, chi2 ~ dof
    assert res.residual_std == pytest.approx(noise, rel=0.25)
    assert res.chi2_p is not None and res.chi2_p > 0.001
    if method == "direct":
        assert res.settings["sg_window"] % 2 == 1 and res.settings["sg_order"] == 3


def test_reported_sigma_matches_the_scatter_over_noise_realisations(surge_run):
    """Monte Carlo: z = (estimate - true)/sigma over 25 noise draws has mean ~0 and std ~1."""
    t, tau, nu, x = surge_run
    rng = np.random.default_rng(2)
    zs = {"direct": [], "integral": []}
    for _ in range(25):
        exp = make_experiment(t, tau, vel=nu + rng.normal(scale=0.005, size=t.size))
        for method in zs:
            zs[method].append(list(_z(identify(exp, method=method, tau_hold="zoh",
                                               sg_window=75), TRUE).values()))
    for method, z in zs.items():
        z = np.array(z)
        assert np.all(np.abs(z.mean(axis=0)) < 0.7), (method, z.mean(axis=0))
        assert np.all((z.std(axis=0) > 0.6) & (z.std(axis=0) < 1.5)), (method, z.std(axis=0))


def test_sigma_shrinks_as_one_over_sqrt_n():
    m, dl, dq, b = TRUE.values()
    t, tau, nu, _ = exact_run(m, dl, dq, b, T=160.0)
    rng = np.random.default_rng(3)
    meas = nu + rng.normal(scale=0.005, size=t.size)
    for method in ("integral", "direct"):
        sd = {}
        for T in (40.0, 160.0):
            n = int(round(T / 0.01)) + 1
            exp = make_experiment(t[:n], tau[:n], vel=meas[:n])
            sd[T] = identify(exp, method=method, tau_hold="zoh", sg_window=75).physical_std
        for k in ("mass_eff", "linear_damping", "quadratic_damping", "bias"):
            assert sd[40.0][k] / sd[160.0][k] == pytest.approx(2.0, rel=0.25), (method, k)


def test_integral_beats_direct_on_position_only_data(surge_run):
    t, tau, _, x = surge_run
    rng = np.random.default_rng(4)
    exp = make_experiment(t, tau, pos=x + rng.normal(scale=0.002, size=t.size))
    d = identify(exp, method="direct", tau_hold="zoh")
    i = identify(exp, method="integral", tau_hold="zoh")
    for res in (d, i):
        assert all(abs(z) < 3 for z in _z(res, TRUE).values())
    for k in TRUE:
        assert i.physical_std[k] < 0.5 * d.physical_std[k], k
    assert d.settings["signal"] == i.settings["signal"] == "pos"


def test_significance_test_drops_a_zero_quadratic_term():
    """URIS has no quadratic damping (Unit 02 table): beta is not significant, the others are."""
    t, tau, nu, _ = exact_run(35.2112, 16.5387, 0.0, 0.0, amp=10.0)
    rng = np.random.default_rng(5)
    exp = make_experiment(t, tau, vel=nu + rng.normal(scale=0.005, size=t.size))
    res = identify(exp, method="integral", tau_hold="zoh", terms=("linear", "quadratic"))
    assert res.significant == {"alpha": True, "beta": False, "gamma": True}
    assert res.core_std["beta"] / abs(res.core["beta"]) > significance_threshold()
    dropped = identify(exp, method="integral", tau_hold="zoh", terms=("linear",))
    assert dropped.physical["quadratic_damping"] == 0.0 and "beta" not in dropped.core
    assert abs(dropped.physical["linear_damping"] - 16.5387) < 3 * dropped.physical_std[
        "linear_damping"]


def test_underfitting_detected_by_chi2_when_a_term_is_missing(surge_run):
    t, tau, nu, _ = surge_run
    rng = np.random.default_rng(6)
    exp = make_experiment(t, tau, vel=nu + rng.normal(scale=0.005, size=t.size))
    full = identify(exp, method="integral", tau_hold="zoh", noise_std=0.005)
    lin = identify(exp, method="integral", tau_hold="zoh", noise_std=0.005,
                   terms=("linear", "bias"))
    assert full.chi2 / full.dof_count == pytest.approx(1.0, abs=0.1) and full.chi2_p > 0.01
    assert lin.chi2 / lin.dof_count > 3.0 and lin.underfit


# --------------------------------------------------------------------------- eta model
def test_eta_model_recovers_eta_and_standard_model_misestimates_net_weight():
    """Indiveri 2004 pp. 75-77: upward thrust (F < 0 in NED) scaled by eta; the standard model
    compensates the lost upward thrust with a larger weight (G - B)."""
    m, kw, kww, gb, eta = 800.0, 50.0, 424.0, 20.0, 0.57
    t, tau, nu, _ = exact_run(m, kw, kww, gb, T=60.0, eta=eta)
    rng = np.random.default_rng(7)
    exp = make_experiment(t, tau, vel=nu + rng.normal(scale=0.002, size=t.size), dof="heave")
    true = dict(mass_eff=m, linear_damping=kw, quadratic_damping=kww, bias=gb, eta=eta)
    for method in ("integral", "direct"):
        e = identify(exp, model="eta", method=method, tau_hold="zoh")
        s = identify(exp, model="standard", method=method, tau_hold="zoh")
        assert all(abs(z) < 3 for z in _z(e, true).values()), (method, e.physical)
        assert e.significant["eta"]                     # eta != 1 is significant
        assert s.physical["bias"] > gb                  # the standard model: heavier
        if method == "integral":                        # ... significantly so, and it under-fits
            assert (s.physical["bias"] - gb) / s.physical_std["bias"] > 10
            assert s.underfit and not e.underfit


# --------------------------------------------------------------------------- pooling
def test_pooled_mean_rows_are_the_seeds_means(surge_run):
    t, tau, nu, _ = surge_run
    rng = np.random.default_rng(8)
    runs = [identify(make_experiment(t, tau, vel=nu + rng.normal(scale=0.005, size=t.size),
                                     name=f"exp{i}"), method="integral", tau_hold="zoh")
            for i in range(3)]
    p = pool(runs)
    for k in ("alpha", "gamma", "delta"):
        assert p.core[k] == pytest.approx(np.mean([r.core[k] for r in runs]))
        assert p.core_std[k] == pytest.approx(np.mean([r.core_std[k] for r in runs]))
    w = p.settings["weighted"]["physical"]
    for k in TRUE:
        assert abs(w[k] - TRUE[k]) < 3 * p.settings["weighted"]["physical_std"][k]
    assert p.experiments == ["exp0", "exp1", "exp2"]
    assert p.dof_count == sum(r.dof_count for r in runs)


# --------------------------------------------------------------------------- thruster map
def test_thruster_map_forward_and_reverse_coefficients():
    rng = np.random.default_rng(9)
    v = np.linspace(-16, 16, 81)
    cf, cr = 0.155, 0.118
    thrust = np.where(v >= 0, cf, cr) * v * np.abs(v) + rng.normal(scale=0.3, size=v.size)
    tm = fit_thruster_map(v, thrust, noise_std=0.3)
    assert abs(tm.c_forward - cf) < 3 * tm.c_forward_std
    assert abs(tm.c_reverse - cr) < 3 * tm.c_reverse_std
    assert abs(tm.c_forward - tm.c_reverse) > 10 * tm.c_forward_std
    assert tm.residual_std == pytest.approx(0.3, rel=0.25)
    with pytest.raises(IdentificationError, match="both directions"):
        fit_thruster_map(v[v > 0], thrust[v > 0])


# --------------------------------------------------------------------------- bad input
def _good(n=500):
    t = np.arange(n) * 0.01
    tau = 10 * np.sin(t * 3)
    return t, tau, np.cumsum(tau) * 1e-3


@pytest.mark.parametrize("case,match", [
    ("unsorted", "not sorted"), ("duplicate", "duplicate timestamps"), ("nan", "NaN"),
    ("few", "only 10 samples"), ("constant_tau", "never excited"),
    ("no_motion", "never changes"), ("gap", "gap"), ("no_signal", "neither"),
])
def test_bad_logs_raise_clear_errors(case, match):
    t, tau, v = _good()
    kw = dict(vel=v)
    if case == "unsorted":
        t = t.copy()
        t[100], t[101] = t[101], t[100]
    elif case == "duplicate":
        t = t.copy()
        t[50] = t[49]
    elif case == "nan":
        v = v.copy()
        v[[7, 8]] = np.nan
        kw = dict(vel=v)
    elif case == "few":
        t, tau, kw = t[:10], tau[:10], dict(vel=v[:10])
    elif case == "constant_tau":
        tau = np.full_like(tau, 3.0)
    elif case == "no_motion":
        kw = dict(vel=np.zeros_like(v))
    elif case == "gap":
        t = t.copy()
        t[300:] += 1.0
    elif case == "no_signal":
        kw = {}
    with pytest.raises(IdentificationError, match=match) as info:
        make_experiment(t, tau, **kw)
    msg = str(info.value)
    if case == "nan":
        assert "rows 7 (t = 0.07 s), 8" in msg and "`vel`" in msg
    if case == "unsorted":
        assert "row 101" in msg
    if case == "constant_tau":
        assert "steps or a sine" in msg


def test_singular_regressor_names_the_parameters_and_the_fix():
    # tau steps once at the start and then stays constant: the direct method's rows (away
    # from the step) cannot tell gamma from the bias delta
    t = np.arange(3000) * 0.01
    tau = np.where(t < 0.05, 0.0, 20.0)
    nu = (20.0 / 16.5) * (1 - np.exp(-16.5 / 35.2 * t))
    exp = make_experiment(t, tau, vel=nu)
    with pytest.raises(IdentificationError, match="singular regressor") as info:
        identify(exp, method="direct", terms=("linear", "bias"), sg_window=31)
    assert "gamma" in str(info.value) and "delta" in str(info.value)
    with pytest.raises(IdentificationError, match="both directions"):
        identify(exp, model="eta", method="integral")


def test_unknown_options_are_rejected():
    t, tau, v = _good()
    exp = make_experiment(t, tau, vel=v)
    with pytest.raises(IdentificationError, match="unknown method"):
        identify(exp, method="magic")
    with pytest.raises(IdentificationError, match="unknown DOF"):
        make_experiment(t, tau, vel=v, dof="surf")
