"""``marine-sim identify --tau-hold auto``: a step-held tau is detected and
integrated as held (no m_eff bias from interpolating it linearly), the choice is reported in the
text and in --json, and the chi^2 verdict and p-value are in --json."""
import json

import numpy as np
import pytest

from marine_sim.cli.main import main
from marine_sim.identification.data import make_experiment, write_csv
from marine_sim.identification.models import detect_tau_hold

# truth of the generated logs: m nu_dot + d_l nu + d_q nu|nu| = tau (surge, SI)
M, DL, DQ = 40.0, 5.0, 20.0
DT, N, NOISE = 0.1, 600, 0.003


def _f(nu, tau):
    return (tau - DL * nu - DQ * nu * abs(nu)) / M


def _log(force, held=True, seed=0):
    """Log of tau = force(t) [N], either held over each sample interval (a command: the value
    at t_k acts on [t_k, t_k+1)) or continuous; nu integrated from rest by RK4 with 50
    substeps per sample, white noise on the logged velocity."""
    rng = np.random.default_rng(seed)
    t = DT * np.arange(N)
    nu, v, h = np.zeros(N), 0.0, DT / 50
    for k in range(N):
        nu[k] = v
        for i in range(50):
            s = t[k] + i * h
            f0, fm, f1 = ((force(t[k]),) * 3 if held else
                          (force(s), force(s + 0.5 * h), force(s + h)))
            a = _f(v, f0)
            b = _f(v + 0.5 * h * a, fm)
            c = _f(v + 0.5 * h * b, fm)
            d = _f(v + h * c, f1)
            v += h / 6.0 * (a + 2 * b + 2 * c + d)
    return t, np.array([force(x) for x in t]), nu + rng.normal(scale=NOISE, size=N)


def _held_log(seed=0, hold_s=2.0):
    """Random steps held for hold_s (a step experiment)."""
    levels = np.random.default_rng(seed).uniform(-40.0, 40.0, size=int(N * DT / hold_s) + 1)
    return _log(lambda x: levels[int(x / hold_s + 1e-9)], held=True, seed=seed)


def _steps_and_sine(x):
    return (20.0 if (x % 20.0) < 10.0 else -15.0) + 10.0 * np.sin(2 * np.pi * x / 7.3)


def _smooth(x):
    return 5.0 + 20.0 * np.sin(2 * np.pi * x / 7.3) + 10.0 * np.sin(2 * np.pi * x / 3.1)


@pytest.fixture(scope="module")
def held_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("tau_hold") / "held.csv"
    t, tau, nu = _held_log()
    write_csv(path, make_experiment(t, tau, vel=nu))
    return path


def _run(capsys, *argv):
    assert main(["identify", *map(str, argv)]) == 0
    return capsys.readouterr().out


def test_detect_tau_hold():
    t = np.arange(200) * DT
    assert detect_tau_hold(np.repeat([0.0, 5.0, -3.0, 2.0], 50))[0] == "zoh"
    assert detect_tau_hold(10.0 * np.sin(0.7 * t))[0] == "linear"
    noisy_steps = np.repeat([0.0, 5.0], 100) + np.random.default_rng(1).normal(0, 0.01, 200)
    assert detect_tau_hold(noisy_steps)[0] == "linear"   # a measured force, not a command


@pytest.mark.parametrize("held", [True, False])
def test_auto_tells_a_per_sample_command_from_a_continuous_force(tmp_path, capsys, held):
    """tau changes at every sample in both logs; only the dynamics tell the hold apart
    (a controller's steps + sine held per sample; a smooth force acting continuously)."""
    path = tmp_path / "log.csv"
    t, tau, nu = _log(_steps_and_sine if held else _smooth, held=held)
    write_csv(path, make_experiment(t, tau, vel=nu))
    assert detect_tau_hold(tau)[0] == "linear"     # not piecewise constant
    out = json.loads(_run(capsys, path, "--dof", "surge", "--method", "integral", "--json"))
    assert out["tau_hold"] == ("zoh" if held else "linear")
    assert abs(out["mass_eff"] - M) < 4 * out["mass_eff_std"]


def test_default_auto_detects_held_tau_and_removes_the_bias(held_csv, capsys):
    out = json.loads(_run(capsys, held_csv, "--dof", "surge", "--method", "integral",
                          "--json"))
    # linear interpolation of this log gives m_eff ~ 3 % high (14 sigma); held: the truth
    assert abs(out["mass_eff"] - M) < 4 * out["mass_eff_std"]
    assert out["mass_eff"] == pytest.approx(M, rel=5e-3)
    assert out["tau_hold"] == "zoh" and out["tau_hold_choice"] == "auto"


def test_text_says_which_hold_it_chose(held_csv, capsys):
    text = _run(capsys, held_csv, "--dof", "surge", "--method", "integral")
    assert "tau between samples: zoh (chosen automatically" in text
    assert "step-held" in text
    text = _run(capsys, held_csv, "--dof", "surge", "--method", "integral", "--tau-hold",
                "linear")
    assert "tau between samples: linear (given" in text


def test_json_has_chi2_verdict_and_p_value(held_csv, capsys):
    # the true noise std given: the right model passes, dropping the quadratic term under-fits
    good = json.loads(_run(capsys, held_csv, "--dof", "surge", "--method", "integral",
                           "--json", "--noise-std", NOISE))
    assert 0.01 <= good["chi2_p"] <= 1.0 and good["chi2_verdict"] == "moderately good fit"
    bad = json.loads(_run(capsys, held_csv, "--dof", "surge", "--method", "integral",
                          "--json", "--noise-std", NOISE, "--drop", "quadratic"))
    assert bad["chi2_p"] < 0.01 and bad["chi2_verdict"] == "under-fitting"
    # interpolating the held tau linearly is flagged too (the under-fitting)
    lin = json.loads(_run(capsys, held_csv, "--dof", "surge", "--method", "integral",
                          "--json", "--noise-std", NOISE, "--tau-hold", "linear"))
    assert lin["tau_hold_choice"] == "given" and lin["chi2_verdict"] == "under-fitting"
    # noise estimated from the log (F test): both methods report p and the matching verdict
    both = json.loads(_run(capsys, held_csv, "--dof", "surge", "--json"))
    for method in ("direct", "integral"):
        r = both[method]
        assert r["chi2_verdict"] == ("under-fitting" if r["chi2_p"] < 0.01
                                     else "moderately good fit")
