"""``python -m marine_sim.cli.<module>`` runs its commands as ``marine-sim`` does: the same
refusal, on one stderr line naming the command, and the same exit code (in-process: the entry
functions the console script and ``-m`` call)."""
from __future__ import annotations

import pytest

from marine_sim.cli import hardware, hil, main, world


@pytest.mark.parametrize("module, argv, command", [
    (world, ["no_such_world"], "world"),
    (world, ["no_such_world", "--command", "rov1=1"], "world"),   # its own --command option
    (hil, ["no_such_vehicle", "--autopilot", "px4"], "hil"),
])
def test_a_module_entry_refuses_as_marine_sim_does(capsys, module, argv, command):
    assert module.main(argv) == 2
    alone = capsys.readouterr().err
    assert main.main([command] + argv) == 2
    assert capsys.readouterr().err == alone
    assert alone.startswith(f"marine-sim {command}: error: ") and alone.count("\n") == 1
    assert "no_such" in alone


def test_the_hardware_module_names_its_command_first(capsys):
    argv = ["thruster-test", "no_such_rig", "--thruster", "t1", "--thrust", "1", "--arm"]
    assert hardware.main(argv) == main.main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0] == err[1] and err[0].startswith("marine-sim thruster-test: error: ")
