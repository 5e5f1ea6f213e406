"""The seabed inside the Simulator (contact after each advance) and the navigation sensors of the
SensorSuite sampled from the simulated state and the environment's seabed."""
import copy
import math

import numpy as np
import pytest
import yaml

from marine_sim.core.environment import Environment
from marine_sim.core.seabed import Seabed
from marine_sim.core.simulator import DEFAULT_CONTACT_CLEARANCE, Simulator, hull_contact_clearance
from marine_sim.sensors.altimeter import RangeSample
from marine_sim.sensors.dvl import DvlSample
from marine_sim.sensors.gnss import GnssSample
from marine_sim.sensors.magnetometer import MagSample
from marine_sim.sensors.suite import SensorSuite
from marine_sim.vehicle.file import load_vehicle

SEABED_DEPTH = 10.0
ALL_SENSORS = frozenset({"imu", "depth", "odometry", "dvl", "altimeter", "gnss", "magnetometer"})


@pytest.fixture(scope="module")
def bluerov():
    veh = load_vehicle("bluerov2_heavy")
    with open(veh.source) as f:
        raw = yaml.safe_load(f)
    return veh, raw


def _push_down_commands(raw) -> list:
    """Thrust [N] per thruster: 30 N on those whose file direction is body +z (FRD down)."""
    return [30.0 if t["direction"][2] > 0.5 else 0.0 for t in raw["thrusters"]]


def _drive_down(veh, raw, seabed: Seabed, duration: float = 25.0, dt: float = 0.1):
    sim = Simulator(veh, environment=Environment(seabed=seabed))
    sim.set_thruster_commands(_push_down_commands(raw), "thrust")
    for _ in range(int(round(duration / dt))):
        sim.advance(dt)
    return sim


def test_clearance_comes_from_the_hull_height(bluerov):
    veh, raw = bluerov
    assert sum(1 for c in _push_down_commands(raw) if c) == 4   # the Heavy's vertical four
    assert hull_contact_clearance(veh.hull) == pytest.approx(raw["hydrostatics"]["height"] / 2)
    assert Simulator(veh).contact_clearance == pytest.approx(raw["hydrostatics"]["height"] / 2)
    assert Simulator(veh, contact_clearance=0.3).contact_clearance == 0.3
    with pytest.raises(ValueError, match="contact_clearance"):
        Simulator(veh, contact_clearance=-1.0)
    with pytest.raises(ValueError, match="seabed"):
        Environment(seabed=10.0)
    assert DEFAULT_CONTACT_CLEARANCE > 0


def test_bluerov2_driven_down_stops_on_the_seabed(bluerov):
    veh, raw = bluerov
    clearance = raw["hydrostatics"]["height"] / 2
    sim = _drive_down(veh, raw, Seabed(SEABED_DEPTH, friction=2.0))
    st = sim.state
    assert sim.in_contact
    assert np.all(np.isfinite(sim.state_vector))
    # projected onto the plane at the end of every advance: exactly the seabed minus clearance
    assert st.position[2] == pytest.approx(SEABED_DEPTH - clearance, abs=1e-9)
    assert st.nu[2] <= 1e-9                               # nothing left going down
    np.testing.assert_allclose(st.euler[:2], 0.0, atol=1e-6)   # symmetric push: stays level
    # it stays there: a further 5 s of full push-down changes nothing
    for _ in range(50):
        sim.advance(0.1)
    assert sim.state.position[2] == pytest.approx(SEABED_DEPTH - clearance, abs=1e-9)


def test_without_a_seabed_it_goes_on_down(bluerov):
    veh, raw = bluerov
    sim = _drive_down(veh, raw, Seabed())
    assert not sim.in_contact and sim.state.position[2] > SEABED_DEPTH + 1.0


def test_sliding_on_the_seabed_is_slowed_by_the_stated_friction(bluerov):
    """Contact acts at the end of each advance: over one advance of dt on the seabed the
    tangential velocity is the frictionless one times exp(-friction dt) (the hydrodynamics
    inside the chunk are the same in both runs)."""
    veh, _ = bluerov
    clearance = hull_contact_clearance(veh.hull)
    dt, friction = 0.1, 1.5
    surge = {}
    for f in (0.0, friction):
        sim = Simulator(veh, environment=Environment(seabed=Seabed(SEABED_DEPTH, friction=f)))
        sim.reset(position=(0, 0, SEABED_DEPTH - clearance), nu=(1.0, 0, 0, 0, 0, 0))
        sim.set_body_wrench([0, 0, 50.0, 0, 0, 0])   # held down on the seabed
        sim.advance(dt)
        assert sim.in_contact
        surge[f] = sim.state.nu[0]
    assert 0 < surge[0.0] < 1.0
    assert surge[friction] == pytest.approx(surge[0.0] * math.exp(-friction * dt), rel=1e-9)


def test_initial_pose_inside_the_seabed_starts_on_it(bluerov):
    veh, _ = bluerov
    sim = Simulator(veh, environment=Environment(seabed=Seabed(SEABED_DEPTH)))
    st = sim.reset(position=(0, 0, SEABED_DEPTH + 3.0))
    assert sim.in_contact
    assert st.position[2] == pytest.approx(SEABED_DEPTH - sim.contact_clearance)
    st = sim.set_state(position=(1.0, 2.0, 50.0), nu=(0, 0, 2.0, 0, 0, 0))
    np.testing.assert_allclose(st.position, [1.0, 2.0, SEABED_DEPTH - sim.contact_clearance])
    assert st.nu[2] == 0.0
    st = sim.set_state(quaternion=(2.0, 0, 0, 0))            # normalised
    np.testing.assert_allclose(st.quaternion, [1, 0, 0, 0])
    with pytest.raises(ValueError, match="quaternion"):
        sim.set_state(quaternion=(0, 0, 0, 0))


def _noise_free(veh) -> dict:
    s = copy.deepcopy({k: dict(v) for k, v in veh.sensor_config.values.items()})
    s["altimeter"].update(min_range=0.0, range_noise=0.0, range_noise_fraction=0.0)
    s["depth"].update(pressure_noise=0.0, pressure_resolution=0.0, pressure_bias=0.0)
    s["dvl"].update(beam_velocity_noise=0.0, beam_range_noise=0.0, min_altitude=0.0)
    return s


def test_altimeter_plus_depth_is_the_seabed_depth_on_the_seabed(bluerov):
    veh, raw = bluerov
    sim = _drive_down(veh, raw, Seabed(SEABED_DEPTH))
    suite = SensorSuite(veh.sensor_config, _noise_free(veh), {}, 10.0, 1, 1025.0, 9.81)
    out = suite.sample(frozenset({"altimeter", "depth", "dvl"}), sim)
    alt_z = raw["sensors"]["altimeter"]["position"][2]          # transducer below the origin
    dvl_z = raw["sensors"]["dvl"]["position"][2]
    depth = out["depth"].depth                                  # depth port at the origin
    assert out["altimeter"].valid
    assert depth + alt_z + out["altimeter"].range == pytest.approx(SEABED_DEPTH, abs=1e-6)
    assert out["dvl"].valid
    assert depth + dvl_z + out["dvl"].altitude == pytest.approx(SEABED_DEPTH, abs=1e-6)
    # with the file's own settings both are too close to the seabed to measure
    real = SensorSuite(veh.sensor_config, None, {}, 10.0, 1, 1025.0, 9.81)
    out = real.sample(frozenset({"altimeter", "dvl"}), sim)
    height = SEABED_DEPTH - sim.state.position[2]
    assert height - alt_z < raw["sensors"]["altimeter"]["min_range"]
    assert not out["altimeter"].valid and out["altimeter"].range == -math.inf
    assert height - dvl_z < raw["sensors"]["dvl"]["min_altitude"]
    assert not out["dvl"].valid and math.isnan(out["dvl"].altitude)


def test_suite_samples_each_present_navigation_sensor(bluerov):
    veh, _ = bluerov
    sim = Simulator(veh, environment=Environment(seabed=Seabed(SEABED_DEPTH)))
    sim.reset(position=(0, 0, 2.0))
    suite = SensorSuite(veh.sensor_config, None, {"gnss": 20}, 100.0, 3, 1025.0, 9.81)
    assert suite.present == ALL_SENSORS
    out = suite.sample(frozenset({"dvl", "altimeter", "gnss", "magnetometer"}), sim)
    assert isinstance(out["dvl"], DvlSample) and out["dvl"].valid
    assert isinstance(out["altimeter"], RangeSample) and out["altimeter"].valid
    assert isinstance(out["gnss"], GnssSample) and not out["gnss"].fix   # 2 m down
    assert isinstance(out["magnetometer"], MagSample)
    assert np.linalg.norm(out["magnetometer"].field) == pytest.approx(
        veh.sensor_config.get("magnetometer", "intensity"), rel=0.05)
    assert set(out) == {"state", "dvl", "altimeter", "gnss", "magnetometer"}
    assert suite.sample(frozenset({"clock"}), sim) == {}


def test_vehicle_without_navigation_sensors_has_none(tmp_path, bluerov):
    veh, raw = bluerov
    bare = dict(raw)
    bare.pop("sensors")
    path = tmp_path / "bare.yaml"
    path.write_text(yaml.safe_dump(bare))
    bare_veh = load_vehicle(str(path))
    suite = SensorSuite(bare_veh.sensor_config, None, {}, 10.0, 1, 1025.0, 9.81)
    assert suite.present == frozenset({"imu", "depth", "odometry"})
    assert suite.dvl is None and suite.gnss is None
    out = suite.sample(frozenset({"dvl", "gnss", "imu"}), Simulator(bare_veh))
    assert set(out) == {"state", "imu"}


def test_navigation_sensors_leave_the_base_noise_streams_unchanged(tmp_path, bluerov):
    """Same seed, the same vehicle with and without its navigation-sensor sections: the IMU,
    depth and odometry noise is identical (the new sensors draw from their own streams)."""
    veh, raw = bluerov
    bare = dict(raw)
    bare["sensors"] = {}
    path = tmp_path / "bare.yaml"
    path.write_text(yaml.safe_dump(bare))
    bare_veh = load_vehicle(str(path))
    due = frozenset({"imu", "depth", "odometry", "dvl", "altimeter", "gnss", "magnetometer"})
    results = []
    for v in (veh, bare_veh):
        sim = Simulator(v, environment=Environment(seabed=Seabed(SEABED_DEPTH)))
        sim.reset(position=(0, 0, 2.0))
        suite = SensorSuite(v.sensor_config, None, {}, 50.0, 7, 1025.0, 9.81)
        rows = []
        for _ in range(20):
            sim.advance(0.02)
            out = suite.sample(due, sim)
            rows.append(np.concatenate([out["imu"].specific_force,
                                        out["imu"].angular_velocity, [out["depth"].pressure],
                                        out["odometry"].position]))
        results.append(np.array(rows))
    np.testing.assert_array_equal(results[0], results[1])
    assert np.std(results[0][:, 0]) > 0       # noise is on: the comparison means something


def test_driven_onto_a_sloping_seabed_it_rests_on_the_plane(bluerov):
    """Slope 0.2 deeper towards north: at the end every advance the hull sphere touches the
    plane, perpendicular height above it = clearance (never less)."""
    veh, raw = bluerov
    seabed = Seabed(SEABED_DEPTH, slope_north=0.2, friction=5.0)
    sim = _drive_down(veh, raw, seabed, duration=20.0)
    clearance = raw["hydrostatics"]["height"] / 2
    assert sim.in_contact and np.all(np.isfinite(sim.state_vector))
    for _ in range(30):
        sim.advance(0.1)
        assert seabed.height_above(sim.state.position) >= clearance - 1e-9
    assert seabed.height_above(sim.state.position) == pytest.approx(clearance, abs=1e-9)
