"""PVS compatibility (``pvs_compatibility:``): each of Fossen's PythonVehicleSimulator choices
switchable on its own, checked against trajectories of PVS's published REMUS 100 and Otter
equations (test/support/pvs_reference.py, test/support/pvs_otter_reference.py, written independently of
marine_sim) and, for the choices a run without current does not exercise, against PVS's
formulas term by term."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from support import pvs_otter_reference as oref
from support import pvs_reference as ref
from marine_sim.core.environment import Environment
from marine_sim.core.simulator import Simulator
from marine_sim.errors import VehicleFileError
from marine_sim.vehicle.file import load_vehicle, parse_vehicle

H, T_END, EVERY = 0.02, 200.0, 50          # PVS's sample time; 200 s; compare once a second
ALL_ON = {"fin_lift_from_deflection": True, "fin_flow_at_origin": True,
          "cross_flow_end_strips": True, "advance_speed_over_ground": True,
          "rigid_body_coriolis_relative": True, "drag_density": 1026.0}
START = 50.0    # m: PVS's REMUS has no free surface; ours starts deep enough not to meet it


def remus(pvs=None, exact=False, rho=1026.0):
    """The shipped REMUS file with a pvs_compatibility section; ``exact``: its rounded
    coefficients replaced by PVS's formulas (to tell rounding from model differences)."""
    raw = copy.deepcopy(dict(load_vehicle("remus100").raw))
    if pvs is not None:
        raw["pvs_compatibility"] = pvs
    if exact:
        m = 4 / 3 * math.pi * ref.RHO * ref.A * ref.B ** 2
        iy = m * (ref.A ** 2 + ref.B ** 2) / 5
        raw["rigid_body"].update(mass=m, inertia=[2 / 5 * m * ref.B ** 2, iy, iy])
        raw["added_mass"] = np.diag(ref.MA).tolist()
        raw["damping"]["linear"] = ref.D_LIN.tolist()
        raw["lift_drag"]["cd0"] = ref.CD_0
        raw["fins"][1]["induced_drag"] = 1 / ref.CL_S
        prop = raw["thrusters"][0]["propeller"]
        prop["kt"] = [ref.KT_0, (ref.KT_MAX - ref.KT_0) / ref.JA_MAX]
        prop["kq"] = [ref.KQ_0, (ref.KQ_MAX - ref.KQ_0) / ref.JA_MAX]
    return parse_vehicle(raw, "remus100 (pvs test)"), Environment(water_density=rho,
                                                                   gravity=ref.G)


def run_step_input(veh, env, duration=T_END):
    """PVS's stepInput run on the simulator: positions relative to the start, every second."""
    sim = Simulator(veh, env, integration_step=H)
    sim.reset(position=(0.0, 0.0, START))
    steps = int(round(duration / H))
    out = []
    for k in range(steps + 1):
        if k % EVERY == 0:
            out.append(sim.state.position - [0.0, 0.0, START])
        if k == steps:
            break
        dr, ds, n = ref.step_input(k * H)
        sim.set_fin_commands([dr, ds])
        sim.set_thruster_commands([n], "rpm")
        sim.advance(H)
    return np.array(out)


@pytest.fixture(scope="module")
def pvs_track():
    t, eta, _ = ref.simulate(T_END, H, every=EVERY)
    return eta[:, :3]


def deviation(track, reference):
    return float(np.linalg.norm(track - reference, axis=1).max())


def test_shipped_remus_reproduces_pvs_to_millimetres(pvs_track):
    """The 5 deg rudder turn with -5 deg stern planes at 1525 rpm (PVS stepInput), 200 s."""
    assert deviation(run_step_input(*remus(ALL_ON)), pvs_track) < 0.005
    # the file's 5-6 digit coefficients are the rest: with PVS's formulas it is exact
    assert deviation(run_step_input(*remus(ALL_ON, exact=True)), pvs_track) < 1e-6


def test_the_default_model_is_not_pvs(pvs_track):
    # the shipped (physically better) model: tens of metres from PVS after 200 s (7 % in turn rate)
    assert deviation(run_step_input(*remus()), pvs_track) > 50.0


@pytest.mark.parametrize("switch", ["fin_lift_from_deflection", "fin_flow_at_origin",
                                    "cross_flow_end_strips", "advance_speed_over_ground"])
def test_each_switch_is_needed(pvs_track, switch):
    """Without any one of them PVS's track is missed by more than 0.1 m within 60 s."""
    pvs = dict(ALL_ON, **{switch: False})
    track = run_step_input(*remus(pvs, exact=True), duration=60.0)
    assert deviation(track, pvs_track[:len(track)]) > 0.1


def test_drag_density_sets_the_cross_flow_and_lift_drag_density():
    """PVS uses 1026 in crossFlowDrag and forceLiftDrag whatever the vehicle's density."""
    nu = np.array([1.2, 0.15, 0.08, 0.02, 0.03, 0.1])
    for pvs, scale in ((None, 1025.0 / 1026.0), ({"drag_density": 1026.0}, 1.0)):
        veh, env = remus(pvs, rho=1025.0)
        sim = Simulator(veh, env)
        sim.reset(position=(0, 0, START), nu=nu)
        terms = sim.force_terms()
        np.testing.assert_allclose(terms["hull_lift_drag"], scale * ref.lift_drag(nu),
                                   rtol=1e-4)
    # the cross-flow strips both ways, at PVS's 1026, with end strips as PVS
    veh, env = remus({"drag_density": 1026.0, "cross_flow_end_strips": True}, rho=1025.0)
    sim = Simulator(veh, env)
    sim.reset(position=(0, 0, START), nu=nu)
    np.testing.assert_allclose(sim.force_terms()["cross_flow_drag"], ref.cross_flow(nu),
                               rtol=1e-4)


def test_rigid_body_coriolis_relative_with_a_current():
    """PVS's REMUS: C_RB(nu_r) nu_r and M_RB nu_r_dot (a current makes them differ from
    C_RB(nu) nu and M_RB nu_dot)."""
    nu = np.array([1.5, 0.2, 0.1, 0.05, 0.04, 0.12])
    current = np.array([0.3, -0.4, 0.0])           # NED [m/s]; level at heading 0: body = NED
    veh, _ = remus({"rigid_body_coriolis_relative": True})
    env = Environment(water_density=1026.0, gravity=ref.G, current_ned=current)
    sim = Simulator(veh, env)
    sim.reset(position=(0, 0, START), nu=nu)
    terms = sim.force_terms()
    nu_r = nu - np.r_[current, 0, 0, 0]
    mrb = veh.hull.rigid_body_mass
    np.testing.assert_allclose(terms["coriolis_rigid_body"], -ref.coriolis(mrb, nu_r) @ nu_r,
                               rtol=1e-12, atol=1e-12)
    # -M (omega x v_c, 0): the current's rate seen from the rotating body, rigid and added
    wxv = np.r_[np.cross(nu[3:], current), 0, 0, 0]
    np.testing.assert_allclose(terms["current_added_mass"],
                               -(mrb + veh.hull.added_mass) @ wxv, rtol=1e-12, atol=1e-12)
    default, _ = remus()
    sim = Simulator(default, env)
    sim.reset(position=(0, 0, START), nu=nu)
    np.testing.assert_allclose(sim.force_terms()["coriolis_rigid_body"],
                               -ref.coriolis(mrb, nu) @ nu, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("section, key, text", [
    ({"fin_lift": True}, "pvs_compatibility.fin_lift", "did you mean"),
    ({"cross_flow_end_strips": "yes"}, "pvs_compatibility.cross_flow_end_strips",
     "true or false"),
    ({"drag_density": -1}, "pvs_compatibility.drag_density", "> 0"),
])
def test_bad_section_names_the_key(section, key, text):
    with pytest.raises(VehicleFileError) as err:
        remus(section)
    assert err.value.key == key and text in str(err.value)


def test_a_part_that_contradicts_the_section_is_an_error():
    raw = copy.deepcopy(dict(load_vehicle("remus100").raw))
    raw["fins"][0]["lift_angle"] = "effective"
    raw["pvs_compatibility"] = {"fin_lift_from_deflection": True}
    with pytest.raises(VehicleFileError) as err:
        parse_vehicle(raw, "remus100 (pvs test)")
    assert err.value.key == "fins[0].lift_angle" and "remove one" in str(err.value)
    # the file itself is not modified by the section
    assert "flow_at" not in raw["fins"][1] and raw["fins"][1].get("lift_angle") is None


def test_advance_speed_over_ground_is_the_speed_magnitude():
    """PVS: Va = 0.944 U with U = |(u, v, w)| over ground (not the water speed along the
    shaft); the state's reported thrust and the inverse chain use the same Va."""
    nu = np.array([1.4, 0.3, -0.2, 0.0, 0.02, 0.1])
    current = np.array([0.2, 0.1, 0.0])
    env = Environment(water_density=1026.0, gravity=ref.G, current_ned=current)
    for pvs, va in (({"advance_speed_over_ground": True}, 0.944 * np.linalg.norm(nu[:3])),
                    (None, 0.944 * (nu[0] - current[0]))):
        veh, _ = remus(pvs)
        sim = Simulator(veh, env)
        sim.reset(position=(0, 0, START), nu=nu, actuator_state=[20.0, 0.0, 0.0])
        assert sim.advance_speeds()[0] == pytest.approx(va, rel=1e-12)
        n = 20.0           # rev/s; PVS: rho D^4 (KT_0 n^2 + slope (Va / D) n), (1 - t) on the hull
        x_prop = ref.RHO * ref.D_PROP ** 4 * (0.4566 * n * n - 0.41737 * va / ref.D_PROP * n)
        sim.set_thruster_commands([60.0 * n], "rpm")
        assert sim.state.thrust[0] == pytest.approx((1 - ref.T_PROP) * x_prop, rel=1e-9)


# ----------------------------------------------------------------------------- Otter
OTTER_ON = {"drag_density": 1026.0, "cross_flow_end_strips": True,
            "restoring_angles_linear": True,
            "payload": {"mass": oref.M_P, "position": oref.R_P.tolist()}}


def otter(pvs=None, exact=False):
    """The shipped Otter with PVS's mass properties (its inertia formula counts the payload
    differently from the shipped file's combined inertia: data, not a switch), a
    pvs_compatibility section, and, with ``exact``, PVS's unrounded coefficients."""
    raw = copy.deepcopy(dict(load_vehicle("otter").raw))
    p = oref.P
    raw["rigid_body"] = {"mass": p["m_tot"], "inertia": p["ig"].tolist(),
                         "center_of_gravity": p["rg"].tolist()}
    if pvs is not None:
        raw["pvs_compatibility"] = pvs
    if exact:
        raw["hydrostatics"] = {"waterplane_area": 2 * p["aw"], "gm_t": p["gm_t"],
                               "gm_l": p["gm_l"], "center_of_flotation_x": oref.LCF}
        raw["added_mass"] = np.diag(p["ma"]).tolist()
        raw["damping"] = {"linear": p["d"].tolist(), "quadratic": [0, 0, 0, 0, 0, 10 * p["d"][5]]}
        raw["cross_flow_drag"] = {"length": oref.L, "draft": p["draft"], "beam": oref.B_PONT}
        for t in raw["thrusters"]:
            t["propeller"] = {"thrust_coefficient": [oref.K_POS * 4 * math.pi ** 2,
                                                     oref.K_NEG * 4 * math.pi ** 2],
                              "reference_density": oref.RHO}
            t["limits"] = {"speed": [oref.N_MAX / (2 * math.pi), -oref.N_MIN / (2 * math.pi)]}
    return parse_vehicle(raw, "otter (pvs test)")


def run_otter(veh, duration=T_END):
    sim = Simulator(veh, Environment(water_density=oref.RHO, gravity=oref.G),
                    integration_step=H)
    sim.reset()
    steps = int(round(duration / H))
    out = []
    for k in range(steps + 1):
        if k % EVERY == 0:
            out.append(sim.state.position.copy())
        if k == steps:
            break
        sim.set_thruster_commands(oref.step_input(k * H) * 60 / (2 * math.pi), "rpm")
        sim.advance(H)
    return np.array(out)


@pytest.fixture(scope="module")
def otter_track():
    t, eta, _ = oref.simulate(T_END, H, every=EVERY)
    return eta[:, :3]


def test_otter_reproduces_pvs_to_millimetres(otter_track):
    """Two turns and a port astern manoeuvre (shaft speeds 90/70, 60/90, -30/50 rad/s)."""
    assert deviation(run_otter(otter(OTTER_ON)), otter_track) < 0.01
    assert deviation(run_otter(otter(OTTER_ON, exact=True)), otter_track) < 1e-6
    # the shipped model: no payload creep or trim, sin(angle) restoring, one density
    assert deviation(run_otter(otter()), otter_track) > 1.0


@pytest.mark.parametrize("switch", ["restoring_angles_linear", "payload",
                                    "cross_flow_end_strips", "drag_density"])
def test_each_otter_switch_is_needed(otter_track, switch):
    """Each moves the track far beyond the exact run's 1e-9 m (the linear restoring least:
    the angles stay small: 4.6 mm in 200 s)."""
    pvs = {k: v for k, v in OTTER_ON.items() if k != switch}
    assert deviation(run_otter(otter(pvs, exact=True)), otter_track) > 1e-4


def test_payload_key_is_validated():
    with pytest.raises(VehicleFileError) as err:
        otter({"payload": {"position": [0, 0, 0]}})
    assert err.value.key == "pvs_compatibility.payload.mass"
    with pytest.raises(VehicleFileError) as err:
        otter({"payload": {"mass": 25.0, "position": [0, 0]}})
    assert err.value.key == "pvs_compatibility.payload.position"
