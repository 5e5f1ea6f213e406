"""Physics of the core checked against analysis (closed forms, exact rotations, energy)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from marine_sim.core.reference import reference_derivative
from marine_sim.core.dynamics import TERMS, WORK_SHAPE, derivative
from marine_sim.core.environment import Environment, GaussMarkovCurrent
from marine_sim.core.kinematics import (euler_to_quaternion, quaternion_to_euler,
                                        rotation_matrix, skew, transformation_matrix)
from marine_sim.core.simulator import Simulator
from marine_sim.errors import NonFiniteStateError
from marine_sim.vehicle.file import load_vehicle
from support.vehicle_factory import make_vehicle

_URIS = load_vehicle("uris").hull                 # the file's values, not restated here
URIS_MASS_SURGE = _URIS.mass + _URIS.added_mass[0, 0]     # m + X_udot [kg]
URIS_XU = _URIS.linear_damping[0, 0]                     # X_u [N s/m]


def test_energy_conserved_without_damping_and_restoring(tmp_path):
    """Coriolis terms of both M_RB (CG off the origin, full inertia) and a full symmetric M_A do
    no work: with damping and restoring removed, 1/2 nu^T M nu stays constant."""
    rng = np.random.default_rng(3)
    a = rng.normal(size=(6, 6))
    added = 0.5 * (a @ a.T) + np.diag([5, 8, 9, 0.5, 0.7, 0.9])
    veh = make_vehicle(tmp_path, {
        "rigid_body": {"inertia": [[0.5, 0.02, -0.03], [0.02, 0.8, 0.01], [-0.03, 0.01, 0.9]],
                       "center_of_gravity": [0.05, -0.02, 0.04]},
        "hydrostatics": {"center_of_buoyancy": [0.05, -0.02, 0.04]},  # W = B at the CG: g = 0
        "added_mass": added.tolist(),
        "damping": {"linear": [0] * 6}})
    sim = Simulator(veh, integration_step=1e-3)
    sim.reset(nu=(0.8, -0.3, 0.2, 0.6, -0.4, 0.9))
    e0 = sim.kinetic_energy()
    sim.step(60.0)
    assert abs(sim.kinetic_energy() - e0) / e0 < 1e-6
    assert np.linalg.norm(sim.state.quaternion) == pytest.approx(1.0, abs=1e-12)


def test_uris_surge_steady_speed_and_time_constant():
    """(m + X_udot) u_dot + X_u u = X: u(t) = X/X_u (1 - exp(-t/T)), T = (m + X_udot)/X_u."""
    sim = Simulator(load_vehicle("uris"))
    sim.reset(position=(0, 0, 5))     # fully submerged (away from the free surface)
    force = 10.0
    sim.set_body_wrench([force, 0, 0, 0, 0, 0])
    u_ss = force / URIS_XU
    tc = URIS_MASS_SURGE / URIS_XU
    sim.step(tc)
    assert sim.state.nu[0] == pytest.approx(u_ss * (1 - math.exp(-1.0)), rel=1e-6)
    sim.step(15 * tc)
    assert sim.state.nu[0] == pytest.approx(u_ss, rel=1e-6)
    np.testing.assert_allclose(sim.state.nu[1:], 0.0, atol=1e-12)


@pytest.mark.parametrize("axis", [3, 4])  # roll (K), pitch (M)
def test_uris_restoring_period(axis):
    """Small-angle roll/pitch: (I + A) x'' + c x' + W BG x = 0. Undamped period
    2 pi sqrt((I + A)/(W BG)); with damping the period is 2 pi / sqrt(k/J - (c/2J)^2)."""
    veh = load_vehicle("uris")
    sim = Simulator(veh)
    angle0 = math.radians(2.0)
    euler = [0.0, 0.0, 0.0]
    euler[axis - 3] = angle0
    sim.reset(euler=euler)
    j = veh.hull.inertia[axis - 3, axis - 3] + veh.hull.added_mass[axis, axis]
    k = 294.1995 * 0.03
    c = veh.hull.linear_damping[axis, axis]
    undamped = 2 * math.pi * math.sqrt(j / k)
    damped = 2 * math.pi / math.sqrt(k / j - (c / (2 * j)) ** 2)
    assert undamped == pytest.approx(1.90, abs=0.01)  # the vehicle file's numbers
    dt = 1e-3
    t, angle = [], []
    for _ in range(int(4 * undamped / dt)):
        sim.advance(dt)
        t.append(sim.time)
        angle.append(sim.state.euler[axis - 3])
    angle = np.array(angle)
    crossings = [t[i] - angle[i] * (t[i + 1] - t[i]) / (angle[i + 1] - angle[i])
                 for i in range(len(t) - 1) if angle[i] > 0 >= angle[i + 1]]
    period = float(np.mean(np.diff(crossings)))
    assert period == pytest.approx(damped, rel=2e-3)


def test_pitch_through_ninety_degrees_is_exact_rotation(tmp_path):
    """No restoring, no damping, spinning about y at q0: the attitude is the exact rotation
    exp(q0 t) about y; the quaternion passes pitch +-90 deg without any singularity."""
    veh = make_vehicle(tmp_path, {"damping": {"linear": [0] * 6}})
    sim = Simulator(veh)
    q0 = 1.0
    sim.reset(nu=(0, 0, 0, 0, q0, 0))
    max_pitch = 0.0
    for _ in range(700):
        sim.advance(0.01)
        angle = q0 * sim.time
        expected = np.array([math.cos(angle / 2), 0.0, math.sin(angle / 2), 0.0])
        q = sim.state.quaternion
        q = q if q @ expected >= 0 else -q
        np.testing.assert_allclose(q, expected, atol=1e-9)
        max_pitch = max(max_pitch, abs(sim.state.euler[1]))
    assert max_pitch == pytest.approx(math.pi / 2, abs=0.01)
    assert np.all(np.isfinite(sim.state.nu))


def test_submerged_vehicle_ends_up_moving_with_the_current():
    current = np.array([0.3, -0.2, 0.0])
    sim = Simulator(load_vehicle("uris"), environment=Environment(current_ned=tuple(current)))
    sim.reset(euler=(0, 0, 0.7))
    sim.step(40.0)
    st = sim.state
    np.testing.assert_allclose(st.rotation @ st.nu[:3], current, atol=1e-5)
    np.testing.assert_allclose(st.nu[3:], 0.0, atol=1e-6)


def test_constant_ned_disturbance_gives_steady_drift_whatever_the_heading():
    """URIS has equal linear damping in x, y and z: a NED force F gives NED velocity F/X_u."""
    force = np.array([3.0, -2.0, 0.0])
    env = Environment(disturbance_ned=tuple(force) + (0.0, 0.0, 0.0))
    for yaw in (0.0, 1.2, -2.5):
        sim = Simulator(load_vehicle("uris"), environment=env)
        sim.reset(euler=(0, 0, yaw))
        sim.step(30.0)
        st = sim.state
        np.testing.assert_allclose(st.rotation @ st.nu[:3], force / URIS_XU, atol=1e-6)
        assert st.euler[2] == pytest.approx(yaw, abs=1e-9)


@pytest.mark.parametrize("eta", [(1, 2, 3, 0.3, -0.4, 2.0), (0, 0, 0, -1.0, 1.2, -2.9)])
def test_transformation_matrix_matches_finite_rotation(eta):
    """J(eta) nu vs the pose change of an exact small rotation R(t + dt) = R(t) expm(S(w) dt)."""
    eta = np.array(eta, dtype=float)
    nu = np.array([0.4, -0.2, 0.3, 0.2, -0.1, 0.3])
    dt = 1e-6
    r = rotation_matrix(euler_to_quaternion(*eta[3:]))
    r_next = r @ expm(skew(nu[3:]) * dt)
    roll = math.atan2(r_next[2, 1], r_next[2, 2])
    pitch = -math.asin(r_next[2, 0])
    yaw = math.atan2(r_next[1, 0], r_next[0, 0])
    rates = (np.array([roll, pitch, yaw]) - eta[3:] + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(transformation_matrix(eta)[3:, 3:] @ nu[3:], rates / dt,
                               rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(transformation_matrix(eta)[:3, :3] @ nu[:3], r @ nu[:3])


def test_quaternion_euler_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(200):
        e = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi])
        np.testing.assert_allclose(quaternion_to_euler(euler_to_quaternion(*e)), e, atol=1e-12)


@pytest.mark.parametrize("name", ["uris", "bluerov2_heavy"])
def test_compiled_derivative_matches_textbook_numpy_model(name):
    """The closed-form kernel against an independent Euler-angle implementation that builds
    every 6x6 matrix and solves M nu_dot = ... with numpy (no optional terms, no current)."""
    veh = load_vehicle(name)
    sim = Simulator(veh)
    rng = np.random.default_rng(7)
    for _ in range(20):
        # deep enough that the free-surface fade of the buoyancy plays no part
        eta = np.concatenate([rng.normal(size=2), [5.0 + abs(rng.normal())],
                              rng.uniform(-1.2, 1.2, size=3)])
        nu = rng.normal(scale=0.5, size=6)
        tau = rng.normal(scale=10.0, size=6)
        sim.reset(position=eta[:3], euler=eta[3:], nu=nu)
        sim.set_body_wrench(tau)
        x = sim.state_vector
        xdot = np.empty_like(x)
        derivative(x, sim.input_vector, *sim.kernel_args,
                   xdot, np.empty(WORK_SHAPE))
        expected = reference_derivative(veh.hull, np.concatenate([eta, nu]), tau)
        np.testing.assert_allclose(xdot[7:13], expected[6:], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(xdot[0:3], expected[:3], rtol=1e-9, atol=1e-12)


def test_rk4_is_fourth_order(tmp_path):
    # smooth right-hand side (no |nu| kink of quadratic damping), CG off the origin so that
    # restoring, Coriolis and kinematics are all coupled
    veh = make_vehicle(tmp_path, {"rigid_body": {"center_of_gravity": [0.01, 0.0, 0.02]}})

    def final(h):
        sim = Simulator(veh, integration_step=h)
        sim.reset(euler=(0.3, -0.2, 0.1), nu=(0.5, 0.2, -0.1, 0.8, -0.5, 0.6))
        sim.set_body_wrench([20, -5, 10, 1, -0.5, 0.8])
        sim.step(2.0)
        return np.concatenate([sim.state.position, sim.state.nu])

    ref = final(0.5e-3)
    e1 = np.linalg.norm(final(0.04) - ref)
    e2 = np.linalg.norm(final(0.02) - ref)
    assert 12.0 < e1 / e2 < 20.0  # 2^4 = 16


def test_output_step_and_integration_step_are_independent():
    veh = load_vehicle("remus100")
    a, b = Simulator(veh), Simulator(veh)
    for s in (a, b):
        s.reset(nu=(1.5, 0.1, 0, 0, 0, 0.05))
        s.set_body_wrench([10, 0, 0, 0, 0, 0.5])
    for _ in range(50):
        a.advance(0.02)
    b.advance(1.0)
    np.testing.assert_allclose(a.state_vector, b.state_vector, rtol=1e-9, atol=1e-9)
    assert a.time == pytest.approx(1.0)


def test_otter_floats_at_rest_without_drift_and_rights_itself():
    veh = load_vehicle("otter")
    sim = Simulator(veh)
    sim.step(120.0)
    np.testing.assert_allclose(sim.state.position, 0.0, atol=1e-12)
    np.testing.assert_allclose(sim.state.euler, 0.0, atol=1e-12)
    sim.reset(position=(0, 0, 0.05), euler=(0.2, -0.05, 0.0))
    sim.step(30.0)
    np.testing.assert_allclose(sim.state.position[2], 0.0, atol=1e-4)
    np.testing.assert_allclose(sim.state.euler[:2], 0.0, atol=1e-4)
    np.testing.assert_allclose(sim.state.nu, 0.0, atol=1e-4)


def test_surface_heave_period_from_waterplane_area(tmp_path):
    """A surface hull with CG and centre of flotation at the origin heaves alone:
    (m + Z_wdot) z'' + Z_w z' + rho g A_wp z = 0."""
    veh = make_vehicle(tmp_path, {
        "type": "surface", "rigid_body": {"mass": 80.0, "inertia": [10.0, 14.0, 14.0]},
        "hydrostatics": {"weight": None, "buoyancy": None, "waterplane_area": 0.75,
                         "gm_t": 1.2, "gm_l": 3.1},
        "added_mass": [5.5, 82.5, 55.0, 3.3, 17.2, 25.7],
        "damping": {"linear": [77.6, 162.5, 605.4, 62.1, 266.6, 42.7]}})
    sim = Simulator(veh)
    sim.reset(position=(0, 0, 0.02))
    j = 80.0 + 55.0
    k = 1025 * 9.81 * 0.75
    c = 605.4
    damped = 2 * math.pi / math.sqrt(k / j - (c / (2 * j)) ** 2)
    t, z = [], []
    for _ in range(3000):
        sim.advance(1e-3)
        t.append(sim.time)
        z.append(sim.state.position[2])
    z = np.array(z)
    ups = [t[i] - z[i] * (t[i + 1] - t[i]) / (z[i + 1] - z[i])
           for i in range(len(z) - 1) if z[i] > 0 >= z[i + 1]]
    downs = [t[i] - z[i] * (t[i + 1] - t[i]) / (z[i + 1] - z[i])
             for i in range(len(z) - 1) if z[i] < 0 <= z[i + 1]]
    assert 2 * (downs[0] - ups[0]) == pytest.approx(damped, rel=1e-3)
    np.testing.assert_allclose(sim.state.euler, 0.0, atol=1e-12)


def test_gauss_markov_current_is_seeded_and_has_its_sigma():
    env = Environment(current_ned=(0.5, 0.0, 0.0),
                      current_gauss_markov=GaussMarkovCurrent(time_constant=20.0, sigma=0.1))

    def run(seed):
        sim = Simulator(load_vehicle("uris"), environment=env, integration_step=0.05, seed=seed)
        out = []
        for _ in range(4000):
            sim.advance(1.0)
            out.append(sim.state.current_ned)
        return np.array(out)

    a, b = run(1), run(1)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, run(2))
    assert a[:, 0].mean() == pytest.approx(0.5, abs=0.03)
    assert a[:, 1].std() == pytest.approx(0.1, rel=0.15)


def test_non_finite_state_names_vehicle_time_and_term(tmp_path):
    veh = make_vehicle(tmp_path, {"name": "exploder", "damping": {"quadratic": [1e6] * 6}})
    sim = Simulator(veh, integration_step=0.5)
    sim.reset(nu=(5, 0, 0, 0, 0, 0))
    with pytest.raises(NonFiniteStateError) as err:
        sim.step(10.0)
    msg = str(err.value)
    assert "exploder" in msg and "t = 0.000000 s" in msg and "damping" in msg
    assert np.all(np.isfinite(sim.state_vector))  # the last finite state is kept


def test_positively_buoyant_rov_floats_at_the_surface():
    """BlueROV2 Heavy is 2.3 N positive: it rises, then floats where the submerged fraction of
    its 0.254 m hull carries its weight: 1/2 + z_cb/h = W/B."""
    veh = load_vehicle("bluerov2_heavy")
    sim = Simulator(veh)
    sim.reset(position=(0, 0, 1.0))
    sim.step(120.0)
    w, b = veh.hull.weight_and_buoyancy(9.81, 1025.0)
    h, z_b = veh.hull.height, veh.hull.center_of_buoyancy[2]
    z_eq = (w / b - 0.5) * h - z_b
    assert 0 < z_eq < h
    assert sim.state.position[2] == pytest.approx(z_eq, abs=1e-4)
    np.testing.assert_allclose(sim.state.nu, 0.0, atol=1e-5)


def test_free_surface_changes_nothing_when_deep(tmp_path):
    deep = {"hydrostatics": {"buoyancy": 300.0, "center_of_buoyancy": [0, 0, -0.02]}}
    with_height = make_vehicle(tmp_path, {**deep, "hydrostatics": {**deep["hydrostatics"],
                                                                  "height": 0.3}}, name="h.yaml")
    without = make_vehicle(tmp_path, deep, name="n.yaml")
    states = []
    for veh in (with_height, without):
        sim = Simulator(veh)
        sim.reset(position=(0, 0, 10.0), euler=(0.2, 0.1, 0))
        sim.step(5.0)
        states.append(sim.state_vector)
    np.testing.assert_array_equal(states[0], states[1])


def test_each_named_force_term_row_holds_that_term():
    """The term rows of the dynamics' scratch array are computed from TERMS: each name holds its
    own closed form (input wrench, NED disturbance rotated into the body, damping, the
    actuators' B T at bollard), and M nu_dot is the sum of all of them (the sum row is apart
    from every term row)."""
    veh = load_vehicle("bluerov2_heavy")
    hull = veh.hull
    dist = np.array([3.0, -2.0, 1.5, 0.4, -0.3, 0.2])
    sim = Simulator(veh, environment=Environment(disturbance_ned=tuple(dist)))
    euler = (0.3, -0.2, 1.1)
    rot = rotation_matrix(euler_to_quaternion(*euler))
    tau = np.array([1.0, -2.0, 3.0, -0.4, 0.5, -0.6])
    thrust = np.linspace(1.0, 8.0, veh.actuators.n_thrusters)     # B: the forward branch

    sim.reset(position=(0.0, 0.0, 5.0), euler=euler, nu=np.zeros(6))
    sim.set_body_wrench(tau)
    sim.set_thruster_commands(thrust, mode="thrust")
    terms = sim.force_terms()
    np.testing.assert_array_equal(terms["input_wrench"], tau)
    np.testing.assert_allclose(terms["disturbance"],
                               np.concatenate([rot.T @ dist[:3], rot.T @ dist[3:]]), atol=1e-12)
    np.testing.assert_allclose(terms["actuators"], veh.actuators.configuration_matrix @ thrust,
                               atol=1e-9)
    assert not np.any(terms["damping"]) and not np.any(terms["coriolis_rigid_body"])

    nu = np.array([0.4, -0.2, 0.3, 0.1, -0.2, 0.25])
    sim.reset(position=(0.0, 0.0, 5.0), euler=euler, nu=nu)
    sim.set_thruster_commands(np.zeros(veh.actuators.n_thrusters), mode="thrust")
    terms = sim.force_terms()
    np.testing.assert_allclose(terms["damping"], -(hull.linear_damping @ nu
                                                   + hull.quadratic_damping @ (np.abs(nu) * nu)),
                               rtol=1e-12, atol=1e-12)
    assert list(terms) == list(TERMS)
    nu_dot = sim.state.nu_dot
    np.testing.assert_allclose(hull.mass_matrix @ nu_dot, sum(terms.values()), rtol=1e-9,
                               atol=1e-9)


@pytest.mark.parametrize("environment", [None, "seabed", "gauss_markov"])
def test_advance_frame_is_advance_then_state(environment):
    """The links' one-call path (RK4 then the frame vector of the new state) gives what
    advance + state give on a twin; with a seabed or a Gauss-Markov current (which act after
    the integration) it takes the two-call path and still agrees."""
    from marine_sim.core.dynamics import (F_EULER, F_NU, F_NU_DOT, F_POSITION, F_QUATERNION,
                                          F_VELOCITY_NED)
    from marine_sim.core.seabed import Seabed
    env = {None: {}, "seabed": {"seabed": Seabed(depth=0.6)},
           "gauss_markov": {"current_ned": (0.2, 0.1, 0.0), "current_gauss_markov":
                            GaussMarkovCurrent(time_constant=5.0, sigma=0.1)}}[environment]
    veh = load_vehicle("bluerov2_heavy")
    fast, generic = (Simulator(veh, Environment(**env), integration_step=1e-3, seed=4)
                     for _ in range(2))
    for sim in (fast, generic):
        sim.reset(position=(0.0, 0.0, 0.5), euler=(0.1, -0.2, 0.3))
    touched = False
    for k in range(300):
        cmd = [1500.0 + 300.0 * math.sin(0.02 * k + i) for i in range(8)]
        fast.set_thruster_commands(cmd, "pwm")
        generic.set_thruster_commands(np.array(cmd), "pwm")
        frame = fast.advance_frame(1.0 / 1200)
        generic.advance(1.0 / 1200)
        st = generic.state
        assert frame[F_POSITION] == st.position.tolist()
        assert frame[F_QUATERNION] == st.quaternion.tolist()
        assert frame[F_EULER] == st.euler.tolist()
        assert frame[F_NU] == st.nu.tolist() and frame[F_NU_DOT] == st.nu_dot.tolist()
        np.testing.assert_allclose(frame[F_VELOCITY_NED], st.rotation @ st.nu[:3], rtol=0,
                                   atol=1e-15)
        assert fast.time == generic.time and fast.frame() == frame
        touched |= fast.in_contact
    assert touched == (environment == "seabed")


def test_thruster_command_list_is_checked_like_an_array():
    sim = Simulator(load_vehicle("bluerov2_heavy"))
    for bad in ([1500.0] * 7, [1500.0] * 7 + [math.nan], [1500.0] * 7 + [math.inf],
                [1500.0] * 7 + ["x"]):
        with pytest.raises(ValueError):
            sim.set_thruster_commands(bad, "pwm")
    sim.set_thruster_commands([1500] * 7 + [True], "pwm")   # numpy's reading of a bool: 1.0
    assert sim.input_vector[6:].tolist() == [1500.0] * 7 + [1.0]
