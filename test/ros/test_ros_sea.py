"""The sea as node parameters: `sea:=parameters` with a regular wave, and the wave elevation
at the vehicle on `wave_elevation`, checked against the closed form eta = a cos(k x - w t)."""
import math

import pytest

pytest.importorskip("rclpy")

from geometry_msgs.msg import PointStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402

from support.ros_tools import SimProcess, wait_for  # noqa: E402

H, TP, DIRECTION = 0.6, 4.0, 0.0           # regular wave: height [m], period [s], towards N


def test_wave_elevation_topic_is_the_closed_form_of_a_regular_wave(ros):
    p = SimProcess("vehicle:=bluerov2_heavy", "real_time_factor:=2.0",
                   "initial_pose:=[0.0, 0.0, 3.0, 0.0, 0.0, 0.0]", "sea:=parameters",
                   "waves_spectrum:=regular", f"waves_hs:={H}", f"waves_tp:={TP}",
                   f"waves_direction:={DIRECTION}")
    waves = ros.subscribe(PointStamped, "wave_elevation")
    odom = ros.subscribe(Odometry, "odom")
    try:
        def sim_span():        # [s] of sim time the received messages cover
            msgs = waves.msgs()
            stamp = lambda m: m.header.stamp.sec + m.header.stamp.nanosec * 1e-9  # noqa: E731
            return stamp(msgs[-1]) - stamp(msgs[0]) if len(msgs) > 1 else 0.0

        # a whole wave period (the first messages may fall in a trough when discovery is late)
        wait_for(lambda: (len(waves) >= 50 and sim_span() >= 1.25 * TP) or not p.alive(), 120,
                 what="a wave period on wave_elevation")
        w = 2 * math.pi / TP
        k = w * w / 9.81                           # deep water: no seabed
        checked, crest = 0, 0.0
        for m in waves.msgs():
            t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            assert m.header.frame_id == "odom"
            east, north, eta = m.point.x, m.point.y, m.point.z       # ENU
            expect = 0.5 * H * math.cos(k * (north * math.cos(DIRECTION)
                                             + east * math.sin(DIRECTION)) - w * t)
            assert eta == pytest.approx(expect, abs=1e-9), t
            crest = max(crest, eta)
            checked += 1
        assert checked >= 50 and crest > 0.25      # it saw the wave, not a calm sea
        # the point is the vehicle's horizontal position of the same sample as odom
        poses = {(o.header.stamp.sec, o.header.stamp.nanosec): o.pose.pose.position
                 for o in odom.msgs()}
        same = [(m, poses[(m.header.stamp.sec, m.header.stamp.nanosec)]) for m in waves.msgs()
                if (m.header.stamp.sec, m.header.stamp.nanosec) in poses]
        assert len(same) >= 10
        assert all((m.point.x, m.point.y) == (o.x, o.y) for m, o in same)
    finally:
        ros.unsubscribe_all()
        p.stop()

