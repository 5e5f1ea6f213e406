"""The recorder's CDR bytes are deterministic: alignment padding is zeroed, values kept."""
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


# --------------------------------------------------------------- the node's in-place wire bytes
def _samples(rng, n):
    """n ticks of odometry/IMU/depth samples; the variances change once (template remade)."""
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


@pytest.fixture(scope="module")
def ros_node():
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("wire_test", context=ctx)
    yield node
    node.destroy_node()
    ctx.try_shutdown()


@pytest.mark.parametrize("convention", ["enu", "ned"])
def test_wire_bytes_are_the_slow_messages_field_for_field_and_byte_for_byte(convention, ros_node):
    from marine_sim.frames import frame_set
    from marine_sim.ros.messages import Packer
    from marine_sim.ros.tf import TfBroadcaster, available
    from marine_sim.ros.wire import WirePacker
    from marine_sim.vehicle.file import load_vehicle

    frames = frame_set(convention, "p/")
    names, fins = ["t1", "t2", "t3", "t4"], ["f1", "f2"]
    tf = TfBroadcaster(ros_node, frames, load_vehicle("uris"), tf_topic=f"tf_{convention}",
                       static_topic=f"tfs_{convention}") if available() else None
    fast = WirePacker(Packer(frames, names, fins), tf)
    slow = Packer(frames, names, fins)
    rng = np.random.default_rng(7)
    for k, (odom, imu, depth, speed, thrust, fin) in enumerate(_samples(rng, 8)):
        t = 0.001 * k + 123.0 + rng.uniform(0, 1e-3)
        pairs = [(fast.pack_clock(t), slow.pack_clock(t)),
                 (fast.pack_odom(t, odom), slow.pack_odom(t, odom)),
                 (fast.pack_imu(t, imu), slow.pack_imu(t, imu)),
                 (fast.pack_pressure(t, depth), slow.pack_pressure(t, depth)),
                 (fast.pack_depth(t, depth), slow.pack_depth(t, depth)),
                 (fast.pack_thrusters(t, speed, thrust), slow.pack_thrusters(t, speed, thrust)),
                 (fast.pack_fins(t, fin), slow.pack_fins(t, fin))]
        if tf is not None:
            slow_tf = TfBroadcaster(ros_node, frames, load_vehicle("uris"),
                                    tf_topic=f"tf2_{convention}", static_topic=f"ts2_{convention}")
            pairs.append((fast.pack_tf(t, odom.position, odom.quaternion),
                          slow_tf.transform_msg(t, odom.position, odom.quaternion)))
        for data, msg in pairs:
            assert isinstance(data, bytes)
            assert deserialize_message(data, type(msg)) == msg, (k, type(msg).__name__)
            assert data == zero_padding(serialize_message(msg), msg), (k, type(msg).__name__)


def test_bytes_the_serializer_leaves_after_the_last_field_are_zeroed():
    m = JointState(name=["f1", "f2"], position=[1.0, 2.0])
    data = bytearray(serialize_message(m))
    end = 68            # header 4, stamp 8, frame_id 5 (+3), names 16, positions 4 + 16, 2 x 4
    assert len(data) > end
    data[end:] = b"\xab" * (len(data) - end)
    clean = zero_padding(bytes(data), m)
    assert clean[end:] == bytes(len(data) - end)
    assert deserialize_message(clean, JointState) == m
