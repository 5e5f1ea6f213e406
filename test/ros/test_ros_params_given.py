"""What a user gives the nodes is what they run with, or they refuse to start and say why.

* A parameter the node does not have (a `-p` typo, a `--params-file` entry) stops it with exit
  code 2 and the nearest known name, like a vehicle-file typo (it used to be ignored: a
  misspelt `vehicle` flew URIS with exit code 0).
* A vehicle (or hardware) file passed as `--params-file` is named for what it is, instead of
  rcl's "Failed to parse global arguments" and a traceback.
* The shipped, commented parameters file (config/ros/params.yaml) loads, and a value changed
  in a copy of it is what the running node reports over its parameter service.
"""
import subprocess
from pathlib import Path

import pytest

from marine_sim.ros import params as P
from support.timing import slack

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / "config" / "ros" / "params.yaml"


# ------------------------------------------------------------------------------ no DDS
def test_an_unknown_name_gets_the_nearest_known_one():
    known = [s.name for s in P.all_specs()]
    (p,) = P.unknown_parameter_problems({"vehicel": 1}, known)
    assert "unknown parameter `vehicel`" in p and "did you mean `vehicle`" in p
    assert P.unknown_parameter_problems({"imu.rate": 1, "use_sim_time": True,
                                         "qos_overrides./odom.publisher.depth": 5}, known) == []


def test_a_vehicle_or_hardware_file_is_no_parameters_file():
    (p,) = P.params_file_problems(["simulator", "--ros-args", "--params-file",
                                   str(ROOT / "config" / "uris.yaml")])
    assert "not a ROS 2 parameters file" in p and "vehicle file" in p and "-p vehicle:=" in p
    hw = ROOT / "config" / "hardware" / "bluerov2_heavy_dronecan.yaml"
    (p,) = P.params_file_problems(["x", "--ros-args", "--params-file", str(hw)])
    assert "-p hardware:=" in p
    (p,) = P.params_file_problems(["x", "--ros-args", "--params-file", "/no/such.yaml"])
    assert "No such file" in p
    assert P.params_file_problems(["x", "--ros-args", "--params-file", str(PARAMS)]) == []
    # not a ROS argument: left alone
    assert P.params_file_problems(["x", "--params-file", "/no/such.yaml"]) == []


def test_the_shipped_parameters_file_is_current_and_names_every_parameter():
    from marine_sim.ros.allocator_node import SPECS
    from marine_sim.ros.reference import params_yaml

    text = PARAMS.read_text()
    assert text == params_yaml(), "config/ros/params.yaml is stale: run `make reference`"
    import yaml

    doc = yaml.safe_load(text)
    sim = doc["/**/simulator"]["ros__parameters"]
    # every core parameter is written (initial_pose's NaN default commented, explained)
    assert set(sim) == {s.name for s in P.core_specs()} - {"initial_pose"}
    assert "# initial_pose:" in text and all(f"# {s.name}:" in text for s in P.sensor_specs())
    assert set(doc["/**/allocator"]["ros__parameters"]) == {s.name for s in SPECS}
    assert P.validate(sim).rate == 500.0        # the defaults, as written, validate


# ------------------------------------------------------------------------------ the nodes
@pytest.fixture
def bin_dir():
    pytest.importorskip("rclpy")
    import sys

    return Path(sys.executable).parent


def test_a_misspelt_parameter_stops_the_simulator(ros_domain_id, bin_dir):
    r = subprocess.run([str(bin_dir / "simulator"), "--ros-args", "-p",
                        "vehicel:=bluerov2_heavy"], capture_output=True, text=True,
                       timeout=slack(60.0))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "unknown parameter `vehicel` (did you mean `vehicle`?)" in r.stderr
    assert "Traceback" not in r.stderr and "refusing to start" in r.stderr


def test_a_misspelt_parameter_stops_the_allocator(ros_domain_id, bin_dir):
    r = subprocess.run([str(bin_dir / "allocator"), "--ros-args", "-p", "comand_mode:=pwm"],
                       capture_output=True, text=True, timeout=slack(60.0))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "unknown parameter `comand_mode` (did you mean `command_mode`?)" in r.stderr


def test_a_vehicle_file_as_params_file_is_named(ros_domain_id, bin_dir):
    r = subprocess.run([str(bin_dir / "simulator"), "--ros-args", "--params-file",
                        str(ROOT / "config" / "bluerov2_heavy.yaml")],
                       capture_output=True, text=True, timeout=slack(60.0))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "is a vehicle file" in r.stderr and "-p vehicle:=" in r.stderr
    assert "Traceback" not in r.stderr and "Failed to parse" not in r.stderr


def test_rcl_refusing_the_arguments_is_one_line(ros_domain_id, bin_dir, tmp_path):
    bad = tmp_path / "bad.yaml"     # a parameters file rcl cannot take (a mixed list)
    bad.write_text("/**/simulator:\n  ros__parameters:\n    rate: [1, \"a\"]\n")
    r = subprocess.run([str(bin_dir / "simulator"), "--ros-args", "--params-file", str(bad)],
                       capture_output=True, text=True, timeout=slack(60.0))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "refused by rcl" in r.stderr and "Traceback" not in r.stderr


def test_an_unknown_entry_in_a_params_file_stops_the_node(ros_domain_id, bin_dir, tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text(PARAMS.read_text().replace("    rate: 500.0\n", "    rat: 250.0\n"))
    r = subprocess.run([str(bin_dir / "simulator"), "--ros-args", "--params-file", str(f)],
                       capture_output=True, text=True, timeout=slack(60.0))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "unknown parameter `rat` (did you mean `rate`?)" in r.stderr


def test_the_shipped_params_file_runs_the_node_with_its_values(ros, tmp_path):
    from rcl_interfaces.srv import GetParameters

    from support.ros_tools import SimProcess, wait_for

    f = tmp_path / "p.yaml"      # a user's copy with two values changed
    f.write_text(PARAMS.read_text().replace("    rate: 500.0\n", "    rate: 1000.0\n")
                 .replace("    vehicle: uris\n", "    vehicle: bluerov2_heavy\n"))
    p = SimProcess(extra=["--params-file", str(f)])
    try:
        def got():
            if not p.alive():
                return "exited"
            try:
                r = ros.call(GetParameters, "/simulator/get_parameters",
                             GetParameters.Request(names=["rate", "vehicle", "seed"]), 5.0)
            except AssertionError:
                return None
            return [v.double_value if v.type == 3 else v.string_value if v.type == 4
                    else v.integer_value for v in r.values]
        values = wait_for(got, 60, what="the node's parameters")
        assert values == [1000.0, "bluerov2_heavy", -1], p.output()
        assert "8 thrusters [" in p.output()
    finally:
        assert p.stop() == 0, p.output()
