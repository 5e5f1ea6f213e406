"""The node publishes the navigation sensors and TF of BlueROV2 Heavy over a seabed: DVL
(bottom lock, velocity in its frame), altimeter + depth = seabed depth, GNSS without a fix
under water, the magnetometer, /tf equal to odom, /tf_static with the sensor frames."""
import math
import time

import pytest

pytest.importorskip("rclpy")

from geometry_msgs.msg import TwistWithCovarianceStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import MagneticField, NavSatFix, NavSatStatus, Range  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from support.ros_tools import SimProcess, wait_for  # noqa: E402
from support.timing import slack  # noqa: E402

SEABED = 6.0


def test_nav_sensors_and_tf(ros):
    tf2 = pytest.importorskip("tf2_msgs.msg")
    p = SimProcess("vehicle:=bluerov2_heavy", f"seabed_depth:={SEABED}", "real_time_factor:=2.0",
                   "seed:=5", "initial_pose:=[0.0, 0.0, 3.0, 0.0, 0.0, 0.0]")
    subs = {"odom": ros.subscribe(Odometry, "odom"),
            "dvl": ros.subscribe(TwistWithCovarianceStamped, "dvl/twist"),
            "alt": ros.subscribe(Range, "altimeter"),
            "fix": ros.subscribe(NavSatFix, "gnss/fix"),
            "mag": ros.subscribe(MagneticField, "magnetometer"),
            "tf": ros.subscribe(tf2.TFMessage, "/tf"),
            "static": ros.subscribe(tf2.TFMessage, "/tf_static", latched=True)}
    pub = ros.publisher(Float64MultiArray, "thrusters/cmd")
    try:
        wait_for(lambda: all(len(c) >= 3 for k, c in subs.items() if k != "static")
                 or not p.alive(), 60, what="every navigation topic")
        assert p.alive(), p.output()
        # surge forward at 0.5 m/s-ish: the DVL sees it in its frame (x forward, FLU y, z)
        wait_for(lambda: pub.get_subscription_count() > 0, 10, what="command subscription")
        # 6 s of sim time (3 s wall at real_time_factor 2 on a quiet machine; a loaded one
        # falls behind, and the manoeuvre is the same in sim time)
        def t_odom():
            h = subs["odom"].last().header.stamp
            return h.sec + h.nanosec * 1e-9
        t0, end = t_odom(), time.monotonic() + slack(20.0)
        while t_odom() < t0 + 6.0:
            assert time.monotonic() < end, "sim time did not advance 6 s"
            pub.publish(Float64MultiArray(data=[8.0, 8.0, -8.0, -8.0, 0, 0, 0, 0]))
            time.sleep(0.05)              # a 20 Hz controller
        o = subs["odom"].last()
        d = subs["dvl"].last()
        u = o.twist.twist.linear.x
        assert abs(u) > 0.05
        assert abs(d.twist.twist.linear.x - u) < 0.05 + 0.2 * abs(u)
        assert d.twist.covariance[0] > 0                  # bottom lock: honest covariance
        depth = -o.pose.pose.position.z
        alt = subs["alt"].last()
        assert math.isfinite(alt.range)
        assert abs(alt.range + depth - SEABED) < 0.3      # + the altimeter's mounting offset
        fix = subs["fix"].last()
        assert fix.status.status == NavSatStatus.STATUS_NO_FIX    # submerged: no fix
        b = subs["mag"].last().magnetic_field
        assert 20e-6 < math.sqrt(b.x ** 2 + b.y ** 2 + b.z ** 2) < 70e-6   # tesla, Earth field
        # /tf equals odom (position and orientation) at every stamp both have
        tfs = {(m.transforms[0].header.stamp.sec, m.transforms[0].header.stamp.nanosec): m
               for m in subs["tf"].msgs()}
        matched = 0
        for om in subs["odom"].msgs():
            key = (om.header.stamp.sec, om.header.stamp.nanosec)
            if key not in tfs:
                continue
            tf = tfs[key].transforms[0]
            assert (tf.header.frame_id, tf.child_frame_id) == (om.header.frame_id,
                                                                om.child_frame_id)
            tr, rq = tf.transform.translation, tf.transform.rotation
            pp, oq = om.pose.pose.position, om.pose.pose.orientation
            assert [tr.x, tr.y, tr.z] == [pp.x, pp.y, pp.z], key
            assert [rq.w, rq.x, rq.y, rq.z] == [oq.w, oq.x, oq.y, oq.z], key
            matched += 1
        assert matched >= 10, f"only {matched} /tf messages with an odometry stamp"
        wait_for(lambda: len(subs["static"]) >= 1, 10, what="/tf_static")
        frames = {t.child_frame_id for t in subs["static"].last().transforms}
        assert {"dvl_link", "altimeter_link", "gnss_link", "magnetometer_link",
                "imu_link"} <= frames
    finally:
        ros.unsubscribe_all()
        assert p.stop() == 0, p.output()
