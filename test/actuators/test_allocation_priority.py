"""Allocation priority under saturation: an underactuated, fin-steered
vehicle must not deadlock when the wanted yaw moment is beyond what the fins give at the current
speed -- surge comes first, the fins give what they can, the rest is reported unachieved.
Fully actuated vehicles keep the direction of the wanted wrench (see test_actuators_vehicles)."""
import numpy as np
import pytest

from marine_sim.actuators import allocate
from marine_sim.actuators import inverse as inv
from marine_sim.core.simulator import Simulator
from marine_sim.vehicle.file import load_vehicle

RHO = 1025.0


@pytest.fixture(scope="module")
def remus():
    return load_vehicle("remus100")


def _rudder_yaw_max(veh, speed):
    """Closed form: yaw moment of the rudder at its deflection limit in straight flow U.

    Lift L = 1/2 rho A cl_alpha delta U^2 (linear below stall), acting at x_f (aft, < 0) along
    -y for positive delta, so N = x_f * Y = -x_f * L (bow to starboard for positive delta)."""
    fin = next(f for f in veh.raw["fins"] if f["name"] == "rudder")
    delta = min(fin["max_deflection"], fin["stall_angle"])
    lift = 0.5 * RHO * fin["area"] * fin["cl_alpha"] * delta * speed ** 2
    return -fin["position"][0] * lift, delta


def test_remus_surge_first_when_yaw_is_beyond_the_fins(remus):
    speed = 0.1
    res = allocate(remus.actuators, [10.0, 0, 0, 0, 0, 2.0], speed=speed)
    lo, hi = inv.force_range(remus.actuators, 0, "thrust", speed * (1 - 0.056), RHO)
    assert hi > 10.0          # the propeller alone can give the wanted surge
    n_max, delta_max = _rudder_yaw_max(remus, speed)
    assert n_max < 0.01 < 2.0  # ... but the rudder gives far less than 2 N m at 0.1 m/s
    # surge met (the rudder's drag at 0.1 m/s is < 1 mN), rudder at its limit, the rest reported
    assert res.achieved[0] == pytest.approx(10.0, abs=1e-3)
    assert res.fin_angle[0] == pytest.approx(delta_max, rel=1e-6)
    assert res.saturated[1]
    assert res.achieved[5] == pytest.approx(n_max, rel=1e-2)
    assert res.unachieved[5] == pytest.approx(2.0 - n_max, rel=1e-3)
    assert res.scale < 1.0


def test_remus_direction_keeping_on_request_still_available(remus):
    # priority "" = one level: the achieved wrench is lambda * (reachable part of) the wanted one
    res = allocate(remus.actuators, [10.0, 0, 0, 0, 0, 2.0], speed=0.1, priority="")
    assert res.scale < 0.05 and res.achieved[0] < 0.5


def test_priority_argument_checked(remus):
    with pytest.raises(ValueError, match="priority"):
        allocate(remus.actuators, [1.0, 0, 0, 0, 0, 0], priority="XQ")


def test_remus_cmd_wrench_does_not_stall(remus):
    """8 s of [10, 0, 0, 0, 0, 2] through the allocator at the current speed (as the simulator's
    cmd_wrench path does): the vehicle speeds up (before the fix it crept 0.12 m)."""
    sim = Simulator(remus, integration_step=0.01)
    sim.reset()
    surge = []
    for _ in range(80):
        u = float(sim.state.nu[0])
        res = allocate(remus.actuators, [10.0, 0, 0, 0, 0, 2.0], speed=u)
        surge.append(res.achieved[0])
        sim.set_thruster_commands(res.command, res.mode)
        sim.set_fin_commands(res.fin_angle)
        sim.advance(0.1)
    st = sim.state
    assert min(surge) > 9.9          # the wanted surge is given at every speed
    # 10 N on m + X_udot = 31.9 kg (plus the 1 s propeller lag, little drag at these speeds)
    # is ~2 m/s after 8 s without drag; direction-keeping crept to 0.26 m/s and 1.8 m
    assert st.nu[0] > 0.8
    assert np.linalg.norm(st.position[:2]) > 4.0
    assert st.nu[5] > 0.0 and st.euler[2] > 0.0   # and it turns to starboard, as wanted
