"""The vehicle file's environment, wind-load and wave-excitation sections, and the runner taking
the file's sea."""
import copy
import math

import numpy as np
import pytest

from marine_sim.errors import VehicleFileError
from marine_sim.vehicle.file import load_vehicle, parse_vehicle


def otter_raw(**sections):
    raw = copy.deepcopy(dict(load_vehicle("otter").raw))
    raw.update(sections)
    return raw


def test_otter_file_has_wind_loads_and_no_environment():
    veh = load_vehicle("otter")
    assert veh.environment is None
    w = veh.hull.wind_loads
    assert (w.frontal_area, w.lateral_area, w.length) == (0.38, 0.70, 2.0)
    assert w.angles is None and w.cx == (0.7,)
    assert veh.hull.wave_box is None and veh.hull.force_rao is None


def test_environment_section_and_runner():
    from marine_sim.runtime.runner import Runner, RunnerConfig

    raw = otter_raw(environment={"waves": {"hs": 0.5, "tp": 4.0, "seed": 2},
                                 "wind": {"speed": 5.0}})
    veh = parse_vehicle(raw, "otter+sea")
    assert veh.environment.waves.hs == 0.5 and veh.environment.wind.speed == 5.0
    runner = Runner(veh, RunnerConfig(rate=100.0, integration_step=0.01, water_density=1000.0))
    env = runner.sim.environment
    assert env.waves == veh.environment.waves and env.water_density == 1000.0
    runner.sim.advance(0.5)
    assert runner.sim.wave_elevation != 0.0


def test_wave_excitation_sections():
    veh = parse_vehicle(otter_raw(wave_excitation={"box": {"length": 2.0, "beam": 0.4,
                                                           "draft": 0.2, "center_x": -0.2}}),
                        "otter")
    assert veh.hull.wave_box.center_x == -0.2
    rao = {"frequencies": [0.5, 1.0], "headings": [0.0, math.pi],
           "amplitude": np.ones((6, 2, 2)).tolist(), "phase": np.zeros((6, 2, 2)).tolist()}
    veh = parse_vehicle(otter_raw(wave_excitation={"rao": rao}), "otter")
    assert veh.hull.force_rao.amplitude.shape == (6, 2, 2)
    bad = dict(rao, amplitude=np.ones((6, 2)).tolist())
    with pytest.raises(VehicleFileError, match=r"wave_excitation\.rao\.amplitude.*6 x 2 x 2"):
        parse_vehicle(otter_raw(wave_excitation={"rao": bad}), "otter")
    with pytest.raises(VehicleFileError, match="either `box` or `rao`"):
        parse_vehicle(otter_raw(wave_excitation={}), "otter")
    rov = copy.deepcopy(dict(load_vehicle("bluerov2_heavy").raw))
    rov["wave_excitation"] = {"box": {"length": 1, "beam": 1, "draft": 1}}
    with pytest.raises(VehicleFileError, match="only a surface craft"):
        parse_vehicle(rov, "rov")


def test_wind_load_section_errors():
    with pytest.raises(VehicleFileError, match=r"wind_loads.*either `coefficients`"):
        parse_vehicle(otter_raw(wind_loads={"frontal_area": 1, "lateral_area": 1, "length": 1}),
                      "otter")
    table = {"angles": [0.0, 1.0, 4.0], "cx": [0, 0, 0], "cy": [0, 0, 0], "cn": [0, 0, 0]}
    with pytest.raises(VehicleFileError, match=r"wind_loads\.table\.angles"):
        parse_vehicle(otter_raw(wind_loads={"frontal_area": 1, "lateral_area": 1, "length": 1,
                                            "table": table}), "otter")
    with pytest.raises(VehicleFileError, match=r"environment\.waves"):
        parse_vehicle(otter_raw(environment={"waves": {"hs": 1.0, "tp": 5.0,
                                                       "spectrum": "pm"}}), "otter")
