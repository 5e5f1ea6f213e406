"""Per-vehicle parameters in the batched kernel: each row is its own Simulator, bit for bit."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from marine_sim.core.batch import pack_batch, rk4_steps_batch_params
from marine_sim.core.dynamics import rk4_steps_batch
from marine_sim.core.environment import Environment
from marine_sim.core.simulator import Simulator
from marine_sim.vehicle.file import load_vehicle, parse_vehicle


def variants(name, n):
    """n copies of a shipped vehicle with other yaw damping, added mass and thruster gains."""
    base = load_vehicle(name)
    out = []
    for i in range(n):
        raw = copy.deepcopy(dict(base.raw))
        raw["damping"]["linear"][5] *= 1.0 + 0.1 * i
        raw["added_mass"][0] *= 1.0 + 0.05 * i
        for t in raw.get("thrusters", []):
            if isinstance(t.get("limits", {}).get("speed"), float):
                t["limits"]["speed"] *= 1.0 - 0.05 * i
            t["position"] = [p * (1.0 + 0.02 * i) for p in t["position"]]
        out.append(parse_vehicle(raw, f"{name}-{i}"))
    return out


@pytest.mark.parametrize("name, mode, command, fins", [
    ("uris", "thrust", 8.0, ()), ("bluerov2_heavy", "pwm", 1650.0, ()),
    ("remus100", "rpm", 1200.0, (0.2, -0.1))])
def test_each_row_equals_its_own_simulator_bit_for_bit(name, mode, command, fins):
    vehicles = variants(name, 4)
    envs = [Environment(current_ned=(0.1 * i, -0.05 * i, 0.0)) for i in range(4)]
    h, n = 2e-3, 250
    sims, xs, us = [], [], []
    for v, e in zip(vehicles, envs):
        sim = Simulator(v, environment=e, integration_step=h)
        sim.reset(position=(0, 0, 5), nu=(0.5, 0, 0, 0, 0, 0.1))
        sim.set_thruster_commands(np.full(v.actuators.n_thrusters, command), mode)
        if fins:
            sim.set_fin_commands(fins)
        xs.append(sim.state_vector)
        us.append(sim.input_vector)
        sims.append(sim)
    xs, us = np.array(xs), np.array(us)
    ok = np.zeros(4, dtype=np.bool_)
    rk4_steps_batch_params(xs, us, *pack_batch(vehicles, envs, mode), h, n, ok)
    assert ok.all()
    for i, sim in enumerate(sims):
        sim.advance(h * n)
        np.testing.assert_array_equal(xs[i], sim.state_vector)
    assert len({tuple(x) for x in xs}) == 4          # the parameters made them differ


def test_one_parameter_set_gives_the_shared_batch():
    veh = load_vehicle("uris")
    sim = Simulator(veh)
    xs = np.tile(sim.state_vector, (6, 1))
    xs[:, 7] = np.linspace(0, 1, 6)
    us = np.zeros((6, 10))
    us[:, 6:8] = 5.0
    shared, ok1, ok2 = xs.copy(), np.zeros(6, np.bool_), np.zeros(6, np.bool_)
    rk4_steps_batch(shared, us, *sim.kernel_args, 1e-3, 300, ok1)
    rk4_steps_batch_params(xs, us, *pack_batch([veh] * 6, [Environment()] * 6), 1e-3, 300, ok2)
    assert ok1.all() and ok2.all()
    np.testing.assert_array_equal(xs, shared)


def test_a_batch_needs_one_actuator_layout():
    with pytest.raises(ValueError, match="one actuator layout"):
        pack_batch([load_vehicle("uris"), load_vehicle("remus100")], [Environment()] * 2)
