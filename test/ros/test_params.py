"""The simulator node's parameter validation, without ROS: every problem is listed at once,
in words that name the parameter (marine_sim.ros.params is ROS-free)."""
import pytest

from marine_sim.ros import params as P


def problems(**values):
    with pytest.raises(P.ParameterError) as e:
        P.validate(values)
    return e.value.problems


def test_the_defaults_validate_into_the_runner_config():
    cfg = P.validate({})
    rc = P.runner_config(cfg)
    assert (cfg.vehicle, cfg.backend, cfg.autopilot) == ("uris", "sim", "none")
    assert rc.rate == cfg.rate and rc.command_timeout == cfg.command_timeout > 0
    assert all(e >= 1 for e in rc.events.values())


def test_every_problem_is_reported_together():
    got = problems(rate=50000.0, command_mode="torque", seed=-5)
    assert len(got) == 3
    assert any("`rate`" in p for p in got) and any("`command_mode`" in p for p in got)
    assert any("`seed`" in p for p in got)


def test_a_sensor_rate_must_divide_the_physics_rate():
    (p,) = problems(rate=500.0, **{"imu.rate": 300.0})
    assert "`imu.rate`" in p and "divided by a whole number" in p


@pytest.mark.parametrize("backend", ["can", "mavlink"])
def test_real_thrusters_need_a_hardware_file_and_a_command_timeout(backend):
    (p,) = problems(backend=backend)
    assert "`hardware`" in p
    (p,) = problems(backend=backend, hardware="bluerov2_heavy_dronecan", command_timeout=0.0)
    assert "`command_timeout` must be > 0" in p
    assert P.validate({"backend": backend, "hardware": "x", "command_timeout": 0.2}) \
        .command_timeout == 0.2


def test_a_hardware_backend_keeps_its_command_timeout_at_run_time():
    spec = next(s for s in P.core_specs() if s.name == "command_timeout")
    assert P.runtime_problems(spec, 0.2, "can") == []
    (p,) = P.runtime_problems(spec, 0.0, "mavlink")
    assert "`command_timeout` must be > 0 with backend mavlink" in p
    assert P.runtime_problems(spec, 0.0, "sim") == []               # 0 = never, simulated only
    assert P.runtime_problems(spec, -1.0, "sim") and P.runtime_problems(spec, "x", "can")


def test_an_autopilot_excludes_lockstep_and_a_hardware_backend():
    (p,) = problems(autopilot="px4", lockstep=True)
    assert "`lockstep` and `autopilot`" in p
    (p,) = problems(autopilot="ardupilot", backend="can", hardware="bluerov2_heavy_dronecan")
    assert "`autopilot`" in p and "exclude" in p


def test_a_wrong_type_is_one_clear_message():
    (p,) = problems(real_time_factor="fast")
    assert "`real_time_factor`" in p


def test_no_slew_limit_and_no_time_between_cycles_is_not_nan():
    """inf x 0 would be NaN, and a NaN step would pass every clip (rint(NaN) as int64 is
    -2^63: full reverse after the encoders' clamps)."""
    import numpy as np

    from marine_sim.backends.shaping import limit_fractions

    f = limit_fractions(np.array([0.5, -0.2]), np.zeros(2), np.ones(2),
                        np.array([np.inf, 2.0]), 0.0)
    assert f.tolist() == [0.5, 0.0]
    f = limit_fractions(np.array([0.5, -0.2]), np.zeros(2), np.ones(2),
                        np.array([np.inf, 2.0]), 0.05)
    assert f.tolist() == pytest.approx([0.5, -0.1])


def test_seabed_slope_and_friction_reach_the_simulator():
    from marine_sim.core.seabed import Seabed
    from marine_sim.runtime.runner import Runner
    from marine_sim.vehicle.file import load_vehicle

    cfg = P.validate({"seabed_depth": 20.0, "seabed_slope": [0.1, -0.05],
                      "seabed_friction": 0.5})
    r = Runner(load_vehicle("uris"), P.runner_config(cfg))
    assert r.sim.environment.seabed == Seabed(20.0, 0.1, -0.05, friction=0.5)
    assert P.runner_config(P.validate({})).seabed_depth == float("inf")      # 0 = none
    (p,) = problems(seabed_slope=[0.1])
    assert "`seabed_slope`" in p


def test_autopilot_map_needs_an_autopilot():
    (p,) = problems(autopilot_map="config/autopilot/hippocampus_uuv_x.yaml")
    assert "`autopilot_map`" in p
    assert P.validate({"autopilot": "px4", "autopilot_map": "m.yaml"}).autopilot_map == "m.yaml"


def test_every_runner_setting_is_the_parameter_of_its_name():
    """runner_config copies each RunnerConfig field from the node's field of the same name:
    a changed parameter arrives changed (none is left at RunnerConfig's default)."""
    from dataclasses import fields

    from marine_sim.runtime.runner import RunnerConfig

    changed = {"rate": 400.0, "integration_step": 0.00125, "command_mode": "rpm",
               "command_timeout": 0.25, "real_time_factor": 2.0, "lockstep": True,
               "lockstep_rate": 40.0, "lockstep_timeout": 3.0, "lockstep_inputs": "fins/cmd, a",
               "duration": 7.0, "initial_pose": [1.0, 2.0, 3.0, 0.1, 0.2, 0.3],
               "current": [0.1, 0.2, 0.3], "water_density": 1000.0, "gravity": 9.8, "seed": 4,
               "seabed_depth": 30.0, "seabed_slope": [0.1, 0.2], "seabed_friction": 2.0,
               "imu.rate": 80.0, "sea": "parameters", "waves_spectrum": "regular"}
    rc = P.runner_config(P.validate(changed))
    default = RunnerConfig(rate=1.0, integration_step=1.0)
    same = [f.name for f in fields(RunnerConfig) if getattr(rc, f.name) == getattr(default, f.name)]
    assert same == []
    assert (rc.integration_step, rc.lockstep_every, rc.lockstep_inputs) == \
        (0.00125, 10, ("fins/cmd", "a"))
    assert rc.sensors["imu"]["rate"] == 80.0 and rc.events["imu"] == 5


def test_sea_parameters_build_the_runner_sea_and_are_refused_where_they_cannot_act():
    import math

    from marine_sim.core.simulator import Simulator  # noqa: F401 (the runner builds one)
    from marine_sim.runtime.runner import Runner
    from marine_sim.vehicle.file import load_vehicle

    assert P.runner_config(P.validate({})).sea is None          # the vehicle file's sea
    cfg = P.validate({"sea": "parameters", "waves_spectrum": "jonswap", "waves_hs": 1.5,
                      "waves_tp": 6.0, "waves_spreading": 4.0, "waves_directions": 5,
                      "waves_seed": 3, "wind_speed": 7.0, "wind_gusts": "none",
                      "current_time_constant": 300.0, "current": [0.2, 0.0, 0.0]})
    sea = P.runner_config(cfg).sea
    assert (sea.waves.hs, sea.waves.tp, sea.waves.spreading, sea.waves.directions,
            sea.waves.seed) == (1.5, 6.0, 4.0, 5, 3)
    assert sea.wind.speed == 7.0 and sea.wind.gusts is None
    assert sea.current_variation.time_constant == 300.0
    env = Runner(load_vehicle("otter"), P.runner_config(cfg)).sim.environment
    assert env.waves == sea.waves and env.wind == sea.wind
    assert env.current_variation == sea.current_variation and env.current[0] == 0.2
    # long-crested by default: one direction whatever waves_directions says
    one = P.validate({"sea": "parameters", "waves_spectrum": "regular"}).sea_override
    assert one.waves.directions == 1 and one.waves.spreading is None and one.wind is None
    for values, message in [
            ({"waves_hs": 2.0}, "`waves_hs` is set but `sea` is vehicle"),
            ({"wind_speed": 5.0}, "`wind_speed` is set but `sea` is vehicle"),
            ({"sea": "parameters", "waves_tp": 3.0},
             "`waves_tp` is set but `waves_spectrum` leaves the waves off"),
            ({"sea": "parameters", "current_speed_sigma": 0.2},
             "`current_speed_sigma` is set but `current_time_constant` leaves"),
            ({"sea": "parameters", "waves_spectrum": "bretschneider"}, "must be one of"),
            ({"sea": "parameters", "waves_spectrum": "jonswap", "waves_hs": math.nan},
             "`waves_hs` must be finite"),
            ({"sea": "parameters", "world": "fleet"}, "exclude each other")]:
        with pytest.raises(P.ParameterError, match=message.replace("`", ".")):
            P.validate(values)
