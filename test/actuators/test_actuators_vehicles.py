"""Allocation and the shipped vehicles' actuators: B allocate(tau) = tau, saturation keeps the
direction, URIS / BlueROV2 Heavy / REMUS / Otter, T200 data, ArduSub factor signs, the allocate
CLI, and vehicle-level behaviour through the Simulator."""
import argparse
import io
import json
import math
from contextlib import redirect_stdout

import numpy as np
import pytest

from marine_sim.actuators import allocate
from marine_sim.actuators import inverse as inv
from marine_sim.actuators import t200
from marine_sim.vehicle.file import load_vehicle

RHO = 1025.0


@pytest.fixture(scope="module")
def vehicles():
    return {n: load_vehicle(n) for n in ("uris", "bluerov2_heavy", "remus100", "otter")}


# ----------------------------------------------------------------------------- allocation
def _without_reaction_torque(veh):
    import copy

    from marine_sim.actuators import parse_actuators

    raw = copy.deepcopy(veh.raw)
    for t in raw["thrusters"]:
        t["spin"] = 0
    return parse_actuators(raw, "no_reaction.yaml")


@pytest.mark.parametrize("mode", ["thrust", "rpm", "voltage", "pwm"])
def test_bluerov2_allocation_exact_inside_limits(vehicles, mode):
    rng = np.random.default_rng(1)
    plain = _without_reaction_torque(vehicles["bluerov2_heavy"])
    b = plain.configuration_matrix
    _, s, vt = np.linalg.svd(b)
    null = vt[6:]
    shipped = vehicles["bluerov2_heavy"].actuators
    for _ in range(5):
        tau = rng.uniform(-1, 1, 6) * np.array([20, 20, 20, 2, 2, 2])
        res = allocate(plain, tau, mode=mode)
        assert res.scale == 1.0 and not res.saturated.any()
        np.testing.assert_allclose(b @ res.thrust, tau, atol=1e-9)
        np.testing.assert_allclose(res.achieved, tau, atol=1e-9)   # forward chain at commands
        # minimum norm (equal weights, equal ranges): thrust is orthogonal to null(B)
        np.testing.assert_allclose(null @ res.thrust, 0, atol=1e-9)
        # with the propeller reaction torques (sign-dependent Q/T): the forward chain still
        # meets tau exactly after the correction passes
        res = allocate(shipped, tau, mode=mode)
        assert res.scale == 1.0
        np.testing.assert_allclose(res.achieved, tau, atol=1e-8)


def test_saturation_keeps_direction(vehicles):
    act = vehicles["bluerov2_heavy"].actuators
    b = act.configuration_matrix
    tau = np.array([400.0, -150.0, 250.0, 5.0, -3.0, 20.0])
    res = allocate(act, tau, mode="voltage")
    assert 0 < res.scale < 1 and res.saturated.any()
    np.testing.assert_allclose(res.achieved, res.scale * tau, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(res.unachieved, (1 - res.scale) * tau, rtol=1e-6, atol=1e-6)
    for i in range(act.n_thrusters):
        lo, hi = inv.force_range(act, i, "voltage", 0.0, RHO)
        assert lo - 1e-9 <= res.thrust[i] <= hi + 1e-9
    # better than scaling the unconstrained solution down until it fits
    u0 = np.linalg.pinv(b) @ tau
    ranges = [inv.force_range(act, i, "voltage", 0.0, RHO) for i in range(act.n_thrusters)]
    lam0 = min(hi / u if u > 0 else lo / u for u, (lo, hi) in zip(u0, ranges) if u != 0)
    assert res.scale >= lam0 - 1e-9


def test_uris_four_dof(vehicles):
    act = vehicles["uris"].actuators
    tau = np.array([10.0, 3.0, -8.0, 0.5, 1.0, 2.0])  # Y and K are not actuated
    res = allocate(act, tau)
    np.testing.assert_allclose(res.achieved[[0, 2, 4, 5]], tau[[0, 2, 4, 5]], atol=1e-9)
    np.testing.assert_allclose(res.unachieved[[1, 3]], tau[[1, 3]], atol=1e-9)
    # by hand: T1 + T2 = X, N = rx dy - ry dx = 0.25 (T1 - T2) (T1 port, y = -0.25),
    # r x d for T3 at (0.25, 0, 0), d = (0, 0, -1): M = rz dx - rx dz = 0.25
    t = res.thrust
    assert t[0] + t[1] == pytest.approx(10.0) and 0.25 * (t[0] - t[1]) == pytest.approx(2.0)
    assert -(t[2] + t[3]) == pytest.approx(-8.0) and 0.25 * (t[2] - t[3]) == pytest.approx(1.0)
    assert res.scale == 1.0


def test_otter_surge_yaw_and_asymmetric_saturation(vehicles):
    act = vehicles["otter"].actuators
    res = allocate(act, [150.0, 0, 0, 0, 0, 20.0], dof_mask="XN")
    t = res.thrust
    assert t[0] + t[1] == pytest.approx(150.0) and 0.395 * (t[0] - t[1]) == pytest.approx(20.0)
    # full reverse: each propeller gives at most k_neg n_min^2 = 0.25444 * 16.192^2 = 66.7 N
    res = allocate(act, [-500.0, 0, 0, 0, 0, 0], dof_mask="XN")
    assert res.scale < 1 and res.saturated.all()
    assert res.achieved[0] == pytest.approx(-2 * 0.25444 * 16.192 ** 2, rel=1e-6)
    assert res.achieved[5] == pytest.approx(0.0, abs=1e-9)


def test_remus_fins_need_speed(vehicles):
    act = vehicles["remus100"].actuators
    tau = np.array([8.0, 0, 0, 0, -0.5, 1.0])
    still = allocate(act, tau, speed=0.0, dof_mask="XMN")
    assert np.all(still.fin_angle == 0) and still.unachieved[5] == pytest.approx(1.0)
    moving = allocate(act, tau, speed=1.5, dof_mask="XMN", mode="rpm")
    assert moving.scale == 1.0
    np.testing.assert_allclose(moving.achieved[[0, 4, 5]], tau[[0, 4, 5]], atol=1e-7)
    # positive N (bow to starboard) needs positive rudder; negative M (nose down) positive
    # stern plane under the PVS sign conventions
    assert moving.fin_angle[0] > 0 and moving.fin_angle[1] > 0
    assert np.all(np.abs(moving.fin_angle) <= np.radians(15) + 1e-12)


def test_allocation_command_round_trip_with_inflow(vehicles):
    act = vehicles["remus100"].actuators
    res = allocate(act, [10.0, 0, 0, 0, 0, 0], speed=1.2, dof_mask="X", mode="rpm",
                   use_fins=False)
    va = 1.2 * (1 - 0.056)
    f, q, n = inv.steady_output(act, 0, res.command[0], "rpm", va, RHO)
    assert f == pytest.approx(10.0, rel=1e-9)
    # analysis: (1 - t) rho D^4 (K_T0 n^2 + slope (Va/D) n) = 10 for n > 0
    d, kt0, slope = 0.14, 0.4566, -0.41737
    a, b, c = RHO * d ** 4 * kt0, RHO * d ** 3 * slope * va, 10.0 / 0.9
    n_hand = (-b + math.sqrt(b * b + 4 * a * c)) / (2 * a)
    assert res.n[0] == pytest.approx(n_hand, rel=1e-9)


# ----------------------------------------------------------------------------- shipped data
def test_bluerov2_signs_match_ardusub_factors(vehicles):
    # AP_Motors6DOF.cpp (docs/sources.md), Vectored_6DOF: (roll, pitch, yaw, throttle, forward, lateral)
    factors = [(0, 0, 1, 0, -1, 1), (0, 0, -1, 0, -1, -1), (0, 0, -1, 0, 1, 1),
               (0, 0, 1, 0, 1, -1), (1, -1, 0, -1, 0, 0), (-1, -1, 0, -1, 0, 0),
               (1, 1, 0, -1, 0, 0), (-1, 1, 0, -1, 0, 0)]
    b = vehicles["bluerov2_heavy"].actuators.configuration_matrix
    for i, (roll, pitch, yaw, thr, fwd, lat) in enumerate(factors):
        col = b[:, i]
        sg = lambda x: 0 if abs(x) < 0.05 else int(np.sign(x))  # noqa: E731 (reaction ~0.006)
        got = [sg(col[3]), sg(col[4]), sg(col[5]), -sg(col[2]), sg(col[0]), sg(col[1])]
        assert got == [roll, pitch, yaw, thr, fwd, lat], f"motor {i + 1}"
    assert vehicles["bluerov2_heavy"].actuators.rank == 6


def test_t200_bollard_coefficients():
    for supply in (12.0, 16.0):
        kf, kr = t200.bollard_coefficients(supply)
        assert kf == pytest.approx(0.0146, rel=0.02) and kr == pytest.approx(0.0116, rel=0.03)
        assert 0.75 < kr / kf < 0.82  # reverse/forward 75-79 % (T200 data, docs/sources.md)


@pytest.mark.parametrize("supply", [12.0, 16.0])
def test_t200_model_reproduces_data(vehicles, supply):
    act = vehicles["bluerov2_heavy"].actuators
    ci, ai, ri = t200.COLUMNS[supply]
    for row in t200.TABLE:
        v = (row[0] - 1500) / 400 * supply       # ideal ESC
        f, q, n = inv.steady_output(act, 0, v, "voltage", 0.0, RHO)
        rpm, kgf = row[ri], row[ci]
        if abs(rpm) >= 1000:
            assert 60 * n == pytest.approx(rpm, rel=0.06), row[0]
            assert f / t200.KGF == pytest.approx(kgf, rel=0.17, abs=0.1), row[0]  # 17 % or 1 N
        else:
            assert abs(60 * n) < 450 and abs(f / t200.KGF) < 0.05
        # battery current |u| i (ESC as a buck converter)
        if abs(row[ai]) >= 3:
            cur = abs(row[0] - 1500) / 400 * inv.command_for_force(
                act, 0, f, "voltage").current
            assert abs(cur) == pytest.approx(row[ai], rel=0.12)


def test_t200_fit_matches_shipped_parameters(vehicles):
    pytest.importorskip("scipy")
    kk, r, cqf, cqr, dz, b = t200.fit()
    t1 = vehicles["bluerov2_heavy"].actuators.thrusters[0]
    assert t1.motor.motor_constant == pytest.approx(kk, rel=0.01)
    assert t1.motor.resistance == pytest.approx(r, rel=0.01)
    assert t1.limits.dead_zone == pytest.approx(dz, rel=0.01)
    assert t1.propeller.torque[0] * RHO == pytest.approx(cqf, rel=0.01)
    assert t1.propeller.torque[1] * RHO == pytest.approx(cqr, rel=0.01)


# ----------------------------------------------------------------------------- CLI
def test_allocate_cli_json():
    from marine_sim.cli import allocate as cli

    parser = argparse.ArgumentParser()
    cli.register(parser.add_subparsers())
    args = parser.parse_args(["allocate", "bluerov2_heavy", "--wrench", "10,0,5,0,0,1",
                              "--mode", "pwm", "--json"])
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert args.func(args) == 0
    out = json.loads(buf.getvalue())
    for key in ("thrust", "rpm", "command", "achieved", "saturated"):
        assert key in out
    assert len(out["thrust"]) == 8 and all(1100 <= c <= 1900 for c in out["command"])
    np.testing.assert_allclose(out["achieved"], [10, 0, 5, 0, 0, 1], atol=1e-6)
    args = parser.parse_args(["allocate", "otter", "--wrench", "100,0,0,0,0,5"])
    with redirect_stdout(io.StringIO()) as text:
        assert args.func(args) == 0
    assert "achieved" in text.getvalue()


@pytest.mark.parametrize("mode, unit", [("thrust", "N"), ("rpm", "rev/min"), ("voltage", "V"),
                                        ("pwm", "us"), ("normalized", "1")])
def test_allocate_cli_table_in_every_mode(mode, unit):
    from marine_sim.cli import allocate as cli

    parser = argparse.ArgumentParser()
    cli.register(parser.add_subparsers())
    args = parser.parse_args(["allocate", "bluerov2_heavy", "--wrench", "20,0,10,0,0,2",
                              "--mode", mode])
    with redirect_stdout(io.StringIO()) as text:
        assert args.func(args) == 0
    assert f"command [{unit}]" in text.getvalue()


# ----------------------------------------------------------------------------- vehicle level
def test_remus_positive_rudder_turns_starboard_and_stern_plane_pitches_down(vehicles):
    from marine_sim.core.simulator import Simulator

    veh = vehicles["remus100"]
    sim = Simulator(veh, integration_step=0.01)
    sim.reset(nu=(1.5, 0, 0, 0, 0, 0), actuator_state=(1200 / 60, 0.0, 0.0))
    sim.set_thruster_commands([1200.0], "rpm")
    sim.set_fin_commands([0.1, 0.0])
    st = sim.step(8.0)
    assert st.nu[5] > 0.02 and st.euler[2] > 0.1          # r > 0, heading to starboard
    sim.reset(nu=(1.5, 0, 0, 0, 0, 0), actuator_state=(1200 / 60, 0.0, 0.0))
    sim.set_fin_commands([0.0, 0.1])
    st = sim.step(3.0)
    assert st.euler[1] < -0.02                            # theta < 0: nose down
    assert abs(st.euler[2]) < 0.01   # only the propeller roll torque couples into yaw


def test_otter_equal_speeds_go_straight_at_damping_speed(vehicles):
    from marine_sim.core.simulator import Simulator

    veh = vehicles["otter"]
    sim = Simulator(veh, integration_step=0.005)
    sim.reset()
    n = 10.0
    sim.set_thruster_commands([60 * n, 60 * n], "rpm")
    st = sim.step(25.0)
    t = veh.actuators.thrusters[0]                        # both alike: T = k n^2 at bollard
    k = sim.environment.water_density * t.propeller.thrust[0] * t.hull_factor[0]
    assert t.propeller.thrust_advance[0] == 0.0           # no inflow term (PVS's Otter)
    thrust = 2 * k * n * n                                # 2 k n^2 [N]
    d_lin = veh.hull.linear_damping[0, 0]
    d_quad = veh.hull.quadratic_damping[0, 0]
    # steady surge: thrust = X_u u + X_u|u| u|u|
    u_hand = (-d_lin + math.sqrt(d_lin ** 2 + 4 * d_quad * thrust)) / (2 * d_quad) \
        if d_quad > 0 else thrust / d_lin
    assert st.nu[0] == pytest.approx(u_hand, rel=2e-3)
    assert abs(st.nu[1]) < 1e-6 and abs(st.nu[5]) < 1e-6 and abs(st.euler[2]) < 1e-6
    np.testing.assert_allclose(st.thrust, [thrust / 2] * 2, rtol=1e-6)


def test_remus_lift_angle_effective_vs_deflection():
    """In a steady turn the tail sees sideslip that opposes the rudder: lift from the effective
    angle of attack turns slower than PVS's lift from the deflection alone; in straight flow
    (no sideslip, no rotation) both give the same fin force."""
    import copy

    from marine_sim.core.simulator import Simulator
    from marine_sim.vehicle.file import parse_vehicle

    base = load_vehicle("remus100")
    raw = copy.deepcopy(base.raw)
    for fin in raw["fins"]:
        fin["lift_angle"] = "deflection"
    pvs = parse_vehicle(raw, "remus100 (lift from the deflection)")
    rates = {}
    for label, veh in (("effective", base), ("deflection", pvs)):
        sim = Simulator(veh, integration_step=0.01)
        sim.reset(position=(0, 0, 20), nu=(1.5, 0, 0, 0, 0, 0))
        sim.set_thruster_commands([1200.0], "rpm")
        sim.set_fin_commands([0.15, 0.0])
        sim.step(40.0)
        rates[label] = sim.state.nu[5]
    assert rates["effective"] > 0 and rates["deflection"] > 1.3 * rates["effective"], rates
    nu = np.array([1.5, 0, 0, 0, 0, 0])            # straight flow: identical forces
    for a, b in zip(base.actuators.fins, pvs.actuators.fins):
        assert a.lift_angle == "effective" and b.lift_angle == "deflection"
    from marine_sim.actuators.allocation import fin_columns

    fa, fb = fin_columns(base.actuators, nu), fin_columns(pvs.actuators, nu)
    np.testing.assert_allclose(fa, fb, rtol=1e-9, atol=1e-12)
