"""ROS-free sensor models: kinematics against closed forms, noise statistics against the
discretisation formulas, determinism, quantisation, mounting and vehicle-file validation."""
import math

import numpy as np
import pytest

from marine_sim.errors import VehicleFileError
from marine_sim.sensors import (DepthMeter, ImuModel, Mount, NoiseProcess, NoiseSpec,
                                OdometryModel, make_rngs, parse_sensors, specific_force_body)
from marine_sim.core.kinematics import euler_to_quaternion, rotation_matrix

G = 9.81
ZERO = np.zeros(6)
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def test_specific_force_at_rest_level_and_pitched():
    assert np.allclose(specific_force_body(LEVEL, ZERO, ZERO, [0.3, 0.1, -0.2], G), [0, 0, -G])
    th = math.radians(25)   # bow up: gravity has a -x component in body -> f_x = +g sin(theta)
    f = specific_force_body(euler_to_quaternion(0, th, 0), ZERO, ZERO, np.zeros(3), G)
    assert np.allclose(f, [G * math.sin(th), 0, -G * math.cos(th)])
    assert math.isclose(np.linalg.norm(f), G)


def test_lever_arm_centripetal_and_tangential():
    r, rdot, x = 0.8, 0.5, 0.6     # yaw rate [rad/s], yaw acceleration [rad/s^2], IMU 0.6 m fwd
    nu = np.array([0, 0, 0, 0, 0, r])
    nu_dot = np.array([0, 0, 0, 0, 0, rdot])
    f = specific_force_body(LEVEL, nu, nu_dot, [x, 0, 0], G)
    assert np.allclose(f, [-r * r * x, rdot * x, -G])   # centripetal toward the axis; tangential
    # a point on the rotation axis sees neither
    assert np.allclose(specific_force_body(LEVEL, nu, nu_dot, [0, 0, 0.4], G), [0, 0, -G])


def test_coordinated_turn_origin_acceleration():
    # steady turn: u constant, r constant -> the origin accelerates centripetally: a_y = u r
    u, r = 1.5, 0.2
    f = specific_force_body(LEVEL, [u, 0, 0, 0, 0, r], ZERO, np.zeros(3), G)
    assert np.allclose(f, [0, u * r, -G])


def _quiet_imu(mount, dt=0.01, seed=1):
    return ImuModel(mount, NoiseSpec(), NoiseSpec(), 0.0, dt, make_rngs(seed, 3), G)


def test_imu_mounting_rotation_and_orientation():
    # IMU mounted yawed +90 deg (sensor x = body starboard): at a surge acceleration of 2 m/s^2
    # the sensor's -y axis sees it
    mount = Mount(np.zeros(3), euler_to_quaternion(0, 0, math.pi / 2))
    imu = _quiet_imu(mount)
    s = imu.sample(LEVEL, ZERO, [2, 0, 0, 0, 0, 0])
    assert np.allclose(s.specific_force, [0, -2, -G], atol=1e-12)
    s = imu.sample(LEVEL, [0, 0, 0, 0.1, 0, 0], ZERO)
    assert np.allclose(s.angular_velocity, [0, -0.1, 0], atol=1e-12)
    # orientation = sensor w.r.t. world: vehicle yawed 30 deg + mount 90 deg = 120 deg
    s = imu.sample(euler_to_quaternion(0, 0, math.radians(30)), ZERO, ZERO)
    assert np.allclose(rotation_matrix(s.quaternion),
                       rotation_matrix(euler_to_quaternion(0, 0, math.radians(120))))


def test_white_noise_std_and_reported_variance():
    dt, dens = 0.01, 0.004
    p = NoiseProcess(NoiseSpec(noise_density=dens), dt, 3, make_rngs(3, 1)[0])
    x = np.array([p.apply(np.zeros(3)) for _ in range(6000)])
    expected = dens / math.sqrt(dt)
    assert np.allclose(x.std(axis=0), expected, rtol=0.05)
    assert abs(x.mean()) < 4 * expected / math.sqrt(x.size)
    assert math.isclose(NoiseSpec(noise_density=dens).sample_variance(dt), expected ** 2)


def test_bias_random_walk_variance_grows_linearly():
    dt, rw, n_axes, steps = 0.01, 0.006, 4000, 200
    p = NoiseProcess(NoiseSpec(bias_random_walk=rw), dt, n_axes, make_rngs(4, 1)[0])
    for _ in range(steps):
        p.apply(np.zeros(n_axes))
    assert math.isclose(p.bias.var(), rw ** 2 * steps * dt, rel_tol=0.08)


def test_gauss_markov_bias_is_stationary():
    dt, rw, tau, n_axes = 0.1, 0.01, 2.0, 4000
    p = NoiseProcess(NoiseSpec(bias_random_walk=rw, bias_correlation_time=tau), dt, n_axes,
                     make_rngs(5, 1)[0])
    for _ in range(300):        # 15 correlation times
        p.apply(np.zeros(n_axes))
    assert math.isclose(p.bias.std(), rw * math.sqrt(tau / 2), rel_tol=0.05)


def test_turn_on_bias_drawn_once_and_quantisation():
    spec = NoiseSpec(turn_on_bias_sigma=0.1, resolution=0.05)
    p = NoiseProcess(spec, 0.01, 3, make_rngs(6, 1)[0])
    a, b = p.apply(np.zeros(3)), p.apply(np.zeros(3))
    assert np.array_equal(a, b) and np.any(a != 0)
    assert np.allclose(np.round(a / 0.05) * 0.05, a)
    p.reset()
    assert not np.array_equal(p.apply(np.zeros(3)), a)


def test_seeded_imu_is_deterministic():
    spec_a = NoiseSpec(noise_density=0.004, bias_random_walk=0.006)
    spec_g = NoiseSpec(noise_density=3e-4, bias_random_walk=4e-5)

    def run(seed):
        imu = ImuModel(Mount(), spec_a, spec_g, 0.01, 0.01, make_rngs(seed, 3), G)
        return np.array([np.concatenate([s.specific_force, s.angular_velocity, s.quaternion])
                         for s in (imu.sample(LEVEL, ZERO, ZERO) for _ in range(50))])
    assert np.array_equal(run(11), run(11))
    assert not np.array_equal(run(11), run(12))


def test_imu_at_rest_mean_is_gravity_within_noise():
    imu = ImuModel(Mount(), NoiseSpec(noise_density=0.004), NoiseSpec(noise_density=3.4e-4), 0.01,
                   0.01, make_rngs(7, 3), G)
    f = np.array([imu.sample(LEVEL, ZERO, ZERO).specific_force for _ in range(500)])
    sigma = 0.004 / math.sqrt(0.01)
    assert np.allclose(f.mean(axis=0), [0, 0, -G], atol=5 * sigma / math.sqrt(500))
    assert math.isclose(imu.accel_variance, sigma ** 2)


def test_depth_meter_pressure_and_port_offset():
    dm = DepthMeter(Mount(np.array([1.0, 0.0, 0.0])), noise=0.0, resolution=0.0, bias=0.0,
                    atmospheric_pressure=101325.0, water_density=1025.0, gravity=G, rng=None)
    s = dm.sample([0, 0, 10.0], LEVEL)
    assert math.isclose(s.pressure, 101325.0 + 1025.0 * G * 10.0)
    assert math.isclose(s.depth, 10.0)
    # bow up 30 deg: a port 1 m forward is 0.5 m shallower
    s = dm.sample([0, 0, 10.0], euler_to_quaternion(0, math.radians(30), 0))
    assert math.isclose(s.true_depth, 9.5) and math.isclose(s.depth, 9.5)
    s = dm.sample([0, 0, -1.0], LEVEL)     # above the surface: atmospheric, depth 0
    assert s.pressure == 101325.0 and s.depth == 0.0


def test_depth_noise_matches_reported_variance_and_resolution():
    dm = DepthMeter(Mount(), noise=20.0, resolution=20.0, bias=0.0, atmospheric_pressure=101325.0,
                    water_density=1025.0, gravity=G, rng=make_rngs(8, 1)[0])
    s = [dm.sample([0, 0, 5.0], LEVEL) for _ in range(5000)]
    p = np.array([x.pressure for x in s])
    assert np.allclose(np.round(p / 20.0) * 20.0, p)           # quantised to 20 Pa
    assert math.isclose(p.var(), s[0].pressure_variance, rel_tol=0.08)
    assert math.isclose(s[0].depth_variance, s[0].pressure_variance / (1025 * G) ** 2)
    assert abs(np.mean([x.depth for x in s]) - 5.0) < 1e-3


def test_odometry_truth_and_noise():
    odo = OdometryModel()
    s = odo.sample([1, 2, 3], LEVEL, [1, 2, 3, 4, 5, 6])
    assert np.allclose(s.position, [1, 2, 3]) and np.allclose(s.angular, [4, 5, 6])
    assert np.all(s.variances == 0)
    noisy = OdometryModel(position_noise=0.1, rng=make_rngs(9, 1)[0])
    x = np.array([noisy.sample([0, 0, 0], LEVEL, ZERO).position for _ in range(3000)])
    assert math.isclose(x.std(), 0.1, rel_tol=0.06)


def test_parse_sensors_defaults_and_mounting():
    cfg = parse_sensors({}, "v.yaml")
    assert cfg.get("imu", "rate") == 100.0 and np.allclose(cfg.imu_mount.position, 0)
    cfg = parse_sensors({"imu": {"position": [0.1, 0, -0.05], "orientation": [0, 0, math.pi],
                                 "accel_noise_density": 0.01},
                         "depth": {"position": [-0.2, 0, 0.1], "rate": 5}}, "v.yaml")
    assert cfg.get("imu", "accel_noise_density") == 0.01 and cfg.get("depth", "rate") == 5.0
    assert np.allclose(rotation_matrix(cfg.imu_mount.quaternion), np.diag([-1, -1, 1]), atol=1e-12)
    assert np.allclose(cfg.depth_mount.position, [-0.2, 0, 0.1])


@pytest.mark.parametrize("raw, key", [
    ({"imu": {"acel_noise_density": 0.1}}, "sensors.imu.acel_noise_density"),
    ({"imu": {"accel_noise_density": -1}}, "sensors.imu.accel_noise_density"),
    ({"depth": {"position": [0, 0]}}, "sensors.depth.position"),
    ({"sonar": {}}, "sensors.sonar"),
    ({"odometry": {"position": [0, 0, 0]}}, "sensors.odometry.position"),
])
def test_parse_sensors_errors_name_file_and_key(raw, key):
    with pytest.raises(VehicleFileError) as e:
        parse_sensors(raw, "config/x.yaml")
    assert key in str(e.value) and "config/x.yaml" in str(e.value)


def test_imu_sample_is_the_strap_down_formula_in_the_sensor_axes_for_any_mount():
    """Noise off except the orientation's: for a rotated, offset mount the sample is
    R_bs^T (v_dot + w x v + w_dot x r + w x (w x r) - R^T g) and R_bs^T w (numpy, np.cross),
    and the orientation q_nb (x) q_bs turned by the rotation vector sigma z, z three standard
    normals of the third generator per sample (a twin generator of the same seed)."""
    from marine_sim.core.kinematics import quaternion_from_rotation_vector, quaternion_multiply

    q_bs = euler_to_quaternion(0.3, -1.2, 2.5)
    mount = Mount(position=np.array([0.1, -0.05, 0.2]), quaternion=q_bs)
    sigma = 0.01
    imu = ImuModel(mount, NoiseSpec(), NoiseSpec(), sigma, 0.004,
                   [np.random.default_rng(i) for i in range(3)])
    twin = np.random.default_rng(2)
    r_bs, r = rotation_matrix(q_bs), mount.position
    q = euler_to_quaternion(0.2, 0.4, -1.0)
    for k in range(20):
        nu, nu_dot = np.sin(np.arange(6) + 0.1 * k), np.cos(np.arange(6) + k)
        w, w_dot = nu[3:], nu_dot[3:]
        a = (nu_dot[:3] + np.cross(w, nu[:3]) + np.cross(w_dot, r)
             + np.cross(w, np.cross(w, r)))
        f_b = a - rotation_matrix(q).T @ np.array([0.0, 0.0, G])
        s = imu.sample(q, nu, nu_dot)
        np.testing.assert_allclose(s.specific_force, r_bs.T @ f_b, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.angular_velocity, r_bs.T @ w, rtol=0, atol=1e-12)
        q_ns = quaternion_multiply(quaternion_multiply(q, q_bs), quaternion_from_rotation_vector(
            sigma * twin.standard_normal(3)))
        q_ns *= np.sign(q_ns[0])
        np.testing.assert_allclose(s.quaternion, q_ns, rtol=0, atol=1e-12)


def test_imu_sample_values_is_sample_and_the_triad_path_the_general_one():
    """The links' path (ImuModel.sample_values on the frame's floats, NoiseProcess's written
    out triad) gives bit for bit what sample() on arrays and the general noise loop give,
    drawing the same numbers from the same generators (one model, one noise stream)."""
    from marine_sim.sensors.config import Mount
    from marine_sim.sensors.imu import ImuModel
    from marine_sim.sensors.noise import NoiseSpec

    def make(mount=Mount(position=np.array([0.1, -0.05, 0.2]))):
        rngs = [np.random.default_rng(i) for i in range(3)]
        return ImuModel(mount, NoiseSpec(0.004, 0.006, 300, 0.01),
                        NoiseSpec(3e-4, 1e-4, 0, 1e-3), 0.01, 0.004, rngs)
    fast, general = make(), make()
    assert fast._accel._triad and fast._gyro._triad
    general._accel._triad = general._gyro._triad = False
    q = np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2])
    for k in range(50):
        nu, nu_dot = np.sin(np.arange(6) + 0.1 * k), np.cos(np.arange(6) + k)
        a, f, w = fast.sample_values(q.tolist(), nu.tolist(), nu_dot.tolist())
        b = general.sample(q, nu, nu_dot)
        assert f == a.specific_force.tolist() == b.specific_force.tolist()
        assert w == a.angular_velocity.tolist() == b.angular_velocity.tolist()
        assert a.quaternion.tolist() == b.quaternion.tolist()
    rotated = Mount(quaternion=np.array([0.0, 1.0, 0.0, 0.0]))
    r1, r2 = make(rotated), make(rotated)
    a, f, w = r1.sample_values(q.tolist(), nu.tolist(), nu_dot.tolist())
    assert f == a.specific_force.tolist() == r2.sample(q, nu, nu_dot).specific_force.tolist()


@pytest.mark.parametrize("unfinished", [1, 7, 1500])   # 1500: past a block of draws
def test_imu_samples_never_finished_still_take_their_orientation_draws(unfinished):
    """A sample whose ImuSample nobody builds (an autopilot frame no topic publishes) still
    takes its orientation noise from the stream: the next built sample is the one it would
    be had every sample been built."""
    from marine_sim.sensors.config import Mount
    from marine_sim.sensors.imu import ImuModel
    from marine_sim.sensors.noise import NoiseSpec

    def make():
        rngs = [np.random.default_rng(i) for i in range(3)]
        return ImuModel(Mount(), NoiseSpec(0.004, 0.006, 300, 0.01),
                        NoiseSpec(3e-4, 1e-4, 0, 1e-3), 0.01, 0.004, rngs)
    lazy, eager = make(), make()
    q, nu, nu_dot = [1.0, 0.0, 0.0, 0.0], [0.1] * 6, [0.2] * 6
    for _ in range(unfinished):
        lazy.sample_triads(q, nu, nu_dot)
        eager.sample_values(q, nu, nu_dot)
    for _ in range(3):
        a, b = lazy.sample_values(q, nu, nu_dot)[0], eager.sample(np.array(q), nu, nu_dot)
        assert a.quaternion.tolist() == b.quaternion.tolist()
        assert a.specific_force.tolist() == b.specific_force.tolist()
