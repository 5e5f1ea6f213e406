"""Wind gusts and loads against the closed forms; the slowly varying current; the environment
section's parser."""
import math

import numpy as np
import pytest

from marine_sim.core import wind as WI
from marine_sim.core.environment import (CurrentVariation, Environment,
                                         current_variation_update, parse_environment)
from marine_sim.errors import VehicleFileError


def test_harris_spectrum_closed_form_and_realised_variance():
    u10 = 10.0
    # Harris: S(f) = 4 kappa L U10 / (2 + (L f / U10)^2)^(5/6), kappa 0.0026, L 1800 m
    for f in (0.001, 0.01, 0.1):
        x = 1800.0 * f / u10
        assert WI.harris(f, u10) == pytest.approx(4 * 0.0026 * 1800 * u10 / (2 + x * x) ** (5 / 6))
    gusts = WI.realise_gusts(WI.Wind(speed=u10, components=400, seed=2))
    f = np.geomspace(WI.GUST_BAND[0], WI.GUST_BAND[1], 200001)
    band_var = np.trapezoid(WI.harris(f, u10), f)
    # the realisation's time-average variance is sum a^2/2; close to the band's integral
    assert 0.5 * np.sum(gusts.amplitude ** 2) == pytest.approx(band_var, rel=0.03)
    t = np.arange(0.0, 2000.0, 0.5)
    u = np.array([gusts.speed(ti) for ti in t[:50]])
    assert np.all(np.isfinite(u)) and np.std(u) > 0
    assert WI.realise_gusts(WI.Wind(speed=u10, gusts=None)) is None


LOADS = WI.WindLoads(frontal_area=0.4, lateral_area=0.8, length=2.0, cx=(0.7,), cy=(0.8,),
                     cn=(0.1,))


@pytest.mark.parametrize("from_deg, heading_deg, gamma_deg", [
    (0, 0, 0), (90, 0, -90), (270, 0, 90), (45, 0, -45), (180, 0, 180), (30, 90, 60)])
def test_wind_load_closed_form(from_deg, heading_deg, gamma_deg):
    # craft at rest: V_rw = U, gamma_rw = the bearing of the wind relative to the bow (Fossen's
    # sign, wind from starboard is negative); X = 1/2 rho V^2 C_X A_F with C_X = -c_x cos g,
    # Y = 1/2 rho V^2 c_y sin g A_L, N = 1/2 rho V^2 c_n sin 2g A_L L
    u, rho = 8.0, 1.225
    psi = math.radians(heading_deg)
    rot = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0],
                    [0, 0, 1]])
    w = WI.wind_wrench(LOADS, rho, WI.wind_velocity_ned(u, math.radians(from_deg)), rot,
                       np.zeros(6))
    g = math.radians(gamma_deg)
    q = 0.5 * rho * u * u
    expect = [-q * 0.7 * math.cos(g) * 0.4, q * 0.8 * math.sin(g) * 0.8, 0, 0, 0,
              q * 0.1 * math.sin(2 * g) * 0.8 * 2.0]
    assert np.allclose(w, expect, atol=1e-9)


def test_wind_load_is_relative_to_the_craft_and_table_mirrors():
    rot = np.eye(3)
    # a craft running downwind at the wind's speed feels none
    w = WI.wind_wrench(LOADS, 1.225, WI.wind_velocity_ned(5.0, math.pi), rot,
                       np.array([5.0, 0, 0, 0, 0, 0]))
    assert np.allclose(w, 0.0)
    table = WI.WindLoads(0.4, 0.8, 2.0, cx=(-0.6, 0.0, 0.5), cy=(0.0, 0.9, 0.0),
                         cn=(0.0, 0.05, 0.0), angles=(0.0, math.pi / 2, math.pi))
    assert table.coefficients(math.pi / 4) == pytest.approx((-0.3, 0.45, 0.025))
    assert table.coefficients(-math.pi / 4) == pytest.approx((-0.3, -0.45, -0.025))


def test_current_variation_is_bounded_and_has_its_statistics():
    var = CurrentVariation(time_constant=50.0, speed_sigma=0.2, direction_sigma=0.3,
                           speed_limits=(0.1, 0.9))
    rng = np.random.default_rng(1)
    s, d = 0.5, 1.0
    speeds, dirs = [], []
    for _ in range(40000):
        s, d = current_variation_update(s, d, 0.5, 1.0, var, 1.0, rng)
        speeds.append(s)
        dirs.append(d)
    speeds, dirs = np.array(speeds), np.array(dirs)
    assert speeds.min() >= 0.1 and speeds.max() <= 0.9
    assert np.std(dirs) == pytest.approx(0.3, rel=0.1)
    assert np.mean(dirs) == pytest.approx(1.0, abs=0.05)
    # first-order Gauss-Markov: lag-tau autocorrelation exp(-1)
    lag = 50
    x = dirs - dirs.mean()
    assert np.dot(x[:-lag], x[lag:]) / np.dot(x, x) == pytest.approx(math.exp(-1), abs=0.06)


def test_environment_defaults_and_profile():
    env = Environment()
    assert not env.time_varying and env.waves is None and env.wind is None
    prof = Environment(current_ned=(0.5, 0, 0), current_profile=((0, 1.0), (20, 0.5)))
    assert prof.time_varying
    assert prof.profile_factor(10.0) == pytest.approx(0.75)
    assert prof.profile_factor(100.0) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="current_profile"):
        Environment(current_profile=((10, 1.0), (5, 0.5)))


def test_parse_environment_section():
    env = parse_environment({
        "water_density": 1000.0, "current": [0.2, 0.1, 0.0],
        "current_profile": [[0, 1.0], [30, 0.3]],
        "current_variation": {"time_constant": 900, "speed_sigma": 0.05,
                              "speed_limits": [0.0, 1.0]},
        "waves": {"spectrum": "jonswap", "hs": 1.0, "tp": 6.0, "direction": 0.5,
                  "spreading": 4, "directions": 5, "seed": 3},
        "wind": {"speed": 8.0, "direction": 1.0, "gusts": "harris"}}, "world.yaml")
    assert env.water_density == 1000.0 and env.current_ned == (0.2, 0.1, 0.0)
    assert env.waves.hs == 1.0 and env.waves.directions == 5 and env.waves.spreading == 4.0
    assert env.wind.speed == 8.0 and env.wind.gusts == "harris"
    assert env.current_variation.time_constant == 900.0
    with pytest.raises(VehicleFileError, match=r"environment\.waves\.hss"):
        parse_environment({"waves": {"hss": 1.0}}, "world.yaml")
    with pytest.raises(VehicleFileError, match=r"environment\.waves.*hs"):
        parse_environment({"waves": {"hs": -1.0, "tp": 5.0}}, "world.yaml")
    with pytest.raises(VehicleFileError, match=r"environment\.wind\.gusts"):
        parse_environment({"wind": {"speed": 5, "gusts": "kaimal"}}, "world.yaml")
