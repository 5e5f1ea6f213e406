"""The recorder's CDR bytes are deterministic (alignment padding zeroed, values kept), and the
fast path's per-tick bytes are rclpy's serialisation of the same messages."""
import numpy as np
import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from marine_sim.ros.cdr import zero_padding  # noqa: E402


def test_padding_after_a_string_is_zeroed_and_the_message_unchanged():
    m = Odometry()
    m.header.frame_id = "base_link"        # 4 + 4 + 4 + 10 bytes: 2 bytes of padding follow
    m.child_frame_id = "b"
    m.pose.pose.position.x = 1.5
    data = bytearray(serialize_message(m))
    gap = 4 + 8 + 4 + len("base_link") + 1            # header, stamp, length, text + NUL
    data[gap:gap + 2] = b"\xff\xff"                     # what uninitialised memory may hold
    clean = zero_padding(bytes(data), m)
    assert clean[gap:gap + 2] == b"\x00\x00"
    assert deserialize_message(clean, Odometry) == m


@pytest.mark.parametrize("msg", [
    JointState(name=["t1", "t22", "t333"], velocity=[1.0, 2.0, 3.0], effort=[4.0, 5.0, 6.0]),
    DiagnosticArray(status=[DiagnosticStatus(name="sim", message="ok", hardware_id="x",
                                             values=[KeyValue(key="a", value="bcd")])]),
])
def test_round_trip(msg):
    data = serialize_message(msg)
    clean = zero_padding(data, msg)
    assert len(clean) == len(data)
    assert deserialize_message(clean, type(msg)) == msg


# ------------------------------------------------------------ the fast path's per-tick bytes
def _samples(rng, n):
    """n ticks of odometry/IMU/depth samples; the variances change once (covariances rewritten)."""
    from marine_sim.sensors.depth import DepthSample
    from marine_sim.sensors.imu import ImuSample
    from marine_sim.sensors.odometry import OdomSample

    out = []
    for i in range(n):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        var = 0.01 if i < n // 2 else 0.04
        out.append((OdomSample(rng.normal(size=3) * 10, q, rng.normal(size=3),
                               rng.normal(size=3), np.full(6, var), np.full(6, 2 * var)),
                    ImuSample(rng.normal(size=3), rng.normal(size=3), q, var, 2 * var, 3 * var),
                    DepthSample(1e5 + rng.uniform(0, 1e5), 4.0, rng.uniform(0, 10), var, 0.0),
                    rng.normal(size=4) * 30, rng.normal(size=4) * 40, rng.normal(size=2)))
    return out


def _expected(f, names, fins, t, odom, imu, depth, speed, thrust, fin):
    """The messages as rclpy objects, each field set from its definition (sensor_msgs, REP-103
    /105/145 through the FrameSet's conversions), keyed like the topic table."""
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import FluidPressure, Imu, JointState

    from marine_sim.ros.messages import stamp

    def vec(dst, v):
        dst.x, dst.y, dst.z = (float(x) for x in v)

    def quat(dst, q):
        dst.w, dst.x, dst.y, dst.z = (float(x) for x in q)

    out = {"clock": Clock(clock=stamp(t))}
    o = Odometry()
    o.header.stamp, o.header.frame_id, o.child_frame_id = stamp(t), f.world, f.body
    vec(o.pose.pose.position, f.world_pos_out(odom.position))
    quat(o.pose.pose.orientation, f.quat_out(odom.quaternion))
    vec(o.twist.twist.linear, f.body_vec_out(odom.linear))
    vec(o.twist.twist.angular, f.body_vec_out(odom.angular))
    o.pose.covariance = np.diag(odom.variances).ravel()
    o.twist.covariance = np.diag(odom.twist_variances).ravel()
    out["odom"] = o
    m = Imu()
    m.header.stamp, m.header.frame_id = stamp(t), f.imu
    quat(m.orientation, f.quat_out(imu.quaternion))
    vec(m.angular_velocity, f.body_vec_out(imu.angular_velocity))
    vec(m.linear_acceleration, f.body_vec_out(imu.specific_force))
    m.orientation_covariance = np.diag([imu.orientation_variance] * 3).ravel()
    m.angular_velocity_covariance = np.diag([imu.gyro_variance] * 3).ravel()
    m.linear_acceleration_covariance = np.diag([imu.accel_variance] * 3).ravel()
    out["imu"] = m
    out["pressure"] = FluidPressure(fluid_pressure=float(depth.pressure),
                                    variance=float(depth.pressure_variance))
    out["pressure"].header.stamp, out["pressure"].header.frame_id = stamp(t), f.depth
    d = PoseWithCovarianceStamped()
    d.header.stamp, d.header.frame_id = stamp(t), f.world
    d.pose.pose.position.z = float(f.depth_out(depth.depth))
    d.pose.pose.orientation.w = 1.0
    cov = np.diag([1e6] * 6)             # the unmeasured entries: "unobserved"
    cov[2, 2] = depth.depth_variance
    d.pose.covariance = cov.ravel()
    out["depth"] = d
    out["thrusters"] = JointState(name=names, velocity=[2 * np.pi * x for x in speed],
                                  effort=[float(x) for x in thrust])
    out["fins"] = JointState(name=fins, position=[float(x) for x in fin])
    for k in ("thrusters", "fins"):
        out[k].header.stamp = stamp(t)
    return out


@pytest.mark.parametrize("convention", ["enu", "ned"])
def test_fast_path_bytes_are_rclpys_serialisation_byte_for_byte(convention):
    """Each per-tick topic's bytes are ``serialize_message`` of the message built field by
    field (padding zeroed), and deserialise to it, also after the variances change."""
    from marine_sim.frames import frame_set
    from marine_sim.ros.serialise import FastPacker
    from marine_sim.ros.tf import available

    frames = frame_set(convention, "p/")
    names, fins = ["t1", "t2", "t3", "t4"], ["f1", "f2"]
    fast = FastPacker(frames, names, fins, tf=available())
    rng = np.random.default_rng(7)
    for k, (odom, imu, depth, speed, thrust, fin) in enumerate(_samples(rng, 8)):
        t = 0.001 * k + 123.0 + rng.uniform(0, 1e-3)
        want = _expected(frames, names, fins, t, odom, imu, depth, speed, thrust, fin)
        got = {"clock": fast.pack_clock(t), "odom": fast.pack_odom(t, odom),
               "imu": fast.pack_imu(t, imu), "pressure": fast.pack_pressure(t, depth),
               "depth": fast.pack_depth(t, depth),
               "thrusters": fast.pack_thrusters(t, speed, thrust), "fins": fast.pack_fins(t, fin)}
        if available():
            from geometry_msgs.msg import TransformStamped
            from tf2_msgs.msg import TFMessage

            from marine_sim.ros.messages import stamp

            ts = TransformStamped(child_frame_id=frames.body)
            ts.header.stamp, ts.header.frame_id = stamp(t), frames.world
            tr, rot = ts.transform.translation, ts.transform.rotation
            tr.x, tr.y, tr.z = (float(x) for x in frames.world_pos_out(odom.position))
            rot.w, rot.x, rot.y, rot.z = (float(x) for x in frames.quat_out(odom.quaternion))
            want["tf"] = TFMessage(transforms=[ts])
            got["tf"] = fast.pack_tf(t, odom.position, odom.quaternion)
        for key, msg in want.items():
            data = got[key]
            assert isinstance(data, bytes)
            assert deserialize_message(data, type(msg)) == msg, (k, key)
            assert data == zero_padding(serialize_message(msg), msg), (k, key)


def test_fast_path_without_thrusters_or_fins():
    """A vehicle without fins (or thrusters): empty joint lists, still rclpy's bytes."""
    from marine_sim.frames import frame_set
    from marine_sim.ros.messages import stamp
    from marine_sim.ros.serialise import FastPacker

    one = FastPacker(frame_set("enu"), ["t1"], [])
    none = FastPacker(frame_set("ned"))
    for t in (0.0, 1.25):
        want = JointState()
        want.header.stamp = stamp(t)
        for data in (one.pack_fins(t, []), none.pack_thrusters(t, [], []), none.pack_fins(t, [])):
            assert data == zero_padding(serialize_message(want), want)
        want.name, want.velocity, want.effort = ["t1"], [2 * np.pi * 3.0], [-4.0]
        assert one.pack_thrusters(t, [3.0], [-4.0]) == zero_padding(serialize_message(want), want)


def test_bytes_the_serializer_leaves_after_the_last_field_are_zeroed():
    m = JointState(name=["f1", "f2"], position=[1.0, 2.0])
    data = bytearray(serialize_message(m))
    end = 68            # header 4, stamp 8, frame_id 5 (+3), names 16, positions 4 + 16, 2 x 4
    assert len(data) > end
    data[end:] = b"\xab" * (len(data) - end)
    clean = zero_padding(bytes(data), m)
    assert clean[end:] == bytes(len(data) - end)
    assert deserialize_message(clean, JointState) == m
