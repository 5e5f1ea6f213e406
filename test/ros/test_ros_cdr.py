"""The recorder's CDR bytes are deterministic: alignment padding is zeroed, values kept."""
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
