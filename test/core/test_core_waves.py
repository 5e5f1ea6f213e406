"""Wave spectra, their realisation, dispersion, Airy kinematics and the box excitation, checked
against closed forms, independent quadratures and (when installed) mhkit."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from marine_sim.core import waves as W

G = 9.81


def test_pierson_moskowitz_moments_and_peak():
    # the two-parameter PM integrates to exactly Hs^2/16 and peaks at w_p
    hs, tp = 2.5, 8.0
    w = np.linspace(0.05, 40.0, 400001)
    s = W.pierson_moskowitz(w, hs, tp)
    m0 = np.trapezoid(s, w)
    assert m0 == pytest.approx(hs * hs / 16.0, rel=1e-4)
    assert w[np.argmax(s)] == pytest.approx(2 * math.pi / tp, rel=1e-4)


def test_pierson_moskowitz_is_the_alpha_beta_form():
    # PM written the classical way, S = A w^-5 exp(-B w^-4), with B = 5/4 w_p^4 and
    # A = 5/16 Hs^2 w_p^4 (DNV-RP-C205 §3.5.5.1)
    hs, tp = 1.0, 5.0
    wp = 2 * math.pi / tp
    w = np.array([0.5, 1.0, 1.2566, 2.0, 3.0])
    a, b = 5 / 16 * hs ** 2 * wp ** 4, 1.25 * wp ** 4
    assert np.allclose(W.pierson_moskowitz(w, hs, tp), a * w ** -5 * np.exp(-b / w ** 4))


def test_jonswap_peak_enhancement_and_variance():
    hs, tp, gamma = 2.0, 7.0, 3.3
    wp = 2 * math.pi / tp
    # at the peak, S_J / S_PM = A_gamma * gamma exactly
    ratio = W.jonswap(wp, hs, tp, gamma) / W.pierson_moskowitz(wp, hs, tp)
    assert ratio == pytest.approx((1 - 0.287 * math.log(gamma)) * gamma, rel=1e-12)
    # A_gamma normalises the variance to Hs^2/16 within the ~1 % DNV states for gamma 1..7
    w = np.linspace(0.05, 30.0, 300001)
    for g in (1.0, 2.0, 3.3, 5.0):
        m0 = np.trapezoid(W.jonswap(w, hs, tp, g), w)
        assert m0 == pytest.approx(hs * hs / 16.0, rel=0.02)


MHKIT_DATA = Path(__file__).resolve().parents[1] / "data" / "waves" / "mhkit_spectra.json"


def check_against_mhkit(f, cases, pierson_moskowitz, jonswap):
    """Ours (per rad/s, times 2 pi: per Hz) against mhkit's S(f) [m^2/Hz] for each case."""
    for case, pm, js in zip(cases, pierson_moskowitz, jonswap):
        hs, tp, gamma = case
        ours_pm = 2 * math.pi * W.pierson_moskowitz(2 * math.pi * f, hs, tp)
        assert np.allclose(ours_pm, pm, rtol=1e-6, atol=1e-9 * hs * hs), case
        ours_j = 2 * math.pi * W.jonswap(2 * math.pi * f, hs, tp, gamma)
        # mhkit normalises its JONSWAP to Hs exactly, DNV by A_gamma = 1 - 0.287 ln gamma:
        # the two differ by that normalisation's error, ~1 % (0 for gamma = 1)
        scale = np.trapezoid(js, f) / np.trapezoid(ours_j, f)
        assert abs(scale - 1.0) < 0.03, case
        assert np.allclose(ours_j * scale, js, rtol=1e-6, atol=1e-9 * hs * hs), case


def test_spectra_against_mhkit_reference_data():
    # written by tools/mhkit_spectra.py with mhkit (its version is in the file)
    ref = json.loads(MHKIT_DATA.read_text())
    f = np.array(ref["frequencies_hz"])
    cases = [(c["hs"], c["tp"], c["gamma"]) for c in ref["cases"]]
    assert len(cases) >= 4 and {g for _, _, g in cases} >= {1.0, 3.3}
    check_against_mhkit(f, cases, [np.array(c["pierson_moskowitz"]) for c in ref["cases"]],
                        [np.array(c["jonswap"]) for c in ref["cases"]])


def test_spectra_against_mhkit_live():
    resource = pytest.importorskip("mhkit.wave.resource")
    f = np.linspace(0.05, 1.0, 96)
    cases = [(1.5, 6.0, 3.3), (2.5, 9.0, 1.0)]
    check_against_mhkit(
        f, cases,
        [np.asarray(resource.pierson_moskowitz_spectrum(f, tp, hs)).ravel()
         for hs, tp, _ in cases],
        [np.asarray(resource.jonswap_spectrum(f, tp, hs, gamma=g)).ravel()
         for hs, tp, g in cases])


def test_realisation_statistics_match_the_spectrum():
    sea = W.SeaState(hs=2.0, tp=8.0, spectrum="jonswap", gamma=3.3, components=200, seed=7)
    c = W.realise(sea)
    dt = 0.5
    t = np.arange(0.0, 5400.0, dt)
    psi = c.omega[None, :] * -t[:, None] + c.phase[None, :]
    eta = (c.amplitude[None, :] * np.cos(psi)).sum(axis=1)
    band = np.linspace(W.BAND[0], W.BAND[1], 20001) * sea.peak_frequency
    m0_band = np.trapezoid(W.spectrum(sea, band), band)
    assert np.var(eta) == pytest.approx(m0_band, rel=0.05)
    assert 4 * np.std(eta) == pytest.approx(sea.hs, rel=0.05)
    seg = 2048        # averaged Hann periodogram (Welch without overlap)
    win = np.hanning(seg)
    parts = eta[: eta.size // seg * seg].reshape(-1, seg) * win
    p = (np.abs(np.fft.rfft(parts, axis=1)) ** 2).mean(axis=0)
    f = np.fft.rfftfreq(seg, dt)
    assert 1 / f[np.argmax(p)] == pytest.approx(sea.tp, rel=0.08)
    # the same seed gives the same sea; another seed another one
    assert np.array_equal(W.realise(sea).phase, c.phase)
    other = W.realise(W.SeaState(hs=2.0, tp=8.0, components=200, seed=8))
    assert not np.array_equal(other.phase, c.phase)


def test_spreading_keeps_the_variance_and_integrates_to_one():
    th = np.linspace(-math.pi / 2, math.pi / 2, 20001)
    for n in (2.0, 4.0, 10.0):
        assert np.trapezoid(W.spreading_function(th, n), th) == pytest.approx(1.0, rel=1e-6)
    long = W.realise(W.SeaState(hs=1.0, tp=6.0, components=50, seed=1))
    short = W.realise(W.SeaState(hs=1.0, tp=6.0, components=50, directions=9, spreading=4.0,
                                 seed=1))
    assert short.amplitude.size == 450
    assert short.variance == pytest.approx(long.variance, rel=1e-9)
    assert np.max(np.abs(short.direction)) < math.pi / 2


def test_dispersion_deep_finite_and_shallow():
    w = np.array([0.3, 0.8, 1.5, 3.0])
    assert np.allclose(W.wave_number(w, math.inf, G), w * w / G)
    for h in (2.0, 10.0, 60.0):
        k = W.wave_number(w, h, G)
        assert np.allclose(w * w, G * k * np.tanh(k * h), rtol=1e-12)
    # shallow limit: c = sqrt(g h)
    k = W.wave_number(np.array([0.05]), 1.0, G)
    assert 0.05 / k[0] == pytest.approx(math.sqrt(G * 1.0), rel=1e-3)


def regular(h_wave=1.0, period=6.0, direction=0.0):
    return W.SeaState(hs=h_wave, tp=period, spectrum="regular", direction=direction)


@pytest.mark.parametrize("depth", [math.inf, 15.0])
def test_orbital_velocity_and_acceleration_closed_forms(depth):
    # Airy's regular wave H, T in depth h (z up, 0 at the mean surface; Dean & Dalrymple):
    #   u = (pi H / T) cosh(k (z + h)) / sinh(k h) cos(theta),
    #   w = (pi H / T) sinh(k (z + h)) / sinh(k h) sin(theta),  theta = k x - w t
    # (deep water: exp(k z)); accelerations du/dt = (2 pi^2 H / T^2) (...) sin(theta),
    # dw/dt = -(2 pi^2 H / T^2) (...) cos(theta).
    hw, period, direction = 1.2, 7.0, math.radians(30)
    c = W.realise(regular(hw, period, direction), depth, G)
    k, om = c.k[0], 2 * math.pi / period
    for (n, e, d, t) in [(0.0, 0.0, 0.0, 0.0), (3.0, -4.0, 2.0, 1.3), (10.0, 2.0, 8.0, 5.0)]:
        theta = k * (n * math.cos(direction) + e * math.sin(direction)) - om * t
        z = -d
        if math.isinf(depth):
            fh = fv = math.exp(k * z)
        else:
            fh = math.cosh(k * (z + depth)) / math.sinh(k * depth)
            fv = math.sinh(k * (z + depth)) / math.sinh(k * depth)
        u = math.pi * hw / period * fh * math.cos(theta)
        w_up = math.pi * hw / period * fv * math.sin(theta)
        du = 2 * math.pi ** 2 * hw / period ** 2 * fh * math.sin(theta)
        dw_up = -2 * math.pi ** 2 * hw / period ** 2 * fv * math.cos(theta)
        vel, acc = W.kinematics(c, (n, e, d), t)
        assert np.allclose(vel, [u * math.cos(direction), u * math.sin(direction), -w_up],
                           atol=1e-12)
        assert np.allclose(acc, [du * math.cos(direction), du * math.sin(direction), -dw_up],
                           atol=1e-12)
        assert W.elevation(c, n, e, t) == pytest.approx(hw / 2 * math.cos(theta), abs=1e-12)


def test_irregular_kinematics_are_incompressible_and_consistent():
    c = W.realise(W.SeaState(hs=1.0, tp=6.0, components=40, directions=5, spreading=2.0,
                             seed=3), 30.0, G)
    p, t, h = np.array([1.0, 2.0, 3.0]), 4.0, 1e-4
    grad = 0.0
    for i in range(3):
        dp = np.zeros(3)
        dp[i] = h
        grad += (W.kinematics(c, p + dp, t)[0][i] - W.kinematics(c, p - dp, t)[0][i]) / (2 * h)
    assert abs(grad) < 1e-6          # div u = 0
    dv = (W.kinematics(c, p, t + h)[0] - W.kinematics(c, p, t - h)[0]) / (2 * h)
    assert np.allclose(dv, W.kinematics(c, p, t)[1], atol=1e-6)
    # at the surface the vertical velocity is d eta/dt (NED: minus)
    deta = (W.elevation(c, 1.0, 2.0, t + h) - W.elevation(c, 1.0, 2.0, t - h)) / (2 * h)
    assert -W.kinematics(c, (1.0, 2.0, 0.0), t)[0][2] == pytest.approx(deta, abs=1e-6)


def test_box_excitation_against_quadrature_of_the_pressure():
    # Froude-Krylov on a box: rho g e^{-kT} times eta integrated over the waterplane, here by
    # a 2-D midpoint rule, for an oblique irregular sea and a yawed, displaced box
    box = W.WaveBox(length=2.0, beam=1.1, draft=0.2, center_x=-0.3)
    c = W.realise(W.SeaState(hs=0.8, tp=3.0, components=30, directions=3, spreading=2.0,
                             direction=0.4, seed=5))
    n0, e0, heading, t, rho = 3.0, -1.0, 0.7, 2.5, 1025.0
    nx, ny = 400, 200
    xs = (np.arange(nx) + 0.5) / nx * box.length - box.length / 2 + box.center_x
    ys = (np.arange(ny) + 0.5) / ny * box.beam - box.beam / 2
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    north = n0 + X * math.cos(heading) - Y * math.sin(heading)
    east = e0 + X * math.sin(heading) + Y * math.cos(heading)
    da = box.length * box.beam / (nx * ny)
    pz = np.zeros_like(X)
    for a, k, th, ph, om in zip(c.amplitude, c.k, c.direction, c.phase, c.omega):
        pz += rho * G * a * math.exp(-k * box.draft) * np.cos(
            k * (north * math.cos(th) + east * math.sin(th)) - om * t + ph)
    expect = np.array([0, 0, -pz.sum() * da, -(Y * pz).sum() * da, (X * pz).sum() * da, 0])
    got = W.box_excitation(c, box, rho, G, n0, e0, heading, t)
    assert np.allclose(got, expect, rtol=1e-4, atol=1e-3 * np.max(np.abs(expect)))


def test_force_rao_interpolates_and_wraps():
    freqs = np.array([0.5, 1.0, 2.0])
    heads = np.array([0.0, math.pi / 2, math.pi, 3 * math.pi / 2])
    amp = np.zeros((6, 4, 3))
    phase = np.zeros((6, 4, 3))
    amp[2] = 1000.0 + 100.0 * np.arange(4)[:, None]     # heave |X| by heading
    phase[2] = 0.25
    rao = W.ForceRao(freqs, heads, amp, phase)
    sea = regular(2.0, 2 * math.pi / 1.0, direction=7 * math.pi / 4 + 0.3)
    c = W.realise(sea)
    # heading 0.3: relative direction 7 pi/4, halfway between the last heading and 2 pi
    f = W.rao_excitation(c, rao, 0.0, 0.0, 0.3, 0.0, {})
    x = 0.5 * (1300.0 + 1000.0)
    assert f[2] == pytest.approx(1.0 * x * math.cos(0.25), rel=1e-9)
    assert np.allclose(np.delete(f, 2), 0.0)


def test_sea_state_validation():
    with pytest.raises(ValueError, match="spectrum"):
        W.SeaState(hs=1.0, tp=5.0, spectrum="bretschneider")
    with pytest.raises(ValueError, match="hs"):
        W.SeaState(hs=0.0, tp=5.0)
    with pytest.raises(ValueError, match="spreading"):
        W.SeaState(hs=1.0, tp=5.0, directions=5)


@pytest.mark.parametrize("depth", [math.inf, 12.0])
def test_fast_path_equals_the_numpy_functions(depth):
    c = W.realise(W.SeaState(hs=1.0, tp=4.0, components=40, directions=3, spreading=2.0,
                             direction=0.5, seed=9), depth, G)
    box = W.WaveBox(length=2.0, beam=0.4, draft=0.2, center_x=-0.2)
    out = np.zeros(16)
    for (n, e, d, t, heading) in [(0.0, 0.0, 0.0, 0.0, 0.0), (3.0, -2.0, 1.5, 7.3, 2.0),
                                  (-5.0, 1.0, -0.3, 2.0, -1.0)]:
        W.sea_at_fast(c.amplitude, c.omega, c.k, c.direction, c.phase, c.depth, n, e, d, t,
                      heading, np.array([box.length, box.beam, box.draft, box.center_x]),
                      1025.0 * G, out)
        vel, acc = W.kinematics(c, (n, e, d), t)
        assert np.allclose(out[0:3], vel, rtol=1e-10, atol=1e-12)
        assert np.allclose(out[3:6], acc, rtol=1e-10, atol=1e-12)
        assert out[6] == pytest.approx(W.elevation(c, n, e, t), abs=1e-12)
        assert np.allclose(out[13:16], W.convective_acceleration(c, (n, e, d), t), rtol=1e-10,
                           atol=1e-12)
        assert np.allclose(out[7:13], W.box_excitation(c, box, 1025.0, G, n, e, heading, t),
                           rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("depth", [math.inf, 12.0])
def test_convective_acceleration_is_the_gradient_of_half_the_speed_squared(depth):
    # irrotational flow: (u . grad) u = grad(|u|^2 / 2), by central differences of the velocity
    c = W.realise(W.SeaState(hs=1.5, tp=5.0, components=30, directions=3, spreading=2.0,
                             direction=0.7, seed=3), depth, G)
    for p, t in [((1.0, -2.0, 1.5), 3.1), ((-4.0, 0.5, 4.0), 11.0)]:
        h = 1e-5
        grad = np.zeros(3)
        for j in range(3):
            dp = np.zeros(3)
            dp[j] = h
            up = W.kinematics(c, np.add(p, dp), t)[0]
            dn = W.kinematics(c, np.subtract(p, dp), t)[0]
            grad[j] = (up @ up - dn @ dn) / (4.0 * h)
        assert np.allclose(W.convective_acceleration(c, p, t), grad, rtol=1e-6, atol=1e-9)
        g = W.velocity_gradient(c, p, t)
        assert np.allclose(g, g.T, atol=1e-12) and abs(np.trace(g)) < 1e-12


def test_convective_acceleration_of_a_regular_deep_wave():
    # |u| = a w e^{-kd} at every instant: (u . grad) u = (0, 0, -k a^2 w^2 e^{-2kd}) (NED, up)
    a, tp, d = 0.5, 5.0, 2.0
    c = W.realise(W.SeaState(hs=2 * a, tp=tp, spectrum="regular", direction=0.4), math.inf, G)
    w = 2 * math.pi / tp
    k = w * w / G
    for t in (0.0, 1.3, 2.9):
        conv = W.convective_acceleration(c, (3.0, 1.0, d), t)
        assert np.allclose(conv, [0.0, 0.0, -k * a * a * w * w * math.exp(-2 * k * d)],
                           atol=1e-14)
