"""`marine-sim simulate --sensors --seabed DEPTH`, run as a user runs it (a real subprocess):
the navigation-sensor columns against closed forms from the vehicle file's mounts and noise."""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from support.cli import run

ROOT = Path(__file__).resolve().parents[2]
SENSOR_HEADER = ["dvl_vx", "dvl_vy", "dvl_vz", "dvl_altitude", "dvl_valid", "alt_range",
                 "gnss_fix", "gnss_lat", "gnss_lon", "mag_x", "mag_y", "mag_z"]


def table(text):
    rows = list(csv.reader(io.StringIO(text)))
    data = np.array(rows[1:], dtype=float)
    return rows[0], {name: data[:, i] for i, name in enumerate(rows[0])}


@pytest.fixture(scope="module")
def rov():
    with open(ROOT / "config" / "bluerov2_heavy.yaml") as f:
        return yaml.safe_load(f)


@pytest.fixture(scope="module")
def at_rest(rov):
    """BlueROV2 Heavy left alone near the surface over a 10 m seabed, 5 s at 0.1 s."""
    header, col = table(run("simulate", "bluerov2_heavy", "--duration", "5", "--dt", "0.1",
                            "--sensors", "--seabed", "10", "--seed", "3").stdout)
    return header, col


def test_sensor_columns_follow_the_state_columns(at_rest):
    header, _ = at_rest
    assert header[-len(SENSOR_HEADER):] == SENSOR_HEADER
    plain = run("simulate", "bluerov2_heavy", "--duration", "0.2").stdout.splitlines()[0]
    assert plain.split(",") == header[:-len(SENSOR_HEADER)]


def test_seed_and_an_unreached_seabed_leave_the_default_csv_byte_identical():
    base = ["simulate", "bluerov2_heavy", "--duration", "2", "--dt", "0.5"]
    default = run(*base).stdout
    assert run(*base, "--seed", "9").stdout == default
    assert run(*base, "--seabed", "1000").stdout == default


def test_altimeter_and_dvl_altitude_add_up_to_the_seabed_depth(rov, at_rest):
    _, col = at_rest
    alt, dvl = rov["sensors"]["altimeter"], rov["sensors"]["dvl"]
    height_alt = 10.0 - col["z"] - alt["position"][2]       # level vehicle, beam straight down
    sigma = alt["range_noise"] + alt["range_noise_fraction"] * height_alt
    assert np.all(np.abs(col["alt_range"] - height_alt) < 5 * sigma)
    assert np.all(col["dvl_valid"] == 1.0)
    height_dvl = 10.0 - col["z"] - dvl["position"][2]
    # least-squares plane through 4 footprints: altitude std = sigma_r cos(a) / 2
    sigma_alt = dvl["beam_range_noise"] * math.cos(dvl["beam_angle"]) / 2
    assert np.all(np.abs(col["dvl_altitude"] - height_dvl) < 6 * sigma_alt)
    # DVL z axis = body down, no rotation: its vz is the heave speed w; Janus vz std
    # sigma_b / (2 cos a)
    sigma_vz = dvl["beam_velocity_noise"] / (2 * math.cos(dvl["beam_angle"]))
    assert np.all(np.abs(col["dvl_vz"] - col["w"]) < 6 * sigma_vz)


def test_gnss_fix_at_the_surface_near_the_geodetic_origin(rov, at_rest):
    _, col = at_rest
    g = rov["sensors"]["gnss"]
    assert np.all(col["gnss_fix"] == 1.0)      # antenna on its mast above the water
    metres_per_deg_lat = math.pi / 180 * 6378137.0      # to 1 % (sphere of radius a)
    metres_per_deg_lon = metres_per_deg_lat * math.cos(math.radians(g["origin_latitude"]))
    north = (col["gnss_lat"] - g["origin_latitude"]) * metres_per_deg_lat
    east = (col["gnss_lon"] - g["origin_longitude"]) * metres_per_deg_lon
    assert np.all(np.abs(north - g["position"][0]) < 5 * g["horizontal_noise"])
    assert np.all(np.abs(east) < 5 * g["horizontal_noise"])
    assert np.std(north) > 0.2 * g["horizontal_noise"]   # the noise is there


def test_magnetometer_reads_the_earth_field_at_a_level_north_heading(rov, at_rest):
    _, col = at_rest
    m = rov["sensors"]["magnetometer"]
    ci = math.cos(m["inclination"])
    field = m["intensity"] * np.array([ci * math.cos(m["declination"]),
                                       ci * math.sin(m["declination"]),
                                       math.sin(m["inclination"])])
    for axis, expected in zip(("mag_x", "mag_y", "mag_z"), field):
        assert np.all(np.abs(col[axis] - expected) < 5 * m["noise"])


def test_driven_into_the_seabed_it_stops_there_and_loses_gnss(rov):
    push = ",".join("30" if t["direction"][2] > 0.5 else "0" for t in rov["thrusters"])
    _, col = table(run("simulate", "bluerov2_heavy", "--duration", "12", "--dt", "0.2",
                       "--mode", "thrust", "--thrusters", push, "--sensors",
                       "--seabed", "5").stdout)
    clearance = rov["hydrostatics"]["height"] / 2
    assert col["z"][-1] == pytest.approx(5.0 - clearance, abs=1e-9)
    assert np.all(col["z"] <= 5.0 - clearance + 1e-9)
    assert np.all(np.isfinite(col["u"]) & np.isfinite(col["w"]))
    # the Ping2 is closer to the seabed than its minimum range: -inf (sensor_msgs/Range)
    assert 5.0 - col["z"][-1] - rov["sensors"]["altimeter"]["position"][2] < \
        rov["sensors"]["altimeter"]["min_range"]
    assert col["alt_range"][-1] == -math.inf
    assert col["gnss_fix"][-1] == 0.0 and math.isnan(col["gnss_lat"][-1])


def test_no_seabed_means_no_echo(rov):
    _, col = table(run("simulate", "bluerov2_heavy", "--duration", "0.5", "--dt", "0.1",
                       "--sensors").stdout)
    assert np.all(col["alt_range"] == math.inf)
    assert np.all(col["dvl_valid"] == 0.0) and np.all(np.isnan(col["dvl_vx"]))


def test_vehicle_without_navigation_sensors_gets_no_columns():
    with open(ROOT / "config" / "uris.yaml") as f:
        assert not set(yaml.safe_load(f).get("sensors") or {}) & {"dvl", "altimeter", "gnss",
                                                                  "magnetometer"}
    header = run("simulate", "uris", "--duration", "0.2", "--sensors").stdout.splitlines()[0]
    assert not set(header.split(",")) & set(SENSOR_HEADER)


@pytest.mark.parametrize("depth", ["0", "-3", "nan"])
def test_bad_seabed_is_a_clear_error(depth):
    proc = run("simulate", "uris", "--duration", "0.2", f"--seabed={depth}", check=False)
    assert proc.returncode == 2 and "--seabed" in proc.stderr
