"""One YAML loader and one error family for every data file: a vehicle, hardware, channel-map
or campaign file that is not valid YAML, or has an unknown key, raises the error of its own
kind (all ConfigFileError), naming the file, the key or the line and column."""
from __future__ import annotations

import pytest

from marine_sim import schema
from marine_sim.actuators import parse_actuators
from marine_sim.autopilot.channel_map import load_channel_map
from marine_sim.backends.hardware import load_hardware
from marine_sim.campaign.checks import SpecError
from marine_sim.campaign.spec import load_spec
from marine_sim.errors import (ChannelMapError, ConfigFileError, HardwareFileError,
                               VehicleFileError)
from marine_sim.vehicle.file import load_vehicle

BROKEN = "name: x\nrigid_body: [1, 2\n"          # an unclosed flow sequence: line 3, column 1


def _load(kind, path):
    if kind == "vehicle":
        return load_vehicle(path)
    if kind == "hardware":
        return load_hardware(path)
    if kind == "channel map":
        return load_channel_map(path, "ardupilot", load_vehicle("bluerov2_heavy"))
    return load_spec(path)


@pytest.mark.parametrize("kind, error", [("vehicle", VehicleFileError),
                                         ("hardware", HardwareFileError),
                                         ("channel map", ChannelMapError),
                                         ("campaign", SpecError)])
def test_a_yaml_syntax_error_is_its_file_kinds_error_with_line_and_column(tmp_path, kind,
                                                                          error):
    path = tmp_path / "broken.yaml"
    path.write_text(BROKEN)
    with pytest.raises(error) as err:
        _load(kind, path)
    assert isinstance(err.value, ConfigFileError)
    assert str(err.value).startswith(f"{path}: not valid YAML (line 3, column 1)")


@pytest.mark.parametrize("kind, error, text, key", [
    ("hardware", HardwareFileError,
     "vehicle: bluerov2_heavy\nbackend: can\nthrusters: []\ncomand_rate: 50\n", "comand_rate"),
    ("channel map", ChannelMapError, "vehicle: bluerov2_heavy\nardupilto: {}\n", "ardupilto"),
])
def test_an_unknown_key_is_its_file_kinds_error(tmp_path, kind, error, text, key):
    path = tmp_path / "file.yaml"
    path.write_text(text)
    with pytest.raises(error, match=f"{key}: unknown key"):
        _load(kind, path)


def test_a_hardware_file_naming_a_bad_vehicle_says_both(tmp_path):
    """The vehicle's own problem, inside the hardware file's error at its `vehicle` key."""
    bad = tmp_path / "veh.yaml"
    bad.write_text("name: v\n")
    hw = tmp_path / "hw.yaml"
    hw.write_text(f"vehicle: {bad}\nbackend: can\ncan: {{interface: virtual, channel: x}}\n"
                  "thrusters: [{name: t1, index: 0}]\n")
    with pytest.raises(HardwareFileError, match=rf"hw.yaml: vehicle: {bad}: rigid_body: missing"):
        load_hardware(hw)


def test_sections_parsed_on_their_own_are_vehicle_file_errors():
    """The actuator and sensor parsers are vehicle-file sections: outside any loader the
    validators raise VehicleFileError."""
    with pytest.raises(VehicleFileError, match="thrusters"):
        parse_actuators({"thrusters": "not a list"}, "veh.yaml")
    with schema.reading(HardwareFileError), pytest.raises(HardwareFileError):
        schema.number("x", "command_rate", "hw.yaml")
