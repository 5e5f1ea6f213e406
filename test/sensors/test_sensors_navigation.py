"""Navigation sensors: WGS-84 geodesy, GNSS, magnetometer, DVL, altimeter, their config.

Expected values are closed forms or published constants (WGS-84 radii, the Janus covariance,
the atan2 heading), never numbers printed by the code under test.
"""
import math

import numpy as np
import pytest

from marine_sim.core.kinematics import euler_to_quaternion, rotation_matrix
from marine_sim.core.seabed import Seabed
from marine_sim.errors import VehicleFileError
from marine_sim.sensors import (ALTIMETER_FIELDS, DVL_FIELDS, GNSS_FIELDS, MAG_FIELDS,
                                AltimeterModel, DvlModel, GeodeticOrigin, GnssModel,
                                MagnetometerModel, Mount, earth_field_ned, geodetic_to_ned,
                                make_rngs, ned_to_geodetic, parse_sensors,
                                tilt_compensated_heading)
from marine_sim.sensors.geodesy import (WGS84_A, WGS84_B, geodetic_to_ecef, meridian_radius,
                                        prime_vertical_radius)
from marine_sim.vehicle.file import load_vehicle

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])
DOWN = Mount(quaternion=euler_to_quaternion(0.0, -math.pi / 2, 0.0))   # sensor x -> body z


def defaults(fields, **over):
    v = {f.key: f.default for f in fields}
    v.update(over)
    return v


def rng(seed=1):
    return make_rngs(seed, 1)[0]


# ------------------------------------------------------------------------------- geodesy
def test_wgs84_radii_and_ecef_are_the_published_constants():
    # NIMA TR8350.2: M(0) = a(1-e^2) = 6 335 439.327 m, N(0) = a, M = N = a^2/b at the pole
    assert meridian_radius(0.0) == pytest.approx(6335439.327, abs=1e-3)
    assert prime_vertical_radius(0.0) == WGS84_A
    assert meridian_radius(math.pi / 2) == pytest.approx(WGS84_A ** 2 / WGS84_B, rel=1e-12)
    assert np.allclose(geodetic_to_ecef(0, 0, 0), [WGS84_A, 0, 0], atol=1e-6)
    assert np.allclose(geodetic_to_ecef(90, 0, 10), [0, 0, WGS84_B + 10], atol=1e-6)


@pytest.mark.parametrize("lat0", [0.0, 41.5, 63.4, -33.9, 89.0])
def test_small_offsets_follow_the_meridian_and_prime_vertical_radii(lat0):
    origin = GeodeticOrigin(lat0, 10.0, 5.0)
    lat, lon, alt = ned_to_geodetic(origin, [10.0, 0.0, 0.0])
    assert lat - lat0 == pytest.approx(math.degrees(10.0 / (meridian_radius(math.radians(lat0))
                                                           + 5.0)), rel=1e-6)
    assert lon == pytest.approx(10.0, abs=1e-12) and alt == pytest.approx(5.0, abs=1e-4)
    lat, lon, alt = ned_to_geodetic(origin, [0.0, 10.0, -2.0])
    r_e = (prime_vertical_radius(math.radians(lat0)) + 5.0) * math.cos(math.radians(lat0))
    assert lon - 10.0 == pytest.approx(math.degrees(10.0 / r_e), rel=1e-6)
    assert alt == pytest.approx(7.0, abs=1e-4)       # 2 m up (NED z negative)


def test_ned_geodetic_round_trip_is_exact_and_curvature_lowers_the_tangent_plane():
    origin = GeodeticOrigin(63.4380, 10.3990, 12.0)
    for ned in ([1000.0, -2500.0, 3.0], [-40000.0, 70000.0, 150.0], [0.0, 0.0, 0.0]):
        back = geodetic_to_ned(origin, *ned_to_geodetic(origin, ned))
        assert np.allclose(back, ned, atol=1e-6)
    # 10 km along the tangent plane rises above the ellipsoid by about d^2 / (2 R)
    _, _, alt = ned_to_geodetic(origin, [10000.0, 0.0, 0.0])
    m = meridian_radius(math.radians(63.438))
    assert alt - 12.0 == pytest.approx(1e8 / (2 * m), rel=1e-3)


def test_origin_out_of_range_is_a_clear_error():
    with pytest.raises(ValueError, match="lat"):
        GeodeticOrigin(91.0, 0.0)


# ---------------------------------------------------------------------------------- GNSS
def make_gnss(seed=3, **over):
    v = defaults(GNSS_FIELDS, origin_latitude=41.5, origin_longitude=-70.7, **over)
    return GnssModel.from_values(v, Mount(position=np.array([0.0, 0.0, -0.3])), 0.2, rng(seed))


def test_gnss_fix_only_while_the_antenna_is_above_water():
    g = make_gnss(horizontal_noise=0.0, vertical_noise=0.0, velocity_noise=0.0)
    up = g.sample([0, 0, 0.1], LEVEL, [0.5, 0, 0])        # antenna at z = -0.2: in the air
    assert up.fix and up.status == 0 and math.isfinite(up.lat_deg)
    assert np.allclose(up.velocity_ned, [0.5, 0, 0])
    assert up.alt_m == pytest.approx(0.2, abs=1e-6)
    down = g.sample([0, 0, 0.5], LEVEL, [0.5, 0, 0])      # antenna at z = +0.2: submerged
    assert not down.fix and down.status == -1 and "submerged" in down.status_text
    assert math.isnan(down.lat_deg) and np.all(np.isnan(down.velocity_ned))
    rolled = g.sample([0, 0, 0.1], euler_to_quaternion(math.pi, 0, 0), [0, 0, 0])
    assert not rolled.fix                                  # capsized: the mast points down


def test_gnss_lat_grows_northwards_and_lon_eastwards():
    g = make_gnss(horizontal_noise=0.0, vertical_noise=0.0, velocity_noise=0.0)
    o = g.sample([0, 0, 0], LEVEL, [0, 0, 0])
    n = g.sample([50, 0, 0], LEVEL, [0, 0, 0])
    e = g.sample([0, 50, 0], LEVEL, [0, 0, 0])
    assert n.lat_deg > o.lat_deg and n.lon_deg == pytest.approx(o.lon_deg, abs=1e-12)
    # due east on the tangent plane leaves the parallel towards the equator by
    # d^2 tan(lat) / (2 N^2) rad (1.6e-9 deg for 50 m): a great circle, not a rhumb line
    drop = math.degrees(50.0 ** 2 * math.tan(math.radians(41.5))
                        / (2 * prime_vertical_radius(math.radians(41.5)) ** 2))
    assert e.lon_deg > o.lon_deg and o.lat_deg - e.lat_deg == pytest.approx(drop, rel=0.01)
    assert o.lat_deg == pytest.approx(41.5, abs=1e-12)


def test_gnss_noise_matches_its_covariance_and_the_lever_arm_moves_the_antenna():
    g = make_gnss(seed=5)
    origin = GeodeticOrigin(41.5, -70.7)
    s = [g.sample([0, 0, 0], LEVEL, [1, 0, 0]) for _ in range(4000)]
    err = np.array([geodetic_to_ned(origin, x.lat_deg, x.lon_deg, x.alt_m) for x in s])
    err[:, 2] -= -0.3
    cov = s[0].position_covariance
    assert np.allclose(err.std(axis=0), np.sqrt(np.diag(cov)), rtol=0.05)
    assert np.allclose(np.diag(cov), [2.12 ** 2, 2.12 ** 2, 3.2 ** 2])
    v = np.array([x.velocity_ned for x in s])
    assert np.allclose(v.mean(axis=0), [1, 0, 0], atol=0.005)
    lever = make_gnss(horizontal_noise=0.0, vertical_noise=0.0, velocity_noise=0.0)
    yawed = lever.sample([0, 0, 0], LEVEL, [0, 0, 0], angular_velocity=[1.0, 0, 0])
    assert np.allclose(yawed.velocity_ned, np.cross([1.0, 0, 0], [0, 0, -0.3]))


def test_gnss_gauss_markov_error_is_correlated_with_the_same_std():
    g = make_gnss(seed=8, position_correlation_time=20.0)
    origin = GeodeticOrigin(41.5, -70.7)
    e = np.array([geodetic_to_ned(origin, x.lat_deg, x.lon_deg, 0.0)[0]
                  for x in (g.sample([0, 0, 0], LEVEL, [0, 0, 0]) for _ in range(20000))])
    phi = math.exp(-0.2 / 20.0)
    assert np.corrcoef(e[:-1], e[1:])[0, 1] == pytest.approx(phi, abs=0.01)
    assert e.std() == pytest.approx(2.12, rel=0.15)   # 20000 samples, ~200 correlation times


# -------------------------------------------------------------------------- magnetometer
def test_earth_field_closed_form():
    b = earth_field_ned(50e-6, math.radians(60), math.radians(10))
    assert np.linalg.norm(b) == pytest.approx(50e-6)
    assert math.degrees(math.atan2(b[2], math.hypot(b[0], b[1]))) == pytest.approx(60)
    assert math.degrees(math.atan2(b[1], b[0])) == pytest.approx(10)
    assert np.allclose(earth_field_ned(1.0, 0.0, 0.0), [1, 0, 0])


def make_mag(noise=0.0, declination=0.0, hard_iron=(0, 0, 0), mount=Mount(), seed=2):
    field = earth_field_ned(50e-6, math.radians(65), declination)
    return MagnetometerModel(mount, field, noise=noise, hard_iron=hard_iron, rng=rng(seed))


def test_magnetometer_heading_is_the_true_heading_at_zero_declination():
    mag = make_mag()
    for yaw in np.linspace(-3.1, 3.1, 13):
        m = mag.sample(euler_to_quaternion(0, 0, yaw)).field
        assert math.atan2(-m[1], m[0]) == pytest.approx(yaw, abs=1e-12)
    r = np.random.default_rng(0)
    for roll, pitch, yaw in r.uniform([-1, -1.2, -3], [1, 1.2, 3], (20, 3)):
        m = mag.sample(euler_to_quaternion(roll, pitch, yaw)).field
        assert tilt_compensated_heading(m, roll, pitch) == pytest.approx(yaw, abs=1e-9)


def test_magnetometer_declination_mount_bias_and_noise():
    d = math.radians(12)
    m = make_mag(declination=d).sample(euler_to_quaternion(0, 0, 0.5)).field
    assert tilt_compensated_heading(m, 0, 0, d) == pytest.approx(0.5, abs=1e-12)
    # sensor yawed 90 deg on the body: it sees the body field rotated by -90 deg about z
    turned = make_mag(mount=Mount(quaternion=euler_to_quaternion(0, 0, math.pi / 2)))
    body = make_mag().sample(LEVEL).field
    assert np.allclose(turned.sample(LEVEL).field, [body[1], -body[0], body[2]], atol=1e-18)
    noisy = make_mag(noise=0.2e-6, hard_iron=(1e-6, -2e-6, 3e-6), seed=4)
    s = np.array([noisy.sample(LEVEL).field for _ in range(4000)])
    assert np.allclose(s.mean(axis=0) - body, [1e-6, -2e-6, 3e-6], atol=2e-8)
    assert np.allclose(s.std(axis=0), 0.2e-6, rtol=0.05)
    assert np.allclose(noisy.sample(LEVEL).covariance, np.eye(3) * 0.2e-6 ** 2)


# ----------------------------------------------------------------------------------- DVL
SEABED = Seabed(depth=30.0)


def make_dvl(seed=6, mount=Mount(), **over):
    return DvlModel.from_values(defaults(DVL_FIELDS, **over), mount, rng(seed))


def test_dvl_janus_covariance_closed_form():
    a = math.radians(22.5)
    s = make_dvl(beam_velocity_noise=0.01).sample([0, 0, 10], LEVEL, np.zeros(6), SEABED)
    assert np.allclose(s.covariance, np.diag([1e-4 / (2 * math.sin(a) ** 2)] * 2
                                             + [1e-4 / (4 * math.cos(a) ** 2)]), atol=1e-15)


def test_dvl_velocity_is_the_body_velocity_rotated_into_its_frame_within_noise():
    mount = Mount(np.array([-0.2, 0.1, 0.15]), euler_to_quaternion(0.05, -0.02, math.pi / 4))
    dvl = make_dvl(mount=mount, beam_velocity_noise=0.01)
    nu = np.array([0.8, -0.3, 0.1, 0.02, -0.05, 0.3])
    q = euler_to_quaternion(0.1, -0.05, 1.0)
    truth = rotation_matrix(mount.quaternion).T @ (nu[:3] + np.cross(nu[3:], mount.position))
    s = [dvl.sample([5, 3, 10], q, nu, SEABED) for _ in range(3000)]
    assert all(x.valid for x in s)
    v = np.array([x.velocity for x in s])
    sigma = np.sqrt(np.diag(s[0].covariance))
    assert np.all(np.abs(v.mean(axis=0) - truth) < 4 * sigma / math.sqrt(len(s)))
    assert np.allclose(v.std(axis=0), sigma, rtol=0.06)


def test_dvl_altitude_and_beam_ranges_level_and_tilted():
    a = math.radians(22.5)
    dvl = make_dvl(beam_velocity_noise=0.0, beam_range_noise=0.0)
    s = dvl.sample([0, 0, 12.0], LEVEL, np.zeros(6), SEABED)
    assert s.altitude == pytest.approx(18.0) and np.allclose(s.beam_ranges, 18.0 / math.cos(a))
    tilted = dvl.sample([0, 0, 12.0], euler_to_quaternion(0.2, 0.1, 0.7), np.zeros(6), SEABED)
    assert tilted.valid and tilted.altitude == pytest.approx(18.0, abs=1e-9)
    sloped = Seabed(30.0, slope_north=0.1)
    s = dvl.sample([0, 0, 12.0], LEVEL, np.zeros(6), sloped)
    assert s.altitude == pytest.approx(18.0 / math.sqrt(1.01), abs=1e-9)   # perpendicular


def test_dvl_loses_lock_past_range_in_air_and_without_seabed():
    dvl = make_dvl(max_altitude=20.0)
    assert dvl.sample([0, 0, 11.0], LEVEL, np.zeros(6), SEABED).valid       # 19 m altitude
    far = dvl.sample([0, 0, 9.0], LEVEL, np.zeros(6), SEABED)                # 21 m
    assert not far.valid and np.all(np.isnan(far.velocity)) and math.isnan(far.altitude)
    assert np.all(np.isinf(far.beam_ranges))
    assert not dvl.sample([0, 0, 29.99], LEVEL, np.zeros(6), SEABED).valid   # < 0.05 m
    assert not dvl.sample([0, 0, -0.5], LEVEL, np.zeros(6), Seabed(5.0)).valid   # in air
    assert not dvl.sample([0, 0, 5.0], LEVEL, np.zeros(6), Seabed()).valid       # no seabed
    upside_down = dvl.sample([0, 0, 25.0], euler_to_quaternion(math.pi, 0, 0), np.zeros(6),
                             SEABED)
    assert not upside_down.valid


# ----------------------------------------------------------------------------- altimeter
def make_alt(seed=7, mount=DOWN, **over):
    return AltimeterModel.from_values(defaults(ALTIMETER_FIELDS, **over), mount, rng(seed))


def test_altimeter_plus_depth_is_the_seabed_depth():
    alt = make_alt(range_noise=0.0, range_noise_fraction=0.0)
    for z in (1.0, 7.5, 29.0):
        s = alt.sample([3, -2, z], LEVEL, SEABED)
        assert s.valid and s.range + z == pytest.approx(30.0)
        assert s.min_range == 0.5 and s.max_range == 100.0
        assert s.field_of_view == pytest.approx(math.radians(25))
    pitched = alt.sample([0, 0, 10.0], euler_to_quaternion(0, 0.3, 0), SEABED)
    assert pitched.range == pytest.approx(20.0 / math.cos(0.3))   # slant along the axis


def test_altimeter_out_of_range_follows_rep117_and_noise_scales_with_range():
    alt = make_alt(range_noise=0.0, range_noise_fraction=0.0, max_range=20.0)
    assert alt.sample([0, 0, 5.0], LEVEL, SEABED).range == math.inf          # 25 m > max
    close = alt.sample([0, 0, 29.8], LEVEL, SEABED)
    assert close.range == -math.inf and not close.valid                      # 0.2 m < min
    assert alt.sample([0, 0, -1.0], LEVEL, SEABED).range == math.inf         # in air
    assert make_alt(mount=Mount()).sample([0, 0, 5.0], LEVEL, SEABED).range == math.inf
    noisy = make_alt(range_noise=0.01, range_noise_fraction=0.005)
    r = np.array([noisy.sample([0, 0, 10.0], LEVEL, SEABED).range for _ in range(4000)])
    assert r.std() == pytest.approx(0.01 + 0.005 * 20.0, rel=0.06)
    assert noisy.sample([0, 0, 10.0], LEVEL, SEABED).variance == pytest.approx(0.11 ** 2)


# -------------------------------------------------------------------------------- config
def test_shipped_vehicles_carry_the_stated_sensors():
    rov, auv, usv = (load_vehicle(n).sensor_config for n in ("bluerov2_heavy", "remus100",
                                                             "otter"))
    nav = {"dvl", "altimeter", "gnss", "magnetometer"}
    assert nav <= rov.present and nav <= auv.present
    assert usv.has("gnss") and usv.has("magnetometer") and not usv.has("dvl")
    assert not usv.has("altimeter") and not load_vehicle("uris").sensor_config.has("dvl")
    # the shipped altimeters look down: their x axis is body +z
    for cfg in (rov, auv):
        assert np.allclose(rotation_matrix(cfg.mount("altimeter").quaternion)[:, 0], [0, 0, 1],
                           atol=1e-6)
    assert auv.get("dvl", "beam_angle") == pytest.approx(math.radians(30), abs=1e-6)
    # every shipped rate divides the default physics rate (500 Hz) and 100 Hz
    for cfg in (rov, auv, usv):
        for s in nav & cfg.present:
            for rate in (500.0, 100.0):
                k = rate / cfg.get(s, "rate")
                assert k == round(k), (s, k)


def test_field_ned_is_an_alternative_to_intensity_inclination_declination():
    b = earth_field_ned(48e-6, math.radians(62), math.radians(-7))
    cfg = parse_sensors({"magnetometer": {"field_ned": b.tolist()}}, "v.yaml")
    v = cfg.values["magnetometer"]
    assert np.allclose(earth_field_ned(v["intensity"], v["inclination"], v["declination"]), b,
                       atol=1e-15)
    with pytest.raises(VehicleFileError, match="sensors.magnetometer.field_ned"):
        parse_sensors({"magnetometer": {"field_ned": b.tolist(), "declination": 0.1}}, "v.yaml")
    with pytest.raises(VehicleFileError, match="sensors.gnss.origin_latitude"):
        parse_sensors({"gnss": {"origin_latitude": 95.0}}, "v.yaml")
    with pytest.raises(VehicleFileError, match="sensors.gnss.orientation"):
        parse_sensors({"gnss": {"orientation": [0, 0, 0]}}, "v.yaml")


def test_ros_parameter_table_declares_the_new_sensor_fields():
    from marine_sim.ros.params import sensor_specs

    cfg = load_vehicle("bluerov2_heavy").sensor_config
    specs = {s.name: s for s in sensor_specs(cfg.values)}
    for sensor, fields in (("dvl", DVL_FIELDS), ("altimeter", ALTIMETER_FIELDS),
                           ("gnss", GNSS_FIELDS), ("magnetometer", MAG_FIELDS)):
        for f in fields:
            s = specs[f"{sensor}.{f.key}"]
            assert s.minimum <= s.default <= s.maximum, s.name
    assert specs["gnss.origin_latitude"].default == pytest.approx(33.7361)


def test_dipole_field_closed_forms():
    """A centred dipole of moment B0 (IGRF-13 2020: g10, g11, h11): at the boreal geomagnetic
    pole the field is vertical (inclination 90 deg) of 2 B0; on the geomagnetic equator it is
    horizontal, of B0, pointing along the meridian to the pole; tan I = 2 tan(phi_m) between."""
    from marine_sim.sensors.geodesy import IGRF2020_DIPOLE_NT, dipole_field

    g10, g11, h11 = IGRF2020_DIPOLE_NT
    b0 = math.sqrt(g10 ** 2 + g11 ** 2 + h11 ** 2) * 1e-9
    lat_p = 90.0 - math.degrees(math.acos(-g10 / math.sqrt(g10 ** 2 + g11 ** 2 + h11 ** 2)))
    lon_p = math.degrees(math.atan2(-h11, -g11))
    assert (lat_p, lon_p) == pytest.approx((80.59, -72.68), abs=0.01)
    total, inc, _dec = dipole_field(lat_p, lon_p)
    assert total == pytest.approx(2 * b0, rel=1e-9) and inc == pytest.approx(math.pi / 2)
    # on the pole's meridian, 90 deg of arc south of the pole: the geomagnetic equator
    total, inc, dec = dipole_field(lat_p - 90.0, lon_p)
    assert total == pytest.approx(b0, rel=1e-9) and inc == pytest.approx(0.0, abs=1e-9)
    assert dec == pytest.approx(0.0, abs=1e-9)                    # due north, to the pole
    for lat_m in (-60.0, -20.0, 10.0, 45.0):                      # along that meridian
        total, inc, dec = dipole_field(lat_p - 90.0 + lat_m, lon_p)
        phi = math.radians(lat_m)
        assert math.tan(inc) == pytest.approx(2 * math.tan(phi), rel=1e-9)
        assert total == pytest.approx(b0 * math.sqrt(1 + 3 * math.sin(phi) ** 2), rel=1e-9)
    # east of the pole's meridian the needle turns west (toward the pole), and vice versa
    assert dipole_field(45.0, lon_p + 30.0)[2] < 0 < dipole_field(45.0, lon_p - 30.0)[2]


def test_field_model_dipole_in_a_vehicle_file_uses_the_gnss_origin():
    from marine_sim.sensors.geodesy import dipole_field

    cfg = parse_sensors({"gnss": {"origin_latitude": 32.7, "origin_longitude": -117.2},
                         "magnetometer": {"field_model": "dipole"}}, "v.yaml")
    mag = cfg.values["magnetometer"]
    assert (mag["intensity"], mag["inclination"], mag["declination"]) == \
        pytest.approx(dipole_field(32.7, -117.2))
    # San Diego, for scale (WMM-2025: 45.7 uT, 58.4 deg, +10.9 deg): the dipole's 44.2 uT,
    # 58.4 deg and +8.5 deg
    assert mag["intensity"] == pytest.approx(44.2e-6, abs=0.1e-6)
    assert math.degrees(mag["inclination"]) == pytest.approx(58.4, abs=0.1)
    with pytest.raises(VehicleFileError, match="one way"):
        parse_sensors({"magnetometer": {"field_model": "dipole", "declination": 0.1}}, "v.yaml")
    with pytest.raises(VehicleFileError, match="must be one of dipole"):
        parse_sensors({"magnetometer": {"field_model": "igrf13"}}, "v.yaml")
