"""Zero thrust is exactly neutral in every output: a pure heave demand on BlueROV2 Heavy asks
nothing of the four horizontal thrusters (their columns of B have no Z, and the four
verticals, alike and symmetric, give pure heave with 5 N each), so each gets exactly 0 N, 0 rpm, 0 V, 0 normalised and the ESC's
neutral 1500 us -- in the allocation, the allocator's own wrapper, ``marine-sim allocate`` and
the setpoints a sink gets -- never the dead-zone edge with the sign of a rounding residue."""
from __future__ import annotations

import json

import numpy as np
import pytest

from marine_sim.actuators import allocate
from marine_sim.runtime.setpoints import setpoints_for_commands
from marine_sim.runtime.wrench import WrenchAllocator
from marine_sim.vehicle.file import load_vehicle

HEAVE = [0.0, 0.0, 20.0, 0.0, 0.0, 0.0]
NEUTRAL = {"thrust": 0.0, "rpm": 0.0, "voltage": 0.0, "pwm": 1500.0, "normalized": 0.0}


@pytest.fixture(scope="module")
def act():
    return load_vehicle("bluerov2_heavy").actuators


def test_the_horizontal_thrusters_have_no_heave_authority(act):
    b = act.configuration_matrix
    assert np.all(b[2, :4] == 0.0) and np.all(np.abs(b[2, 4:]) == 1.0)
    assert b[:, 4:] @ np.full(4, 5.0) == pytest.approx(HEAVE, abs=1e-12)


@pytest.mark.parametrize("mode", sorted(NEUTRAL))
def test_allocation_gives_exact_neutral_without_demand(act, mode):
    a = allocate(act, HEAVE, mode=mode)
    assert a.thrust[:4].tolist() == [0.0] * 4 and a.n[:4].tolist() == [0.0] * 4
    assert a.command[:4].tolist() == [NEUTRAL[mode]] * 4
    if mode in ("pwm", "voltage", "normalized"):
        assert a.voltage[:4].tolist() == [0.0] * 4
    assert a.thrust[4:] == pytest.approx([5.0] * 4, rel=1e-12)     # 20 N over four verticals
    assert np.all(np.signbit(a.thrust[:4]) == False)               # noqa: E712 (+0.0, not -0.0)
    cmds, _fins, _direct = WrenchAllocator(act, mode)(np.array(HEAVE))   # the nodes' wrapper
    assert cmds[:4].tolist() == [NEUTRAL[mode]] * 4


def test_the_sink_setpoints_of_that_allocation_are_neutral(act):
    a = allocate(act, HEAVE, mode="pwm")
    sp = setpoints_for_commands(act, a.command, "pwm")
    assert sp.thrust[:4].tolist() == [0.0] * 4 and sp.unit[:4].tolist() == [0.0] * 4
    assert sp.pwm[:4].tolist() == [1500.0] * 4 and sp.voltage[:4].tolist() == [0.0] * 4


def test_marine_sim_allocate_json_agrees(capsys):
    from marine_sim.cli.main import main

    assert main(["allocate", "bluerov2_heavy", "--wrench", "0,0,20,0,0,0", "--mode", "pwm",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["thrust"][:4] == [0.0] * 4 and out["command"][:4] == [1500.0] * 4
    assert out["voltage"][:4] == [0.0] * 4 and out["rpm"][:4] == [0.0] * 4
