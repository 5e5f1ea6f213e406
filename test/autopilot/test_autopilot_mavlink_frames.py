"""FramePacker packs the very bytes pymavlink packs (the PX4 link's per-frame messages)."""
import math
import random

import pytest
from pymavlink.dialects.v20 import common as mavlink

from marine_sim.autopilot.mavlink_frames import FrameDecoder, FramePacker


def _cases(r):
    q = [r.uniform(-1, 1) for _ in range(4)]
    unknown = [math.nan] + [0.0] * 20
    maybe_zero = [r.uniform(-10, 10) if r.random() > 0.3 else 0.0 for _ in range(13)]
    return {   # trailing zero fields included: MAVLink 2 strips zero bytes at the end
        "HIL_SENSOR": (r.randrange(1, 2 ** 40), *maybe_zero, 0x1BFF, r.choice([0, 3])),
        "HIL_STATE_QUATERNION": (r.randrange(1, 2 ** 40), q, 0.1, 0.0, -0.3,
                                 r.randrange(-900000000, 900000000), 5, 0, 1, 0, 0, 0, 0,
                                 r.choice([0, 1000]), 0, 0),
        "ODOMETRY": (5, 1, 12, 0.1, 0.2, 0.0, q, 0, 0, 0, 0, 0, 0, unknown, unknown, 0, 6,
                     r.choice([0, 100])),
        "HIL_GPS": (5, 3, 473977418, 85455939, r.choice([0, 1000]), 100, 200, 0, 0, 0, 0,
                    65535, 10, 0, 0),
    }


@pytest.mark.parametrize("name", ["HIL_SENSOR", "HIL_STATE_QUATERNION", "ODOMETRY", "HIL_GPS"])
def test_packs_what_pymavlink_packs(name):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=51)
    packer = FramePacker(mav, mavlink, name)
    r = random.Random(name)
    for k in range(300):
        mav.seq = k % 256
        args = _cases(r)[name]
        want = getattr(mav, f"{name.lower()}_encode")(*args).pack(mav)
        assert packer.pack(*args) == want
    (msg,) = mavlink.MAVLink(None).parse_buffer(packer.pack(*args))
    assert msg.get_type() == name


def test_signed_connection_goes_through_pymavlink():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=51)
    mav.signing.secret_key, mav.signing.sign_outgoing = bytes(32), True
    mav.signing.timestamp = 7
    args = _cases(random.Random(0))["HIL_SENSOR"]
    packed = FramePacker(mav, mavlink, "HIL_SENSOR").pack(*args)
    assert packed[2] & mavlink.MAVLINK_IFLAG_SIGNED and len(packed) > 13 + 6


def test_decodes_what_pymavlink_decodes():
    px4 = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    ours = mavlink.MAVLink(None, srcSystem=1, srcComponent=51)
    decoder = FrameDecoder(ours, mavlink, "HIL_ACTUATOR_CONTROLS")
    r = random.Random(3)
    for k in range(300):
        controls = [r.choice([0.0, -1.0, -3.0, r.uniform(-1, 1)]) for _ in range(16)]
        mode, flags = r.choice([0, 1, 129]), r.choice([0, 1])   # 0, 0: trailing zeros stripped
        data = px4.hil_actuator_controls_encode(k * 4000, controls, mode, flags).pack(px4)
        fast = decoder.decode(data)
        (slow,) = mavlink.MAVLink(None).parse_buffer(data)
        assert fast.get_type() == "HIL_ACTUATOR_CONTROLS"
        assert fast.to_dict() == slow.to_dict()


def test_anything_but_one_clean_answer_is_left_to_pymavlink():
    px4 = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    ours = mavlink.MAVLink(None, srcSystem=1, srcComponent=51)
    decoder = FrameDecoder(ours, mavlink, "HIL_ACTUATOR_CONTROLS")
    answer = px4.hil_actuator_controls_encode(4000, [0.1] * 16, 129, 1).pack(px4)
    heartbeat = px4.heartbeat_encode(0, 12, 129, 0, 0).pack(px4)
    corrupt = answer[:-1] + bytes([answer[-1] ^ 1])
    for data in (answer + heartbeat, heartbeat, corrupt, answer[:20], b""):
        assert decoder.decode(data) is None
    ours.parse_buffer(answer[:20])         # a partial frame waits in pymavlink's buffer
    assert decoder.decode(answer) is None
