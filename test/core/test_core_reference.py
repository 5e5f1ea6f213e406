"""The compiled actuator and hull-term kernels against the numpy references of
:mod:`marine_sim.core.reference` (written from the typed parts, not the kernels' tables), and
those references against closed forms where one exists."""
from __future__ import annotations

import math

import numpy as np
import pytest

from marine_sim.actuators.kernel import actuator_derivative
from marine_sim.core.kinematics import euler_to_quaternion
from marine_sim.core.reference import (reference_cross_flow, reference_fin, reference_propeller,
                                       reference_surface_restoring, reference_thruster)
from marine_sim.core.simulator import Simulator
from marine_sim.vehicle.file import load_vehicle, shipped_vehicles

RHO = 1025.0
MODES = ("thrust", "rpm", "voltage", "pwm", "normalized")


def _random_point(rng, vehicle, mode):
    """A state/command point: propeller speeds within +-1.2 x their limits (beyond them too,
    for the governor), fin angles, a velocity through the water and commands in the mode's
    unit."""
    act = vehicle.actuators
    n = np.array([rng.uniform(-1.2 * t.limits.speed[1], 1.2 * t.limits.speed[0])
                  for t in act.thrusters])
    delta = np.array([rng.uniform(-f.max_deflection, f.max_deflection) for f in act.fins])
    nu_r = rng.normal(0.0, [1.0, 0.4, 0.3, 0.3, 0.3, 0.3])
    cmd = []
    for t in act.thrusters:
        if mode == "thrust":
            cmd.append(rng.uniform(-60.0, 60.0))
        elif mode == "rpm":
            cmd.append(rng.uniform(-70.0, 70.0) * t.limits.speed[0])
        elif mode == "voltage":
            cmd.append(rng.uniform(-1.2, 1.2) * min(t.limits.voltage, 30.0))
        elif mode == "pwm":
            cmd.append(rng.choice([0.0, rng.uniform(1000.0, 2000.0)], p=[0.1, 0.9]))
        else:
            cmd.append(rng.uniform(-1.3, 1.3))
    fin_cmd = rng.uniform(-0.6, 0.6, len(act.fins))
    return n, delta, nu_r, np.array(cmd), fin_cmd


@pytest.mark.parametrize("name", shipped_vehicles())
def test_actuator_kernel_matches_the_reference_in_every_mode(name):
    """actuator_derivative (thrusters and fins of the vehicle at once) gives the summed
    wrench and the per-actuator rates of reference_thruster / reference_fin, in every command
    mode the vehicle's thrusters accept, over random speeds (limits and governor included),
    velocities, pulses (no pulse included) and fin angles."""
    vehicle = load_vehicle(name)
    act = vehicle.actuators
    rng = np.random.default_rng(7)
    modes_tried = 0
    for mode in MODES:
        if not all(mode in t.modes for t in act.thrusters):
            continue
        modes_tried += 1
        codes = act.modes_array(mode)
        for _ in range(40):
            n, delta, nu_r, cmd, fin_cmd = _random_point(rng, vehicle, mode)
            tau, rates = np.zeros(6), np.zeros(len(n) + len(delta))
            actuator_derivative(act.thr_table, act.fin_table, codes, np.concatenate([n, delta]),
                                np.concatenate([cmd, fin_cmd]), nu_r, RHO, tau, rates)
            want, want_rates = np.zeros(6), []
            for t, ni, ci in zip(act.thrusters, n, cmd):
                wrench, n_dot = reference_thruster(t, ni, mode, ci, nu_r, RHO)
                want += wrench
                want_rates.append(n_dot)
            for f, di, ci in zip(act.fins, delta, fin_cmd):
                wrench, rate = reference_fin(f, di, ci, nu_r, RHO)
                want += wrench
                want_rates.append(rate)
            scale = max(1.0, float(np.abs(want).max()))
            np.testing.assert_allclose(tau, want, rtol=1e-9, atol=1e-9 * scale,
                                       err_msg=f"{name} {mode}")
            np.testing.assert_allclose(rates, want_rates, rtol=1e-9, atol=1e-9,
                                       err_msg=f"{name} {mode}")
    assert modes_tried >= 1


def test_propeller_reference_is_the_bilinear_thrust_law():
    """T = rho (a n|n| + b |n| Va): at bollard (Va = 0) T is quadratic in n, with the
    reverse branch's coefficient for n < 0."""
    t = load_vehicle("bluerov2_heavy").actuators.thrusters[0]
    p = t.propeller
    for n in (3.0, -3.0):
        thrust, _ = reference_propeller(p, n, 0.0, RHO)
        a = p.thrust[0] if n > 0 else p.thrust[1]
        assert thrust == pytest.approx(RHO * a * n * abs(n), rel=1e-15)
        assert reference_propeller(p, 2 * n, 0.0, RHO)[0] == pytest.approx(4 * thrust, rel=1e-12)


def test_thrust_mode_reference_gives_the_commanded_force_within_its_limits():
    """Thrust mode: a reachable force acts as commanded along d, with its moment r x F."""
    t = load_vehicle("bluerov2_heavy").actuators.thrusters[0]
    wrench, _ = reference_thruster(t, 0.0, "thrust", 12.5, np.zeros(6), RHO)
    np.testing.assert_allclose(wrench[:3], 12.5 * t.direction, rtol=1e-12)
    np.testing.assert_allclose(wrench[3:] + t.reaction * _torque_at(t, 12.5) * t.direction,
                               np.cross(t.position, 12.5 * t.direction), rtol=1e-9, atol=1e-12)


def _torque_at(t, force):
    """Shaft torque at bollard of the speed that puts ``force`` on the hull (force > 0)."""
    p = t.propeller
    thrust = force / ((1.0 - p.thrust_deduction) * t.efficiency[0])
    n = math.sqrt(thrust / (RHO * p.thrust[0]))
    return reference_propeller(p, n, 0.0, RHO)[1]


@pytest.mark.parametrize("name", [n for n in shipped_vehicles()
                                  if load_vehicle(n).hull.cross_flow is not None])
def test_cross_flow_kernel_matches_the_reference(name):
    """The cross_flow_drag term of the simulator's force breakdown is reference_cross_flow
    of the velocity (no current: nu_r = nu), PVS end strips as the file says."""
    vehicle = load_vehicle(name)
    sim = Simulator(vehicle)
    rng = np.random.default_rng(3)
    for _ in range(20):
        nu = rng.normal(0.0, [1.0, 0.5, 0.2, 0.2, 0.2, 0.4])
        sim.set_state(position=(0.0, 0.0, 5.0), nu=nu)
        got = sim.force_terms()["cross_flow_drag"]
        want = reference_cross_flow(vehicle.hull.cross_flow, nu, RHO,
                                    end_strips=vehicle.hull.pvs.cross_flow_end_strips)
        if vehicle.hull.pvs.drag_density is not None:
            want *= vehicle.hull.pvs.drag_density / RHO
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


def test_cross_flow_reference_in_pure_sway_is_the_closed_form():
    """With no yaw rate every strip sees v: Y = -1/2 rho T C_D L |v| v, N = 0 (by symmetry)."""
    cf = load_vehicle("otter").hull.cross_flow
    v = 0.7
    out = reference_cross_flow(cf, [0.0, v, 0.0, 0.0, 0.0, 0.0], RHO)
    assert out[1] == pytest.approx(-0.5 * RHO * cf.draft * cf.drag_coefficient * cf.length
                                   * v * v, rel=1e-12)
    assert abs(out[5]) < 1e-9 * abs(out[1])


def test_surface_restoring_kernel_matches_the_reference():
    """A surface craft's restoring term is reference_surface_restoring of its heave, roll and
    pitch (Otter: the centre of flotation aft of the origin couples heave and pitch)."""
    vehicle = load_vehicle("otter")
    hull = vehicle.hull
    assert hull.surface is not None and hull.surface.center_of_flotation_x != 0.0
    sim = Simulator(vehicle)
    for z, roll, pitch in ((0.05, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, 0.0, -0.1),
                           (-0.03, 0.1, 0.05)):
        sim.set_state(position=(0.0, 0.0, z), quaternion=euler_to_quaternion(roll, pitch, 0.3))
        got = sim.force_terms()["restoring"]
        want = reference_surface_restoring(hull, z, roll, pitch, sim.environment.gravity,
                                           sim.environment.water_density,
                                           angles_linear=hull.pvs.restoring_angles_linear)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_surface_restoring_reference_heave_stiffness_is_rho_g_awp():
    """Level and sunk by dz: Z = -rho g A_wp dz (Archimedes for the extra waterplane prism)."""
    hull = load_vehicle("otter").hull
    out = reference_surface_restoring(hull, 0.01, 0.0, 0.0, 9.81, RHO)
    assert out[2] == pytest.approx(-RHO * 9.81 * hull.surface.waterplane_area * 0.01, rel=1e-12)
    assert out[3] == 0.0
