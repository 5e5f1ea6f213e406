"""A floating box's heave and pitch in regular waves against capytaine (BEM).

The reference (test/data/waves/capytaine_box.json) was produced by tools/capytaine_box.py
(capytaine 3.0.0): added mass, radiation damping, excitation and RAOs of a 2.0 x 1.0 x 0.4 m
box, CG at its centre of buoyancy, in following regular waves. Our box carries capytaine's
added mass and damping at each frequency (constant, as a vehicle file holds them); the
difference left is the excitation: ours is Froude-Krylov on the box with Smith's e^{-kT} plus
the added mass and damping acting on the water's motion at half draft, capytaine's the full
diffraction solution. The linear response of our equations (their matrices and the
excitation the kernel computes) is solved in the frequency domain here, and one frequency is
also run through the time-domain simulator.
"""
import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from marine_sim.core.environment import Environment
from marine_sim.core.model import surface_restoring_matrix
from marine_sim.core.simulator import Simulator
from marine_sim.core.waves import SeaState
from marine_sim.vehicle.file import parse_vehicle

DATA = Path(__file__).resolve().parents[1] / "data" / "waves" / "capytaine_box.json"
REF = json.loads(DATA.read_text())
S, H, P = 0, 1, 2        # surge, heave, pitch rows of the reference
FULL = {S: 0, H: 2, P: 4}


def box_vehicle(i):
    """The reference box as a vehicle file, with capytaine's A and B at frequency i."""
    L, B, T = (REF["box"][k] for k in ("length", "beam", "draft"))
    m = REF["mass"]
    a = np.zeros((6, 6))
    d = np.zeros((6, 6))
    ar, br = np.array(REF["added_mass"][i]), np.array(REF["radiation_damping"][i])
    for p, q in ((S, S), (H, H), (P, P), (S, P), (P, S)):
        a[FULL[p], FULL[q]] = 0.5 * (ar[p, q] + ar[q, p])
        d[FULL[p], FULL[q]] = 0.5 * (br[p, q] + br[q, p])
    # sway, roll, yaw (not excited in following seas): a box's order of magnitude
    a[1, 1], a[3, 3], a[5, 5] = m, 0.1 * m * B * B, 0.2 * m * L * L
    d[1, 1], d[3, 3], d[5, 5] = 100.0, 50.0, 50.0
    inertia = np.diag([m * (B * B + T * T) / 12, REF["inertia"][P][P] - m * (T / 2) ** 2,
                       m * (L * L + B * B) / 12])
    volume = m / REF["rho"]
    raw = {"name": "box", "type": "surface",
           "rigid_body": {"mass": m, "inertia": inertia.tolist(),
                          "center_of_gravity": [0, 0, T / 2]},
           "hydrostatics": {"waterplane_area": L * B, "gm_t": B * B / (12 * T),
                            "gm_l": REF["hydrostatic_stiffness"][P][P]
                            / (REF["rho"] * REF["g"] * volume),
                            "center_of_buoyancy": [0, 0, T / 2]},
           "added_mass": a.tolist(), "damping": {"linear": d.tolist()},
           "wave_excitation": {"box": {"length": L, "beam": B, "draft": T}}}
    return parse_vehicle(raw, "capytaine box")


def regular(omega, height=0.2):
    return Environment(waves=SeaState(hs=height, tp=2 * math.pi / omega, spectrum="regular",
                                      direction=0.0))


def our_rao(i):
    """(|X_heave|, |X_pitch|) per unit amplitude [m/m, rad/m] of our equations, linearised at
    rest: (-w^2 M - i w D + G) X = F, F the complex amplitude of the kernel's wave terms
    (e^{-i w t}, as the waves are written)."""
    omega = REF["omega"][i]
    veh = box_vehicle(i)
    env = regular(omega)
    sim = Simulator(veh, env)
    sim.reset()
    n = 64
    f_hat = np.zeros(6, dtype=complex)
    for t in np.arange(n) * (2 * math.pi / omega / n):
        sim.sea.update(t, sim._x, sim._ev, sim._current)
        terms = sim.force_terms()
        f = sum(terms[k] for k in ("waves", "damping", "current_added_mass", "restoring"))
        f_hat += 2.0 / n * f * np.exp(1j * omega * t)
    hull = veh.hull
    m = hull.mass_matrix
    g = surface_restoring_matrix(hull, env.water_density, env.gravity)
    x = np.linalg.solve(-omega ** 2 * m - 1j * omega * hull.linear_damping + g, f_hat)
    amp = 0.5 * 0.2
    return abs(x[2]) / amp, abs(x[4]) / amp


# Tolerances on |RAO| against capytaine by wavelength / box length (docs/environment.md gives
# the measured deviations): the simplified excitation holds in long waves and drifts as the
# waves shorten towards the box's pitch resonance (3.7 rad/s) and heave resonance (3.6 rad/s).
TOLERANCE = {1.0: (0.03, 0.15), 1.5: (0.03, 0.15), 2.0: (0.03, 0.15),   # lambda >= 7.7 L
             2.5: (0.10, 0.25),                                         # lambda = 4.9 L
             3.0: (0.25, 0.40)}                                         # lambda = 3.4 L


@pytest.mark.parametrize("i", range(len(REF["omega"])))
def test_box_heave_and_pitch_rao_against_capytaine(i):
    heave, pitch = our_rao(i)
    ref = REF["rao_abs"][i]
    tol_heave, tol_pitch = TOLERANCE[REF["omega"][i]]
    assert heave == pytest.approx(ref[H], rel=tol_heave)
    assert pitch == pytest.approx(ref[P], rel=tol_pitch)


def test_box_time_domain_matches_the_linear_response():
    i = 2                                         # 2 rad/s: 15 m waves on a 2 m box
    omega = REF["omega"][i]
    sim = Simulator(box_vehicle(i), regular(omega))
    sim.reset()
    period = 2 * math.pi / omega
    dt = period / 40
    rows = []
    for _ in range(40 * 7):
        sim.advance(dt)
        st = sim.state
        rows.append((st.t, st.position[2], st.euler[1]))
    rows = np.array(rows)
    last = rows[rows[:, 0] > 4 * period]          # past the start-up transient
    basis = np.column_stack([np.cos(omega * last[:, 0]), np.sin(omega * last[:, 0]),
                             np.ones(len(last))])
    heave = np.hypot(*np.linalg.lstsq(basis, last[:, 1], rcond=None)[0][:2]) / 0.1
    pitch = np.hypot(*np.linalg.lstsq(basis, last[:, 2], rcond=None)[0][:2]) / 0.1
    lin_heave, lin_pitch = our_rao(i)
    assert heave == pytest.approx(lin_heave, rel=0.05)
    assert pitch == pytest.approx(lin_pitch, rel=0.05)


def test_capytaine_rerun_reproduces_the_reference():
    pytest.importorskip("capytaine")
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "capytaine_box", Path(__file__).resolve().parents[2] / "tools" / "capytaine_box.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    fresh = tool.compute()
    assert np.allclose(fresh["rao_abs"], REF["rao_abs"], rtol=1e-3)
    assert np.allclose(fresh["added_mass"], REF["added_mass"], rtol=1e-3, atol=1e-3)
