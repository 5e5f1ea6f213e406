"""TF (/tf, /tf_static with the real tf2_msgs type) and the URDF robot description.

Expected values are closed forms of REP-103, written out here (not taken from marine_sim.frames):
an FRD body vector (x, y, z) is (x, -y, -z) in FLU; a NED world vector (n, e, d) is (e, n, -d)
in ENU.  The URDF tests need no ROS; the TF tests skip when rclpy or tf2_msgs is missing.
"""
from __future__ import annotations

import copy
import dataclasses
import importlib.util
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from marine_sim.frames import frame_set
from marine_sim.vehicle.urdf import urdf_for_vehicle
from marine_sim.vehicle.file import load_vehicle, shipped_vehicles
from support.vehicle_factory import make_vehicle

FLU = np.array([1.0, -1.0, -1.0])  # FRD -> FLU component signs
SENSORS = {
    "imu": {"position": [0.1, -0.05, 0.02], "orientation": [0.0, 0.0, math.pi / 2]},
    "dvl": {"position": [0.2, 0.0, 0.12], "orientation": [0.0, 0.0, math.pi / 4]},
    "altimeter": {"position": [-0.1, 0.05, 0.1], "orientation": [0.0, -math.pi / 2, 0.0]},
}


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rpy_matrix(rpy):
    """URDF rpy (fixed axes x, y, z) -> rotation matrix child -> parent."""
    return rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])


def quat_matrix(q):
    """(w, x, y, z) -> rotation matrix (textbook formula)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def expected_mount(convention, position_frd, rpy_frd):
    """(translation, rotation matrix part -> body) of a mount in the convention's body axes."""
    p, r = np.asarray(position_frd, dtype=float), rpy_matrix(rpy_frd)
    if convention == "enu":  # both body and part axes flip y and z
        t = np.diag(FLU)
        return p * FLU, t @ r @ t
    return p, r


@pytest.fixture(scope="module")
def rov(tmp_path_factory):
    """The BlueROV2 Heavy (8 thrusters, diagonal and vertical) with rotated sensor mounts."""
    base = copy.deepcopy(dict(load_vehicle("bluerov2_heavy").raw))
    base.pop("sensors", None)
    return make_vehicle(tmp_path_factory.mktemp("tf"), {"sensors": SENSORS}, base=base)


# --------------------------------------------------------------------------- URDF (no ROS)
def _urdf(vehicle, convention, prefix=""):
    return ET.fromstring(urdf_for_vehicle(vehicle, frame_set(convention, prefix)))


@pytest.mark.parametrize("name", shipped_vehicles())
@pytest.mark.parametrize("convention", ["enu", "ned"])
def test_urdf_has_a_link_per_thruster_sensor_and_fin(name, convention):
    v = load_vehicle(name)
    root = _urdf(v, convention, "r1/")
    links = {link.get("name") for link in root.findall("link")}
    body = "r1/base_link" if convention == "enu" else "r1/base_link_frd"
    suffix = "_link" if convention == "enu" else "_link_frd"
    expected = {body} | {f"r1/thruster_{t}{suffix}" for t in v.actuators.thruster_names}
    expected |= {f"r1/fin_{f}{suffix}" for f in v.actuators.fin_names}
    expected |= {f"r1/{s}{suffix}" for s in v.sensor_config.present - {"odometry"}}
    assert links == expected
    joints = root.findall("joint")
    assert len(joints) == len(links) - 1
    assert all(j.get("type") == "fixed" and j.find("parent").get("link") == body for j in joints)


def test_urdf_hull_sizes_come_from_the_vehicle_file():
    from marine_sim.vehicle.urdf_render import visuals

    remus = load_vehicle("remus100")
    cyl = _urdf(remus, "enu").find("link/visual/geometry/cylinder")   # the main cylinder
    assert float(cyl.get("radius")) == pytest.approx(remus.raw["hydrostatics"]["height"] / 2)
    # nose, cylinder and tail together span the file's length, bow at +L/2
    hull = [v for v in visuals(urdf_for_vehicle(remus, frame_set("enu")))
            if v["link"] == "base_link"]
    ends = [(v["position"][0] - h, v["position"][0] + h) for v in hull
            for h in [v["size"][1] / 2 if v["kind"] == "cylinder" else v["size"][0]]]
    length = remus.raw["cross_flow_drag"]["length"]
    assert min(e[0] for e in ends) == pytest.approx(-length / 2)
    assert max(e[1] for e in ends) == pytest.approx(length / 2)
    rov = load_vehicle("bluerov2_heavy")
    box = _urdf(rov, "enu").find("link/visual/geometry/box")
    size = [float(s) for s in box.get("size").split()]
    assert size[2] == pytest.approx(rov.raw["hydrostatics"]["height"])
    lateral = max(abs(t["position"][1]) for t in rov.raw["thrusters"])
    assert size[1] >= 2 * lateral  # the box encloses every thruster


@pytest.mark.parametrize("convention", ["enu", "ned"])
def test_urdf_joints_match_the_mounts(rov, convention):
    suffix = "_link" if convention == "enu" else "_link_frd"
    joints = {j.find("child").get("link"): j.find("origin")
              for j in _urdf(rov, convention).findall("joint")}
    for sensor, mount in SENSORS.items():
        origin = joints[sensor + suffix]
        t, r = expected_mount(convention, mount["position"], mount["orientation"])
        assert np.allclose([float(x) for x in origin.get("xyz").split()], t, atol=1e-6)
        assert np.allclose(rpy_matrix([float(x) for x in origin.get("rpy").split()]), r, atol=1e-5)
    for t in rov.raw["thrusters"]:
        origin = joints[f"thruster_{t['name']}{suffix}"]
        d = np.asarray(t["direction"], dtype=float) / np.linalg.norm(t["direction"])
        sign = FLU if convention == "enu" else np.ones(3)
        x_axis = rpy_matrix([float(x) for x in origin.get("rpy").split()])[:, 0]
        assert np.allclose(x_axis, d * sign, atol=1e-5), t["name"]  # x along the thrust


# --------------------------------------------------------------------------- TF over DDS
def _need_tf():
    if importlib.util.find_spec("rclpy") is None:
        pytest.skip("rclpy not importable (needs the Python 3.11 ROS 2 wheels or a ROS 2 install)")
    from marine_sim.ros import tf

    if not tf.available():
        pytest.skip("tf2_msgs not importable: `bash tools/build_ros_messages.sh .venv` builds it")
    return tf


@pytest.fixture(scope="module")
def dds(ros_domain_id):
    """A publishing node and a subscribing node in their own rclpy context, spun in a thread."""
    import threading

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    _need_tf()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    pub_node = rclpy.create_node("tf_test_pub", context=ctx)
    sub_node = rclpy.create_node("tf_test_sub", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(pub_node)
    ex.add_node(sub_node)
    thread = threading.Thread(target=ex.spin, daemon=True)
    thread.start()
    yield pub_node, sub_node
    ex.shutdown(timeout_sec=2.0)
    pub_node.destroy_node()
    sub_node.destroy_node()
    ctx.try_shutdown()


def _subscribe(node, topic, latched):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from tf2_msgs.msg import TFMessage
    from support.ros_tools import Collector

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                     else DurabilityPolicy.VOLATILE)
    got = Collector()
    return node.create_subscription(TFMessage, topic, got, qos), got


def _rotation(tf_rotation):
    return quat_matrix([tf_rotation.w, tf_rotation.x, tf_rotation.y, tf_rotation.z])


@pytest.mark.parametrize("convention", ["enu", "ned"])
def test_static_transforms_match_the_mounts(dds, rov, convention):
    from support.ros_tools import wait_for

    tf = _need_tf()
    pub_node, sub_node = dds
    prefix = f"{convention}_rov/"
    topic = f"/test_{convention}/tf_static"
    broadcaster = tf.TfBroadcaster(pub_node, frame_set(convention, prefix), rov,
                                   tf_topic=f"/test_{convention}/tf", static_topic=topic)
    broadcaster.publish_static(t=12.5)  # before anyone subscribes: transient local delivers it
    sub, got = _subscribe(sub_node, topic, latched=True)
    try:
        msg = wait_for(got.last, 10.0, what=f"a latched TFMessage on {topic}")
    finally:
        sub_node.destroy_subscription(sub)
    body = prefix + ("base_link" if convention == "enu" else "base_link_frd")
    suffix = "_link" if convention == "enu" else "_link_frd"
    by_child = {ts.child_frame_id: ts for ts in msg.transforms}
    n_parts = len(SENSORS) + 1 + len(rov.raw["thrusters"])  # + depth; odometry has no mount
    assert len(by_child) == len(msg.transforms) == n_parts
    assert all(ts.header.frame_id == body for ts in msg.transforms)
    assert all((ts.header.stamp.sec, ts.header.stamp.nanosec) == (12, 500_000_000)
               for ts in msg.transforms)
    for sensor, mount in SENSORS.items():
        ts = by_child[prefix + sensor + suffix]
        t, r = expected_mount(convention, mount["position"], mount["orientation"])
        tr = ts.transform.translation
        assert np.allclose([tr.x, tr.y, tr.z], t, atol=1e-9), sensor
        assert np.allclose(_rotation(ts.transform.rotation), r, atol=1e-9), sensor
    assert prefix + "depth" + suffix in by_child


@pytest.mark.parametrize("convention", ["enu", "ned"])
def test_dynamic_transform_is_the_given_pose(dds, rov, convention):
    from marine_sim.core.kinematics import euler_to_quaternion
    from marine_sim.ros.serialise import FastPacker
    from support.ros_tools import wait_for

    tf = _need_tf()
    pub_node, sub_node = dds
    topic = f"/test_{convention}/dyn/tf"
    frames = frame_set(convention, "v/")
    broadcaster = tf.TfBroadcaster(pub_node, frames, rov, tf_topic=topic,
                                   static_topic=f"/test_{convention}/dyn/tf_static")
    sub, got = _subscribe(sub_node, topic, latched=False)
    try:
        wait_for(lambda: pub_node.count_subscribers(topic) > 0, 10.0, what="tf subscriber")
        n, e, d, yaw, pitch, roll = 3.0, -2.0, 5.0, 0.7, 0.2, -0.1
        q_ned_frd = euler_to_quaternion(roll, pitch, yaw)
        msg = FastPacker(frames, tf=True).pack_tf(101.25, [n, e, d], q_ned_frd)   # CDR bytes
        # a subscriber matched on our side may not be matched on the writer's yet: republish
        wait_for(lambda: (broadcaster.publish(msg), len(got))[1], 10.0,
                 what=f"a TFMessage on {topic}")
    finally:
        sub_node.destroy_subscription(sub)
    (ts,) = got.last().transforms
    assert (ts.header.stamp.sec, ts.header.stamp.nanosec) == (101, 250_000_000)
    r_ned_frd = rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)
    tr = [ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z]
    if convention == "enu":
        assert (ts.header.frame_id, ts.child_frame_id) == ("v/odom", "v/base_link")
        assert np.allclose(tr, [e, n, -d])
        t_enu_ned = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
        expected = t_enu_ned @ r_ned_frd @ np.diag(FLU)
    else:
        assert (ts.header.frame_id, ts.child_frame_id) == ("v/odom_ned", "v/base_link_frd")
        assert np.allclose(tr, [n, e, d])
        expected = r_ned_frd
    assert np.allclose(_rotation(ts.transform.rotation), expected, atol=1e-9)


def test_robot_description_is_latched(dds, rov):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from support.ros_tools import Collector, wait_for

    tf = _need_tf()
    pub_node, sub_node = dds
    desc = tf.RobotDescriptionPublisher(pub_node, frame_set("enu"), rov,
                                        topic="/test/robot_description")
    got = Collector()
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    sub = sub_node.create_subscription(String, "/test/robot_description", got, qos)
    try:
        msg = wait_for(got.last, 10.0, what="the latched robot_description")
    finally:
        sub_node.destroy_subscription(sub)
    assert msg.data == desc.urdf
    assert ET.fromstring(msg.data).get("name") == rov.name


@pytest.mark.skipif(importlib.util.find_spec("sensor_msgs") is None, reason="no sensor_msgs")
@pytest.mark.parametrize("convention, world, want", [("enu", "odom", [2.0, 1.0, -3.0]),
                                                     ("ned", "odom_ned", [1.0, 2.0, 3.0])])
def test_gnss_velocity_is_in_the_world_frames_axes(convention, world, want):
    """A velocity over ground NED (1, 2, 3) m/s: (e, n, -d) in odom (ENU), as is in odom_ned,
    never labelled with the body-fixed antenna frame; without a fix there is no velocity and
    the position covariance is unknown."""
    from sensor_msgs.msg import NavSatFix

    from marine_sim.ros.messages import NavPacker
    from marine_sim.sensors.gnss import GnssSample

    packer = NavPacker(frame_set(convention), ["gnss"])
    c = np.diag([0.1, 0.2, 0.3])
    fix = GnssSample(True, 0, "fix", 59.0, 10.0, 1.0, np.array([1.0, 2.0, 3.0]), c, c,
                     np.zeros(3))
    m, v = packer.pack_gnss(1.0, fix)
    assert v.header.frame_id == world and m.header.frame_id.startswith("gnss_link")
    lin = v.twist.twist.linear
    assert [lin.x, lin.y, lin.z] == want
    var = np.diag(np.asarray(v.twist.covariance).reshape(6, 6))[:3]
    assert var.tolist() == ([0.2, 0.1, 0.3] if convention == "enu" else [0.1, 0.2, 0.3])
    assert m.position_covariance_type == NavSatFix.COVARIANCE_TYPE_KNOWN
    m, v = packer.pack_gnss(2.0, dataclasses.replace(fix, fix=False, lat_deg=math.nan))
    assert v is None and m.position_covariance_type == NavSatFix.COVARIANCE_TYPE_UNKNOWN
    assert list(m.position_covariance) == [0.0] * 9


@pytest.mark.skipif(importlib.util.find_spec("sensor_msgs") is None, reason="no sensor_msgs")
def test_dvl_altitude_is_a_stamped_range_in_the_dvl_frame():
    """dvl/altitude: a sensor_msgs/Range stamped like dvl/twist, in dvl_link, with the DVL's
    altitude window, beam cone and variance; +inf (REP-117: nothing detected) without lock."""
    from sensor_msgs.msg import Range

    from marine_sim.ros.messages import NavPacker
    from marine_sim.sensors.dvl import DvlSample

    rov = load_vehicle("bluerov2_heavy")
    from marine_sim.sensors.suite import SensorSuite
    dvl = SensorSuite(rov.sensor_config, None, {}, 100.0, 1, 1025.0, 9.81).dvl
    packer = NavPacker(frame_set("enu"), ["dvl"], dvl)
    nan3 = np.full(3, math.nan)
    lock = DvlSample(np.array([0.5, 0.0, 0.0]), np.eye(3) * 1e-4, 4.25, 2.5e-5, True,
                     np.full(4, 5.0), np.zeros(4))
    twist, alt = packer.pack_dvl(12.5, lock)
    assert isinstance(alt, Range) and alt.header == twist.header
    assert alt.header.frame_id == "dvl_link" and alt.header.stamp.sec == 12
    assert (alt.range, alt.min_range, alt.max_range) == pytest.approx(
        (4.25, dvl.min_altitude, dvl.max_altitude))
    assert alt.field_of_view == pytest.approx(2 * dvl.beam_angle)
    assert alt.variance == pytest.approx(2.5e-5)
    _twist, alt = packer.pack_dvl(13.0, dataclasses.replace(lock, velocity=nan3,
                                                             altitude=math.nan, valid=False))
    assert alt.range == math.inf
