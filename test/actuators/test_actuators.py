"""Actuator models against analysis: configuration matrix, propeller quadrants, motor steady
state, inverse round trips, ESC, fins, config errors, JIT/no-JIT parity."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from marine_sim.actuators import kernel as K
from marine_sim.actuators.fin_kernel import fin_force, fin_rate
from marine_sim.actuators.steady_kernel import pwm_for_unit
from marine_sim.actuators import inverse as inv
from marine_sim.actuators import parse_actuators
from marine_sim.errors import VehicleFileError
from support.timing import slack

RHO = 1025.0
SRC = "test_vehicle.yaml"


def dc_thruster(**over):
    t = {"name": "dc", "position": [0.3, -0.2, 0.1], "direction": [1, 0, 0],
         "propeller": {"diameter": 0.1, "kt": [0.45, -0.4], "kt_reverse": [0.35, -0.3],
                       "kq": [0.07, -0.05], "kq_reverse": [0.06, -0.04], "wake_fraction": 0.1,
                       "thrust_deduction": 0.05},
         "motor": {"model": "dc", "resistance": 0.5, "motor_constant": 0.02, "inertia": 2e-4,
                   "friction": 1e-5},
         "limits": {"speed": 60.0, "voltage": 16.0, "current": 30.0},
         "dead_zone": 0.5, "esc": {"deadband": 20}}
    t.update(over)
    return t


def make(thrusters=(), fins=()):
    return parse_actuators({"thrusters": list(thrusters), "fins": list(fins)}, SRC)


# ----------------------------------------------------------------------------- geometry
def test_configuration_matrix_hand_computed():
    thr = [
        {"name": "a", "position": [0.3, -0.2, 0.1], "direction": [0, 0, 1],
         "propeller": {"thrust_coefficient": 0.02}, "motor": {"model": "lag", "time_constant": 0.1},
         "limits": {"speed": 50}},
        {"name": "b", "position": [-0.5, 0.4, 0.0], "direction": [0, 3, 4],
         "propeller": {"thrust_coefficient": 0.02}, "motor": {"model": "lag", "time_constant": 0.1},
         "limits": {"speed": 50}},
        # reaction torque: Q/T = 0.0004/0.02 = 0.02 m at bollard, spin +1
        {"name": "c", "position": [0.0, 0.0, 0.0], "direction": [1, 0, 0], "spin": 1,
         "propeller": {"thrust_coefficient": 0.02, "torque_coefficient": 0.0004},
         "motor": {"model": "lag", "time_constant": 0.1}, "limits": {"speed": 50}},
    ]
    act = make(thr)
    # r x d by hand: a: (ry dz - rz dy, rz dx - rx dz, rx dy - ry dx) = (-0.2, -0.3, 0)
    # b: d = (0, .6, .8): (0.4*.8 - 0, 0 - (-0.5)(.8), (-0.5)(.6) - 0) = (0.32, 0.4, -0.3)
    expected = np.array([[0, 0, 1, -0.2, -0.3, 0.0],
                         [0, 0.6, 0.8, 0.32, 0.4, -0.3],
                         [1, 0, 0, -0.02, 0, 0]]).T
    np.testing.assert_allclose(act.configuration_matrix, expected, atol=1e-12)
    assert act.rank == 3
    s = np.linalg.svd(expected, compute_uv=False)
    assert act.condition_number == pytest.approx(s[0] / s[-1])
    # kernel wrench in thrust mode = B T (Va = 0, the reaction uses the exact Q/T here)
    t = np.array([3.0, -2.0, 5.0])
    tau = np.zeros(6)
    K.actuator_derivative(act.thr_table, act.fin_table, act.modes_array("thrust"),
                          np.zeros(3), t, np.zeros(6), RHO, tau, np.zeros(3))
    np.testing.assert_allclose(tau, expected @ t, atol=1e-12)


# ----------------------------------------------------------------------------- propeller
@pytest.mark.parametrize("n_sign", [1, -1])
@pytest.mark.parametrize("va", [-1.3, -0.2, 0.0, 0.4, 2.0])
def test_kt_linear_in_advance_ratio_all_quadrants(n_sign, va):
    act = make([dc_thruster()])
    d = 0.1
    a, b = (0.45, -0.4) if n_sign > 0 else (0.35, -0.3)
    qa, qb = (0.07, -0.05) if n_sign > 0 else (0.06, -0.04)
    for n in (0.5, 7.0, 33.0):
        n = n_sign * n
        j0 = va / (n * d)
        t = inv.propeller_thrust(act, 0, n, va, RHO)
        q = inv.propeller_torque(act, 0, n, va, RHO)
        assert t == pytest.approx(RHO * d ** 4 * (a + b * j0) * n * abs(n), rel=1e-12, abs=1e-12)
        assert q == pytest.approx(RHO * d ** 5 * (qa + qb * j0) * n * abs(n), rel=1e-12,
                                  abs=1e-12)
        # bilinear form T = T_n|n| n|n| - T_|n|Va |n| Va (Indiveri 2004 p. 34)
        tnn, tnva = RHO * d ** 4 * a, -RHO * d ** 3 * b
        assert t == pytest.approx(tnn * n * abs(n) - tnva * abs(n) * va, rel=1e-12, abs=1e-12)


def test_zero_speed_is_finite_and_zero():
    act = make([dc_thruster()])
    for va in (-2.0, 0.0, 3.0):
        assert inv.propeller_thrust(act, 0, 0.0, va, RHO) == 0.0
        assert inv.propeller_torque(act, 0, 0.0, va, RHO) == 0.0
        assert inv.speed_for_force(act, 0, 0.0, va, RHO) == 0.0


def test_forward_reverse_asymmetry():
    act = make([dc_thruster()])
    fwd = inv.propeller_thrust(act, 0, 20.0, 0.0, RHO)
    rev = inv.propeller_thrust(act, 0, -20.0, 0.0, RHO)
    assert fwd > 0 > rev
    assert -rev / fwd == pytest.approx(0.35 / 0.45)
    # inflow along the thrust lowers thrust in both directions of rotation (b < 0)
    assert inv.propeller_thrust(act, 0, 20.0, 1.0, RHO) < fwd
    assert inv.propeller_thrust(act, 0, -20.0, -1.0, RHO) > rev


def test_dimensional_form_equals_diameter_form():
    d, a, b = 0.1, 0.45, -0.4
    dim = dc_thruster(propeller={"thrust_coefficient": RHO * d ** 4 * a,
                                 "advance_coefficient": -RHO * d ** 3 * b,
                                 "reference_density": RHO})
    nd = dc_thruster(propeller={"diameter": d, "kt": [a, b]})
    a1, a2 = make([dim]), make([nd])
    for n, va in [(10, 0.5), (-10, 0.5), (30, -1), (-4, -2)]:
        assert inv.propeller_thrust(a1, 0, n, va, RHO) == pytest.approx(
            inv.propeller_thrust(a2, 0, n, va, RHO), rel=1e-12)


def test_advance_speed_includes_rotation_and_wake():
    act = make([dc_thruster()])
    nu = np.array([1.0, 0.5, -0.2, 0.1, 0.2, 0.3])
    r = np.array([0.3, -0.2, 0.1])
    v = nu[:3] + np.cross(nu[3:], r)
    assert inv.advance_speed(act, 0, nu) == pytest.approx(0.9 * v[0])


# ----------------------------------------------------------------------------- inverse chain
@pytest.mark.parametrize("va", [-0.8, 0.0, 0.6])
@pytest.mark.parametrize("force", [-9.0, -0.3, 0.2, 4.0, 15.0])
@pytest.mark.parametrize("mode", ["thrust", "rpm", "voltage", "pwm"])
def test_force_command_force_round_trip(mode, force, va):
    act = make([dc_thruster()])
    lo, hi = inv.force_range(act, 0, mode, va, RHO)
    assert lo < force < hi
    tc = inv.command_for_force(act, 0, force, mode, va, RHO)
    assert not tc.saturated
    f, q, n = inv.steady_output(act, 0, tc.command, mode, va, RHO)
    assert f == pytest.approx(force, rel=1e-9, abs=1e-9)
    assert n == pytest.approx(tc.n, rel=1e-9, abs=1e-9)
    assert np.sign(n) == np.sign(force)


@pytest.mark.parametrize("v", [-14.0, -3.0, 1.2, 6.0, 15.5])
@pytest.mark.parametrize("va", [-0.5, 0.0, 1.0])
def test_voltage_speed_voltage_round_trip(v, va):
    act = make([dc_thruster()])
    n = inv.steady_speed(act, 0, v, "voltage", va, RHO)
    assert abs(n) < 60.0
    assert inv.command_for_speed(act, 0, n, "voltage", va, RHO) == pytest.approx(v, rel=1e-9)


def test_force_beyond_limits_saturates():
    act = make([dc_thruster()])
    lo, hi = inv.force_range(act, 0, "voltage", 0.0, RHO)
    tc = inv.command_for_force(act, 0, 10 * hi, "voltage", 0.0, RHO)
    assert tc.saturated and tc.force == pytest.approx(hi)
    assert tc.command <= 16.0 + 1e-9


# ----------------------------------------------------------------------------- motor
def _integrate(act, modes, cmd, x0, t_end, h=1e-3, nu=None):
    """RK4 of the actuator states alone (body held at nu)."""
    nu = np.zeros(6) if nu is None else np.asarray(nu, float)
    x = np.array(x0, float)
    tau = np.zeros(6)

    def f(s):
        d = np.zeros_like(s)
        K.actuator_derivative(act.thr_table, act.fin_table, modes, s, cmd, nu, RHO, tau, d)
        return d
    for _ in range(int(round(t_end / h))):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_dc_motor_steady_speed_closed_form():
    # dimensional propeller, Q = c n|n| (reference density = rho: no scaling)
    r_, k_, b_, c_, dz = 0.4, 0.015, 2e-5, 1e-4, 0.7
    t = dc_thruster(propeller={"thrust_coefficient": 0.015, "torque_coefficient": c_,
                               "reference_density": RHO},
                    motor={"model": "dc", "resistance": r_, "motor_constant": k_,
                           "inertia": 5e-5, "friction": b_},
                    limits={"speed": 100.0, "voltage": 20.0}, dead_zone=dz)
    act = make([t])
    v = 12.0
    # torque balance K (V - dz - K 2pi n)/R = b 2pi n + c n^2  ->  c n^2 + B n - C = 0
    bq = 2 * math.pi * (b_ + k_ * k_ / r_)
    cq = k_ * (v - dz) / r_
    n_hand = (-bq + math.sqrt(bq * bq + 4 * c_ * cq)) / (2 * c_)
    x = _integrate(act, act.modes_array("voltage"), np.array([v]), [0.0], 2.0)
    assert x[0] == pytest.approx(n_hand, rel=1e-6)
    assert inv.steady_speed(act, 0, v, "voltage", 0.0, RHO) == pytest.approx(n_hand, rel=1e-12)
    # reverse voltage mirrors (same coefficients both ways here)
    assert inv.steady_speed(act, 0, -v, "voltage", 0.0, RHO) == pytest.approx(-n_hand)


def test_dc_motor_current_limit():
    r_, k_, c_ = 0.4, 0.015, 1e-4
    imax = 5.0
    t = dc_thruster(propeller={"thrust_coefficient": 0.015, "torque_coefficient": c_,
                               "reference_density": RHO},
                    motor={"model": "dc", "resistance": r_, "motor_constant": k_,
                           "inertia": 5e-5, "friction": 0.0},
                    limits={"speed": 100.0, "voltage": 20.0, "current": imax}, dead_zone=0.0)
    act = make([t])
    # current-limited: K imax = c n^2
    n_hand = math.sqrt(k_ * imax / c_)
    assert inv.steady_speed(act, 0, 20.0, "voltage", 0.0, RHO) == pytest.approx(n_hand)
    x = _integrate(act, act.modes_array("voltage"), np.array([20.0]), [0.0], 3.0)
    assert x[0] == pytest.approx(n_hand, rel=1e-6)


def test_lag_motor_time_response():
    t = dc_thruster(motor={"model": "lag", "time_constant": 0.2}, limits={"speed": 50.0})
    act = make([t])
    x = _integrate(act, act.modes_array("rpm"), np.array([1800.0]), [0.0], 0.2)
    assert x[0] == pytest.approx(30.0 * (1 - math.exp(-1)), rel=1e-6)
    # command beyond the speed limit settles at the limit
    x = _integrate(act, act.modes_array("rpm"), np.array([6000.0]), [0.0], 4.0)
    assert x[0] == pytest.approx(50.0, rel=1e-6)


def test_dc_speed_limit_holds():
    t = dc_thruster(limits={"speed": 20.0, "voltage": 16.0})
    act = make([t])
    assert inv.steady_speed(act, 0, 16.0, "voltage", 0.0, RHO) == pytest.approx(20.0)
    x = _integrate(act, act.modes_array("voltage"), np.array([16.0]), [0.0], 1.0)
    assert x[0] == pytest.approx(20.0, abs=1e-6)


def test_static_map_thrust_is_ct_v_squared():
    t = {"name": "s", "position": [0, 0, 0], "direction": [0, 0, -1],
         "motor": {"model": "static", "thrust_per_volt_squared": [0.2, 0.15]},
         "limits": {"speed": 50.0, "voltage": 12.0}, "dead_zone": 0.0}
    act = make([t])
    for v, ct in ((5.0, 0.2), (-7.0, 0.15)):
        f, q, n = inv.steady_output(act, 0, v, "voltage", 0.0, RHO)
        assert f == pytest.approx(ct * v * abs(v))
        thrust, torque = np.zeros(1), np.zeros(1)
        K.thruster_outputs(act.thr_table, act.modes_array("voltage"), np.zeros(1),
                           np.array([v]), np.zeros(6), RHO, thrust, torque)
        assert thrust[0] == pytest.approx(ct * v * abs(v))  # instantaneous


# ----------------------------------------------------------------------------- ESC
def test_esc_map_and_inverse():
    act = make([dc_thruster()])
    tab = act.thr_table
    for pwm in (1500, 1480, 1520):
        assert K.esc_unit(tab, 0, pwm) == 0.0
    assert K.esc_unit(tab, 0, 1900) == 1.0 and K.esc_unit(tab, 0, 2500) == 1.0
    assert K.esc_unit(tab, 0, 1100) == -1.0
    assert K.esc_unit(tab, 0, 1520 + 190) == pytest.approx(0.5)
    assert K.esc_unit(tab, 0, 0.0) == 0.0  # no pulse: stop
    for u in (-1, -0.3, 0.01, 0.8):
        assert K.esc_unit(tab, 0, pwm_for_unit(tab, 0, u)) == pytest.approx(u)


# ----------------------------------------------------------------------------- fins
FIN = {"name": "rudder", "position": [-0.8, 0.0, 0.0], "axis": [0, 0, -1], "area": 0.02,
       "cl_alpha": 3.0, "stall_angle": 0.3, "cd0": 0.01, "induced_drag": 0.1,
       "max_deflection": 0.4, "max_rate": 2.0, "time_constant": 0.1}


def _fin_wrench(act, delta, nu):
    out = np.zeros((1, 6))
    fin_force(act.fin_table, 0, delta, np.asarray(nu, float), RHO, out, 0)
    return out[0]


def test_fin_lift_and_drag_in_straight_flow():
    act = make(fins=[FIN])
    u, delta = 2.0, 0.1
    q = 0.5 * RHO * u * u * 0.02
    w = _fin_wrench(act, delta, [u, 0, 0, 0, 0, 0])
    cl = 3.0 * delta
    # positive rudder (axis up): trailing edge to starboard -> force to port at the stern
    assert w[1] == pytest.approx(-q * cl)
    assert w[0] == pytest.approx(-q * (0.01 + 0.1 * cl * cl))
    assert w[5] == pytest.approx(-0.8 * w[1])       # N = x Y
    assert w[5] > 0                                   # -> turns to starboard
    assert w[2] == 0 and w[3] == 0 and w[4] == 0
    # flow from behind (moving astern): the section works reversed, same lift law
    wb = _fin_wrench(act, delta, [-u, 0, 0, 0, 0, 0])
    assert wb[1] == pytest.approx(q * cl * 1.0)


def test_fin_effective_angle_includes_body_rotation():
    act = make(fins=[FIN])
    u, r = 1.5, 0.4
    w = _fin_wrench(act, 0.0, [u, 0, 0, 0, 0, r])
    vy = -0.8 * r                  # (omega x r)_y = r x_fin: the stern swings to port
    alpha = math.atan2(-vy, u)     # flow seen by the fin comes from port side -> +y
    u2 = u * u + vy * vy
    assert alpha < 0.3
    q = 0.5 * RHO * u2 * 0.02
    cl, cd = 3.0 * alpha, 0.01 + 0.1 * (3.0 * alpha) ** 2
    # lift perpendicular to the flow, drag along it: flow direction e = (-u, -vy)/U
    ex, ey = -u / math.sqrt(u2), -vy / math.sqrt(u2)
    lx, ly = ey, -ex               # a x e with a = (0, 0, -1)
    assert w[0] == pytest.approx(q * (cl * lx + cd * ex))
    assert w[1] == pytest.approx(q * (cl * ly + cd * ey))
    assert w[5] < 0                # yaw damping: opposes r > 0


def test_fin_stall_is_continuous_and_limits_lift():
    act = make(fins=[FIN])
    u = 2.0
    below = _fin_wrench(act, 0.3 - 1e-9, [u, 0, 0, 0, 0, 0])[1]
    above = _fin_wrench(act, 0.3 + 1e-9, [u, 0, 0, 0, 0, 0])[1]
    assert above == pytest.approx(below, rel=1e-6)
    far = _fin_wrench(act, 1.2, [u, 0, 0, 0, 0, 0])[1]
    assert abs(far) < abs(0.5 * RHO * u * u * 0.02 * 3.0 * 1.2)
    assert abs(_fin_wrench(act, 0.1, np.zeros(6))).max() == 0.0  # no flow, no force


def test_fin_servo_rate_and_deflection_limits():
    act = make(fins=[FIN])
    tab = act.fin_table
    assert fin_rate(tab, 0, 0.0, 0.3) == pytest.approx(2.0)  # 3 rad/s wanted, 2 allowed
    assert fin_rate(tab, 0, 0.0, 0.1) == pytest.approx(1.0)  # (0.1 - 0)/0.1
    assert fin_rate(tab, 0, 0.4, 1.0) == 0.0                 # command clamped to 0.4
    x = _integrate(act, np.zeros(0, dtype=np.int64), np.array([1.0]), [0.0], 2.0)
    assert x[0] == pytest.approx(0.4, abs=1e-6)


# ----------------------------------------------------------------------------- config errors
def _err(thrusters=(), fins=()):
    with pytest.raises(VehicleFileError) as exc:
        make(thrusters, fins)
    return str(exc.value)


def test_bad_config_messages():
    msg = _err([dc_thruster(direction=[0, 0, 0])])
    assert SRC in msg and "thrusters[0].direction" in msg and "zero" in msg
    msg = _err([dc_thruster(), dc_thruster()])
    assert "thrusters[1].name" in msg and "duplicate" in msg
    bad = dc_thruster()
    bad["propeller"] = dict(bad["propeller"], diameter=-0.1)
    msg = _err([bad])
    assert "thrusters[0].propeller.diameter" in msg and "> 0" in msg
    bad = dc_thruster()
    bad["propeller"] = dict(bad["propeller"], diametr=0.1)
    msg = _err([bad])
    assert "thrusters[0].propeller.diametr" in msg and "did you mean `diameter`" in msg
    msg = _err([dc_thruster(limits={"voltage": 12})])
    assert "thrusters[0].limits.speed" in msg
    msg = _err([dc_thruster(motor={"model": "dcc"})])
    assert "thrusters[0].motor.model" in msg and "did you mean `dc`" in msg
    msg = _err(fins=[dict(FIN, chord=[0, 0, 1])])
    assert "fins[0].chord" in msg and "perpendicular" in msg
    msg = _err([dict(dc_thruster(), name="rudder")], [FIN])
    assert "fins[0].name" in msg and "duplicate" in msg
    msg = _err(fins=[dict(FIN, stall_angle=20)])
    assert "fins[0].stall_angle" in msg and "radians" in msg


def test_mode_not_supported_is_clear():
    t = dc_thruster(motor={"model": "lag", "time_constant": 0.1}, limits={"speed": 10.0})
    act = make([t])
    with pytest.raises(ValueError, match="voltage"):
        act.mode_code("voltage")
    with pytest.raises(ValueError, match="did you mean `rpm`"):
        act.mode_code("rpn")
    assert act.mode_code("rpm") == K.MODE_RPM


def test_empty_set():
    act = parse_actuators({"name": "x"}, SRC)
    assert act.n_thrusters == 0 and act.n_fins == 0
    assert act.thr_table.shape == (0, K.NT) and act.configuration_matrix.shape == (6, 0)


def test_parser_builds_typed_parts_and_the_tables_come_from_them():
    """Each section parser returns its typed part (values from the file, in SI); the kernels'
    row holds exactly those values under the layout's names, the codes from the one code
    table (actuators/layout.py)."""
    from pathlib import Path

    from marine_sim.actuators import layout as L
    from marine_sim.schema import load_yaml

    fixture = Path(__file__).resolve().parents[1] / "data" / "actuators_fixture.yaml"
    act = parse_actuators(load_yaml(fixture), SRC)
    dc1, lag1, static1 = act.thrusters
    assert (dc1.motor.model, dc1.motor.resistance, dc1.motor.inertia) == ("dc", 0.5, 2e-4)
    assert dc1.propeller.thrust == (0.1 ** 4 * 0.45, 0.1 ** 4 * 0.35)       # D^4 K_T(0)
    assert dc1.limits.current == 30.0 and dc1.esc.deadband == 20.0
    assert lag1.motor.speed_per_volt == (40.0 / 12.0, 35.0 / 12.0)         # n_max / V_max
    assert lag1.propeller.thrust == (0.02 / 1025.0, 0.015 / 1025.0)        # T_n|n| / rho
    kv = 50.0 / 12.0                                                      # static: n = kv V
    assert static1.motor.speed_per_volt == (kv, kv) and static1.propeller.diameter is None
    assert static1.propeller.thrust == (0.2 / (kv * kv * 1025.0), 0.15 / (kv * kv * 1025.0))
    for i, t in enumerate(act.thrusters):
        row = act.thr_table[i]
        assert row[K.T_MOTOR] == L.MOTOR_CODES[t.motor.model]
        assert row[K.T_ESC_OUT] == L.ESC_OUTPUT_CODES[t.esc.output]
        assert (row[K.T_KV_F], row[K.T_KV_R]) == t.motor.speed_per_volt
        assert (row[K.T_CT_F], row[K.T_CT_R]) == t.propeller.thrust
        assert (row[K.T_NMAX_F], row[K.T_VMAX], row[K.T_IMAX]) == \
            (t.limits.speed[0], t.limits.voltage, t.limits.current)
    assert [int(c) for c in act.thr_table[:, K.T_MOTOR]] == [K.MOTOR_DC, K.MOTOR_LAG,
                                                             K.MOTOR_STATIC]
    assert act.fins[0].lift_angle == "effective" and act.fins[0].area == 0.02
    assert act.fin_table[0, K.F_LIFT_ANGLE] == K.LIFT_EFFECTIVE == L.LIFT_ANGLE_CODES["effective"]
    assert (act.fin_table[0, K.F_AREA], act.fin_table[0, K.F_STALL]) == (0.02, 0.3)
    # the parser's choices are the code tables' names
    bad = dc_thruster(motor={"model": "dcc", "resistance": 0.5})
    with pytest.raises(VehicleFileError, match="one of " + ", ".join(L.MOTOR_CODES)):
        make([bad])


# ----------------------------------------------------------------------------- JIT parity
def _random_case(seed):
    rng = np.random.default_rng(seed)
    act = make([dc_thruster(), dc_thruster(name="lag", direction=[0.2, 1, -0.3],
                                           motor={"model": "lag", "time_constant": 0.1})],
               [FIN, dict(FIN, name="plane", axis=[0, 1, 0])])
    state = np.concatenate([rng.uniform(-50, 50, 2), rng.uniform(-0.5, 0.5, 2)])
    nu = rng.normal(0, 1, 6)
    return act, state, nu


def _eval_all(fn, act, state, nu):
    rows = []
    for mode, cmd in (("thrust", [5.0, -3.0]), ("rpm", [2000.0, -900.0]),
                      ("voltage", [9.0, -4.0]), ("pwm", [1700.0, 1300.0])):
        tau = np.zeros(6)
        dot = np.zeros(4)
        fn(act.thr_table, act.fin_table, act.modes_array(mode), state,
           np.array(cmd + [0.2, -0.1]), nu, RHO, tau, dot)
        rows.append(np.concatenate([tau, dot]))
    return np.array(rows)


def test_jit_and_python_paths_agree():
    from marine_sim.jit import JIT_ENABLED

    act, state, nu = _random_case(3)
    jitted = _eval_all(K.actuator_derivative, act, state, nu)
    if JIT_ENABLED:
        py = _eval_all(K.actuator_derivative.py_func, act, state, nu)
        np.testing.assert_allclose(py, jitted, rtol=1e-12, atol=1e-12)
    code = ("import numpy as np, json, sys; sys.path[:0] = ['test/actuators', 'test'];"
            "import test_actuators as T; from marine_sim.actuators import kernel as K;"
            "from marine_sim.jit import JIT_ENABLED; assert not JIT_ENABLED;"
            "a, s, nu = T._random_case(3);"
            "print(json.dumps(T._eval_all(K.actuator_derivative, a, s, nu).tolist()))")
    env = dict(os.environ, MARINE_SIM_NO_JIT="1")
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True,
                         text=True, timeout=slack(120.0))
    assert out.returncode == 0, out.stderr
    np.testing.assert_allclose(np.array(json.loads(out.stdout)), jitted, rtol=1e-12, atol=1e-12)
