"""World files: the shipped ones load; each kind of bad entry is refused in one line naming it."""
from __future__ import annotations

import math

import pytest
import yaml

from marine_sim.errors import WorldFileError
from marine_sim.vehicle.world import load_world, shipped_worlds


def write(tmp_path, text: str):
    p = tmp_path / "w.yaml"
    p.write_text(text)
    return p


def refused(tmp_path, text: str) -> str:
    with pytest.raises(WorldFileError) as e:
        load_world(write(tmp_path, text))
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def test_the_shipped_fleet_has_three_vehicles_at_their_start_poses():
    assert {"fleet", "ardusub_pair"} <= set(shipped_worlds())
    w = load_world("fleet")
    assert w.frame == "world"
    assert [v.name for v in w.vehicles] == ["rov1", "rov2", "auv"]
    assert [v.vehicle.name for v in w.vehicles] == ["bluerov2_heavy", "bluerov2_heavy", "uris"]
    assert w.vehicles[2].start == (0.0, 5.0, 1.0, 1.57)
    assert w.environment.seabed_depth == 20.0 and w.environment.water_density == 1025.0
    assert all(v.autopilot is None and v.hardware is None for v in w.vehicles)
    assert w.vehicles[0].mode == w.vehicles[0].vehicle.actuators.default_mode
    pair = load_world("ardusub_pair")
    assert [(v.autopilot.type, v.autopilot.instance) for v in pair.vehicles[:2]] == \
        [("ardupilot", 0), ("ardupilot", 1)]
    assert pair.vehicles[2].autopilot is None


def test_defaults_and_a_full_entry(tmp_path):
    w = load_world(write(tmp_path, """
vehicles:
  - name: a
    vehicle: uris
    start: [1, 2, 3, 0.5]
    command_mode: rpm
    autopilot: {type: px4, instance: 2}
environment: {current: [0.1, 0, 0], gnss_origin: [63.4, 10.4, 5.0]}
"""))
    assert w.frame == "world" and w.environment.seabed_depth == math.inf
    assert w.environment.current == (0.1, 0.0, 0.0)
    assert w.environment.gnss_origin == (63.4, 10.4, 5.0)
    v = w.vehicles[0]
    assert v.mode == "rpm" and v.autopilot.type == "px4" and v.autopilot.instance == 2


def test_two_vehicles_of_one_name_are_refused(tmp_path):
    msg = refused(tmp_path, """
vehicles:
  - {name: rov1, vehicle: uris, start: [0, 0, 1, 0]}
  - {name: rov1, vehicle: uris, start: [5, 0, 1, 0]}
""")
    assert "vehicles[1] (rov1).name" in msg and "duplicate" in msg and "vehicles[0]" in msg


def test_an_unknown_vehicle_file_is_refused(tmp_path):
    msg = refused(tmp_path, """
vehicles:
  - {name: a, vehicle: bluerov3, start: [0, 0, 1, 0]}
""")
    assert "vehicles[0] (a).vehicle" in msg and "bluerov3" in msg


def test_overlapping_autopilot_instances_are_refused(tmp_path):
    msg = refused(tmp_path, """
vehicles:
  - {name: a, vehicle: bluerov2_heavy, start: [0, 0, 1, 0], autopilot: {type: ardupilot}}
  - {name: b, vehicle: bluerov2_heavy, start: [3, 0, 1, 0],
     autopilot: {type: ardupilot, instance: 0}}
""")
    assert "vehicles[1] (b).autopilot.instance" in msg and "vehicles[0] (a)" in msg


def test_a_start_below_the_seabed_is_refused(tmp_path):
    msg = refused(tmp_path, """
environment: {seabed_depth: 10}
vehicles:
  - {name: a, vehicle: uris, start: [0, 0, 1, 0]}
  - {name: deep, vehicle: uris, start: [0, 0, 12, 0]}
""")
    assert "vehicles[1] (deep).start" in msg and "seabed" in msg


@pytest.mark.parametrize("entry, key", [
    ("{name: a, vehicle: uris, start: [0, 0, 1]}", "vehicles[0] (a).start"),
    ("{name: a, vehicle: uris, start: [0, 0, 1, 0], strat: 1}", "vehicles[0] (a).strat"),
    ("{name: 1a, vehicle: uris, start: [0, 0, 1, 0]}", "vehicles[0]"),
    ("{name: a/b, vehicle: uris, start: [0, 0, 1, 0]}", "vehicles[0] (a/b).name"),
    ("{name: a, vehicle: uris, start: [0, 0, 1, 0], command_mode: amps}",
     "vehicles[0] (a).command_mode"),
    ("{name: a, vehicle: uris, start: [0, 0, 1, 0], autopilot: {type: inav}}",
     "vehicles[0] (a).autopilot.type"),
    ("{name: world, vehicle: uris, start: [0, 0, 1, 0]}", "vehicles[0] (world).name"),
])
def test_a_bad_entry_names_its_key(tmp_path, entry, key):
    assert key in refused(tmp_path, f"vehicles:\n  - {entry}\n")


def test_a_vehicle_path_is_relative_to_the_world_file(tmp_path):
    from marine_sim.vehicle.file import config_dir

    raw = yaml.safe_load((config_dir() / "uris.yaml").read_text())
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(raw))
    w = load_world(write(tmp_path, "vehicles:\n  - {name: a, vehicle: mine.yaml, "
                                   "start: [0, 0, 1, 0]}\n"))
    assert w.vehicles[0].vehicle.name == "uris"
