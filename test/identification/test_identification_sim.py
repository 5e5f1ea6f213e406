"""Identification of the shipped vehicles' uncoupled DOFs simulated with the physics core.

Each run applies a body wrench in ONE DOF (sim.set_body_wrench: a square wave plus a sine,
held over each 10 ms sample), records nu_i with seeded white sensor noise, identifies, and
compares with the vehicle file: added mass = m_eff - M_RB[i, i], linear and quadratic damping,
bias = 0 (W = B for these vehicles).

Where the single-DOF model is exact (and so tested strictly, within 3 sigma):
* URIS and BlueROV2 Heavy, surge/sway/heave/yaw: CG at the body origin and diagonal M, D, so a
  pure force/moment in one of these DOFs excites only that DOF (the Coriolis terms of a single
  velocity component vanish: S(M nu_1) nu_1 = 0 for diagonal M); W = B, and the restoring
  moment of their CB above the CG needs roll/pitch, which stay 0.
Where it is not (not tested for recovery; the chi^2 test must flag it instead):
* roll/pitch of any vehicle: the restoring moment (z_B W sin phi, Unit 02) is a position term
  the single-DOF model lacks;
* Otter: surface hydrostatics (heave/roll/pitch restoring), CG off the origin (M_RB couples
  surge-pitch, sway-roll-yaw), cross-flow drag in sway/yaw;
* REMUS 100: CG below the origin (surge-pitch coupling through M_RB), speed-scheduled linear
  damping exp(-k U) in surge/sway, hull lift/drag and cross-flow drag.
Actuators are stripped from the file (tau is the applied wrench only; a stopped propeller's
drag would otherwise be an unmodelled force).
"""
from __future__ import annotations

import numpy as np
import pytest

from marine_sim.core.simulator import Simulator
from marine_sim.identification import IdentificationError, identify, make_experiment
from marine_sim.identification.data import dof_index
from marine_sim.identification.vehicle_writer import rigid_term
from marine_sim.vehicle.file import load_vehicle, parse_vehicle

DT, T = 0.01, 40.0


def hull_only(name, *, neutral=True):
    """The vehicle without actuators; ``neutral``: trimmed to W = B (buoyancy = weight), as the
    lecture notes' uncoupled experiments assume (Unit 02: "if neutrally buoyant, W = B")."""
    veh = load_vehicle(name)
    raw = {k: v for k, v in veh.raw.items() if k not in ("thrusters", "fins")}
    if neutral:
        hs = {k: v for k, v in raw["hydrostatics"].items()
              if k not in ("buoyancy", "displaced_volume")}
        raw["hydrostatics"] = hs             # buoyancy absent: B = W
    return parse_vehicle(raw, str(veh.source), veh.source)


def simulate_dof(veh, dof, *, speed=0.5, noise=0.005, seed=0, T=T):
    """(t, tau, nu_meas, pos_meas) of a single-DOF run of the core."""
    i = dof_index(dof)
    h = veh.hull
    dl, dq = h.linear_damping[i, i], h.quadratic_damping[i, i]
    amp = max(dl * speed + dq * speed * speed, 1e-3)   # force for ~speed at steady state
    sim = Simulator(veh, integration_step=DT / 4)
    start = np.array([0.0, 0.0, 50.0])  # deep: no free-surface effect on the buoyancy
    sim.reset(position=start)
    n = int(round(T / DT)) + 1
    t = np.arange(n) * DT
    tau = (np.where((t % 10.0) < 5.0, amp, -2.0 * amp / 3.0)
           + 0.27 * amp * np.sin(2 * np.pi * t / 3.1))
    nu = np.zeros(n)
    pos = np.zeros(n)
    wrench = np.zeros(6)
    for k in range(n):
        st = sim.state
        nu[k] = st.nu[i]
        pos[k] = st.position[i] - start[i] if i < 3 else st.euler[i - 3]
        off = np.abs(np.delete(st.nu, i))
        assert off.max() < 1e-9 or dof in ("roll", "pitch"), "the run is not uncoupled"
        wrench[i] = tau[k]
        sim.set_body_wrench(wrench)
        sim.advance(DT)
    rng = np.random.default_rng(seed)
    return (t, tau, nu + rng.normal(scale=noise, size=n),
            pos + rng.normal(scale=noise * 0.2, size=n))


CASES = [(v, d) for v in ("uris", "bluerov2_heavy") for d in ("surge", "sway", "heave", "yaw")]


@pytest.mark.parametrize("name,dof", CASES)
def test_recovers_vehicle_file_added_mass_and_damping(name, dof):
    """Heave keeps the file's own buoyancy (BlueROV2 Heavy: 0.0134 m^3 of sea water against
    13.5 kg, 2.3 N light), so its bias must be W - B; the other DOFs run trimmed (W = B)."""
    veh = hull_only(name, neutral=(dof != "heave"))
    i = dof_index(dof)
    t, tau, nu, _ = simulate_dof(veh, dof, seed=100 + i + 10 * len(name))
    exp = make_experiment(t, tau, vel=nu, dof=dof, name=f"{name}-{dof}")
    h = veh.hull
    w, b = h.weight_and_buoyancy(9.81, 1025.0)      # the default Environment
    true = {"mass_eff": rigid_term(h, dof) + h.added_mass[i, i],
            "linear_damping": h.linear_damping[i, i],
            "quadratic_damping": h.quadratic_damping[i, i],
            "bias": (w - b) if dof == "heave" else 0.0}
    for method in ("integral", "direct"):
        res = identify(exp, method=method, tau_hold="zoh")
        for k, v in true.items():
            z = (res.physical[k] - v) / res.physical_std[k]
            assert abs(z) < 3, (method, k, res.physical[k], res.physical_std[k], v)
        assert res.physical_std["mass_eff"] < 0.05 * true["mass_eff"]
        added = res.physical["mass_eff"] - rigid_term(h, dof)
        assert abs(added - h.added_mass[i, i]) < 3 * res.physical_std["mass_eff"]
        assert not res.underfit, (method, res.chi2, res.dof_count)


def test_heave_bias_is_net_weight():
    """A URIS copy 2 N heavy: b = W - B = +2 N (NED, positive when heavy)."""
    veh = load_vehicle("uris")
    raw = {k: v for k, v in veh.raw.items() if k not in ("thrusters", "fins")}
    raw = dict(raw, hydrostatics=dict(raw["hydrostatics"],
                                      buoyancy=raw["hydrostatics"]["weight"] - 2.0))
    heavy = parse_vehicle(raw, "uris-heavy")
    t, tau, nu, _ = simulate_dof(heavy, "heave", seed=3)
    res = identify(make_experiment(t, tau, vel=nu, dof="heave"), method="integral",
                   tau_hold="zoh")
    assert abs(res.physical["bias"] - 2.0) < 3 * res.physical_std["bias"]
    assert res.significant["delta"]


def test_restoring_dof_is_flagged_as_under_fitted():
    """URIS roll has the restoring moment of its CB 3 cm above the CG (8.8 N m/rad, a spring
    the single-DOF model lacks): the result must not be a silent estimate -- either the chi^2
    test (with the known sensor noise) rejects the fit or the identification refuses."""
    veh = hull_only("uris")
    t, tau, nu, _ = simulate_dof(veh, "roll", speed=0.5, noise=0.002, seed=4)
    exp = make_experiment(t, tau, vel=nu, dof="roll")
    for method in ("integral", "direct"):
        try:
            res = identify(exp, method=method, tau_hold="zoh", noise_std=0.002)
        except IdentificationError as exc:
            assert "gamma" in str(exc)
        else:
            assert res.underfit, (method, res.chi2, res.dof_count)
