"""ROMEO (Indiveri 2004 pp. 63-78, docs/sources.md): the file's SEED figures and stated
approximations recomputed from their formulas, the upward thrust loss in the full simulator
against the steady-state closed form, and the lecture's heave identification reproduced
(examples/romeo_heave.py): the eta model recovers k_w, k_w|w| and eta within the lecture's sigma,
and the standard model is biased the way the lecture reports."""
from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from marine_sim.actuators import inverse
from marine_sim.core.simulator import Simulator
from marine_sim.vehicle.file import load_vehicle

ROOT = Path(__file__).resolve().parents[2]
RHO = 1025.0
L, W, H = 1.3, 0.9, 1.0          # the lecture's length, width, height [m]
ETA_UP = 0.57                    # the lecture's eta model (p. 76)


@pytest.fixture(scope="module")
def romeo():
    return load_vehicle("romeo")


def heave_example():
    spec = importlib.util.spec_from_file_location("romeo_heave",
                                                  ROOT / "examples" / "romeo_heave.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_seed_figures(romeo):
    h, act = romeo.hull, romeo.actuators
    assert h.mass == 450.0 and h.height == H
    assert (h.linear_damping[2, 2], h.quadratic_damping[2, 2]) == (50.0, 424.0)
    assert act.n_thrusters == 8 and act.rank == 6          # over-actuated
    b = act.configuration_matrix
    for t, col in zip(act.thrusters, b.T):
        vertical = abs(t.direction[2]) > 0.99
        assert t.efficiency == ((1.0, ETA_UP) if vertical else (1.0, 1.0)), t.name
        assert t.motor.model == "static"                    # tau = C_t V|V| (p. 71)
    assert romeo.sensor_config.get("depth", "rate") == 10.0


def test_inertia_is_the_solid_box(romeo):
    m = 450.0
    np.testing.assert_allclose(np.diag(romeo.hull.inertia),
                               [m / 12 * (W**2 + H**2), m / 12 * (L**2 + H**2),
                                m / 12 * (L**2 + W**2)], rtol=1e-6)


def test_added_mass_is_lambs_inscribed_ellipsoid(romeo):
    quad = pytest.importorskip("scipy.integrate").quad
    a, b, c = L / 2, W / 2, H / 2
    vol = 4 / 3 * math.pi * a * b * c

    def coef(s2):
        d = lambda lam: math.sqrt((a * a + lam) * (b * b + lam) * (c * c + lam))  # noqa: E731
        return a * b * c * quad(lambda lam: 1 / ((s2 + lam) * d(lam)), 0, math.inf)[0]
    a0, b0, g0 = coef(a * a), coef(b * b), coef(c * c)
    assert a0 + b0 + g0 == pytest.approx(2.0, rel=1e-9)

    def rot(p2, q2, cp, cq):          # Lamb §373, rotation about the third axis
        return RHO * vol / 5 * (p2 - q2) ** 2 * (cq - cp) / (2 * (p2 - q2) + (p2 + q2) * (cp - cq))
    expected = [a0 / (2 - a0) * RHO * vol, b0 / (2 - b0) * RHO * vol, g0 / (2 - g0) * RHO * vol,
                rot(b * b, c * c, b0, g0), rot(c * c, a * a, g0, a0), rot(a * a, b * b, a0, b0)]
    np.testing.assert_allclose(np.diag(romeo.hull.added_mass), expected, rtol=2e-3)


def test_damping_is_the_heave_drag_per_projected_area(romeo):
    h = romeo.hull
    cl, cq = 50.0 / (L * W), 424.0 / (L * W)      # per m^2 of the top view
    lin = [cl * W * H, cl * L * H, 50.0, cl * L * (W**3 + H**3) / 12,
           cl * W * (L**3 + H**3) / 12, cl * H * (L**3 + W**3) / 12]
    qua = [cq * W * H, cq * L * H, 424.0, cq * L * (W**4 + H**4) / 32,
           cq * W * (L**4 + H**4) / 32, cq * H * (L**4 + W**4) / 32]
    np.testing.assert_allclose(np.diag(h.linear_damping), lin, rtol=2e-3)
    np.testing.assert_allclose(np.diag(h.quadratic_damping), qua, rtol=2e-3)


@pytest.mark.parametrize("volts, eta", [(15.0, 1.0), (-15.0, ETA_UP)])
def test_steady_heave_speed_sees_the_upward_loss(romeo, volts, eta):
    """Four vertical thrusters at +-V (W = B): k_w w + k_w|w| w|w| = eta 4 C_t V|V| at steady
    state, in heave only."""
    sim = Simulator(romeo, integration_step=2e-3)
    sim.reset(position=(0.0, 0.0, 200.0))
    cmd = np.zeros(8)
    cmd[:4] = volts
    sim.set_thruster_commands(cmd, "voltage")
    sim.advance(40.0)
    f = eta * 4 * 0.26 * volts * abs(volts)
    w = math.copysign((-50.0 + math.sqrt(50.0**2 + 4 * 424.0 * abs(f))) / (2 * 424.0), f)
    nu = sim.state.nu
    assert nu[2] == pytest.approx(w, rel=1e-6)
    assert np.abs(np.delete(nu, 2)).max() < 1e-9
    # the steady-state chain gives the same force: eta x the nominal C_t V|V|
    delivered = sum(inverse.steady_output(romeo.actuators, i, volts, "voltage")[0]
                    for i in range(4))
    assert delivered == pytest.approx(f, rel=1e-12)     # the file's steady state knows eta
    assert delivered / (4 * 0.26 * volts * abs(volts)) == pytest.approx(eta)


def test_no_input_no_motion(romeo):
    sim = Simulator(romeo)
    sim.reset(position=(0.0, 0.0, 50.0))
    sim.advance(10.0)
    assert np.abs(sim.state.nu).max() < 1e-9
    assert sim.state.position == pytest.approx([0.0, 0.0, 50.0], abs=1e-9)


@pytest.fixture(scope="module")
def heave():
    return heave_example().run(seed=0)


def test_eta_model_recovers_the_file_within_the_seeds_sigma(heave):
    eta = heave["eta"]
    for key, (seed_value, sigma) in heave_example().SEED["eta"].items():
        assert abs(eta[key] - heave["truth"][key]) < sigma, (key, eta[key])
        assert heave["truth"][key] == seed_value          # the file holds the lecture's values
    # each experiment's net weight is read right by the eta model
    for row in heave["experiments"]:
        assert abs(row["eta"]["bias"] - row["net_weight"]) < 3.0, row


def test_standard_model_is_biased_as_the_seed_reports(heave):
    """Seed p. 77: the standard model overestimates the weight to compensate for the unmodelled
    upward thrust loss (every experiment), and its k_w is inflated (seed: 116 vs 50)."""
    std, eta = heave["standard"], heave["eta"]
    for row in heave["experiments"]:
        s = row["standard"]
        assert s["bias"] - row["net_weight"] > 5 * s["bias_std"], row
    assert std["linear_damping"] - eta["linear_damping"] > 3 * std["linear_damping_std"]
    # k_w|w| about right in both (seed: 403 +- 145 vs 424 +- 28)
    assert abs(std["quadratic_damping"] - 424.0) < 145.0
