"""Per-direction thrust efficiency (``thrust_efficiency: [eta+, eta-]``) against closed forms:
the hull receives (1 - t) eta T, eta+ for thrust along the thruster's direction and eta- against
it (Indiveri 2004 pp. 75-77: ROMEO loses over 40 % of its thrust upward, eta = 0.57).
Forward kernel, steady state, inverse chain and allocation must all see it, and the file is
validated."""
import math

import numpy as np
import pytest

from marine_sim.actuators import allocate, parse_actuators
from marine_sim.actuators import inverse as inv
from marine_sim.actuators import kernel
from marine_sim.errors import VehicleFileError

RHO = 1025.0
SRC = "eta_vehicle.yaml"
KT, T_DED = 0.02, 0.1          # T = KT n|n| both ways [N/(rev/s)^2] at RHO; thrust deduction
ETA_UP = 0.57


def thruster(name="v", eta=(1.0, ETA_UP), position=(0.0, 0.0, 0.0), direction=(0, 0, 1),
             **over):
    t = {"name": name, "position": list(position), "direction": list(direction),
         "propeller": {"thrust_coefficient": KT, "torque_coefficient": 4e-4,
                       "reference_density": RHO, "thrust_deduction": T_DED},
         "motor": {"model": "dc", "resistance": 0.5, "motor_constant": 0.02, "inertia": 2e-4},
         "limits": {"speed": 40.0, "voltage": 24.0}}
    if eta is not None:
        t["thrust_efficiency"] = list(eta) if isinstance(eta, tuple) else eta
    t.update(over)
    return t


def make(*thrusters):
    return parse_actuators({"thrusters": list(thrusters)}, SRC)


def hull_force(n, eta):
    """Closed form: (1 - t) eta KT n|n|."""
    return (1.0 - T_DED) * eta * KT * n * abs(n)


def test_steady_thrust_ratio_is_eta():
    act = make(thruster())
    for n in (5.0, 17.0, 33.0):
        up, _, _ = inv.steady_output(act, 0, -60.0 * n, "rpm", 0.0, RHO)
        down, _, _ = inv.steady_output(act, 0, 60.0 * n, "rpm", 0.0, RHO)
        assert down == pytest.approx(hull_force(n, 1.0), rel=1e-12)
        assert up == pytest.approx(hull_force(-n, ETA_UP), rel=1e-12)
        assert -up / down == pytest.approx(ETA_UP, rel=1e-12)


def test_forward_kernel_applies_eta_per_direction():
    act = make(thruster(position=(0.4, 0.0, 0.0)))
    for n, eta in ((20.0, 1.0), (-20.0, ETA_UP)):
        tau, dot = np.zeros(6), np.zeros(1)
        # rpm mode at the commanded speed: hull force from the state n
        kernel.actuator_derivative(act.thr_table, act.fin_table, act.modes_array("rpm"),
                              np.array([n]), np.array([60.0 * n]), np.zeros(6), RHO, tau, dot)
        f = hull_force(n, eta)
        # force along +z at x = 0.4: Z = f, M = r x F = (0, -0.4 f, 0)
        np.testing.assert_allclose(tau, [0, 0, f, 0, -0.4 * f, 0], rtol=1e-12, atol=1e-12)


def test_thrust_mode_delivers_the_force_and_spins_faster_against_the_loss():
    act = make(thruster())
    for force, eta in ((20.0, 1.0), (-15.0, ETA_UP)):
        thrust, torque = np.zeros(1), np.zeros(1)
        kernel.thruster_outputs(act.thr_table, act.modes_array("thrust"), np.zeros(1),
                           np.array([force]), np.zeros(6), RHO, thrust, torque)
        assert thrust[0] == pytest.approx(force, rel=1e-12)
        n = inv.steady_speed(act, 0, force, "thrust", 0.0, RHO)
        assert n == pytest.approx(math.copysign(math.sqrt(abs(force) / ((1 - T_DED) * eta * KT)),
                                                force), rel=1e-12)


@pytest.mark.parametrize("mode", ["thrust", "rpm", "voltage", "pwm"])
@pytest.mark.parametrize("force", [-12.0, -0.4, 0.3, 9.0])
@pytest.mark.parametrize("va", [-0.3, 0.0, 0.5])
def test_inverse_round_trip_with_eta(mode, force, va):
    act = make(thruster(propeller={"thrust_coefficient": KT, "advance_coefficient": 0.01,
                                   "torque_coefficient": 4e-4, "reference_density": RHO,
                                   "thrust_deduction": T_DED}))
    tc = inv.command_for_force(act, 0, force, mode, va, RHO)
    assert not tc.saturated
    f, _, n = inv.steady_output(act, 0, tc.command, mode, va, RHO)
    assert f == pytest.approx(force, rel=1e-9, abs=1e-12)
    assert n == pytest.approx(tc.n, rel=1e-9)
    # the propeller makes force / ((1 - t) eta) (closed form, eta of the force's direction)
    eta = 1.0 if force > 0 else ETA_UP
    assert inv.propeller_thrust(act, 0, n, va, RHO) == pytest.approx(
        force / ((1 - T_DED) * eta), rel=1e-9)


def test_force_range_shrinks_by_eta_on_its_side_only():
    with_eta = make(thruster())
    without = make(thruster(eta=None))
    for mode in ("rpm", "voltage"):
        lo, hi = inv.force_range(with_eta, 0, mode, 0.0, RHO)
        lo1, hi1 = inv.force_range(without, 0, mode, 0.0, RHO)
        assert hi == pytest.approx(hi1, rel=1e-12)
        assert lo == pytest.approx(ETA_UP * lo1, rel=1e-12)
    assert inv.force_range(with_eta, 0, "rpm")[0] == pytest.approx(hull_force(-40.0, ETA_UP))


def test_default_is_one_and_a_scalar_sets_both():
    base = make(thruster(eta=None))
    np.testing.assert_array_equal(make(thruster(eta=1.0)).thr_table, base.thr_table)
    np.testing.assert_array_equal(make(thruster(eta=(1.0, 1.0))).thr_table, base.thr_table)
    both = make(thruster(eta=0.8))
    f_up, _, _ = inv.steady_output(both, 0, -1200.0, "rpm", 0.0, RHO)
    f_dn, _, _ = inv.steady_output(both, 0, 1200.0, "rpm", 0.0, RHO)
    assert (f_dn, f_up) == pytest.approx((hull_force(20.0, 0.8), hull_force(-20.0, 0.8)))


def test_reaction_torque_column_per_newton_on_the_hull():
    act = make(thruster(spin=1, eta=(0.8, ETA_UP)))
    # -spin Q/((1 - t) eta+ T) d at bollard, d = +z
    ratio = 4e-4 / ((1 - T_DED) * 0.8 * KT)
    np.testing.assert_allclose(act.configuration_matrix[:, 0], [0, 0, 1, 0, 0, -ratio])


def test_allocation_sees_eta():
    """Four vertical thrusters at the corners: a pure upward force is shared equally; each
    delivers its share on the hull and spins at the speed of share / ((1 - t) eta)."""
    corners = [(0.5, 0.4), (0.5, -0.4), (-0.5, 0.4), (-0.5, -0.4)]
    act = make(*[thruster(name=f"v{k}", position=(x, y, 0.0)) for k, (x, y) in
                 enumerate(corners)])
    for z, eta in ((-40.0, ETA_UP), (80.0, 1.0)):
        res = allocate(act, [0, 0, z, 0, 0, 0], dof_mask="ZKM", mode="rpm")
        np.testing.assert_allclose(res.thrust, z / 4, rtol=1e-9)
        n = math.copysign(math.sqrt(abs(z) / 4 / ((1 - T_DED) * eta * KT)), z)
        np.testing.assert_allclose(res.n, n, rtol=1e-9)
        np.testing.assert_allclose(res.achieved[2], z, rtol=1e-9)
    # beyond the reduced upward limit the allocator saturates at eta x the full force
    top = 4 * hull_force(-40.0, ETA_UP)
    res = allocate(act, [0, 0, 1.5 * top, 0, 0, 0], dof_mask="ZKM", mode="rpm")
    assert res.achieved[2] == pytest.approx(top, rel=1e-6) and res.saturated.all()


@pytest.mark.parametrize("value, key, text", [
    (0.0, "thrusters[0].thrust_efficiency", "> 0"),
    ([1.0, -0.2], "thrusters[0].thrust_efficiency[1]", "> 0"),
    ([1.2, 0.5], "thrusters[0].thrust_efficiency[0]", "(0, 1]"),
    (1.5, "thrusters[0].thrust_efficiency", "(0, 1]"),
    ([1.0, 0.5, 0.3], "thrusters[0].thrust_efficiency", "[forward, reverse]"),
    ("low", "thrusters[0].thrust_efficiency", "number"),
])
def test_bad_efficiency_names_the_key(value, key, text):
    with pytest.raises(VehicleFileError) as err:
        make(thruster(eta=value))
    assert err.value.key == key and text in str(err.value) and SRC in str(err.value)
