"""Fins through the node: REMUS 100 (propeller + rudder + stern plane) over real DDS."""
import math

import pytest

pytest.importorskip("rclpy")

from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402

from support.ros_tools import SimProcess, wait_for  # noqa: E402


def test_remus_rudder_through_fins_cmd_turns_starboard_and_bad_fin_input_is_rejected(ros):
    p = SimProcess("vehicle:=remus100", "command_mode:=rpm", "real_time_factor:=5.0",
                   "command_timeout:=0.0", "seed:=2")
    try:
        odom = ros.subscribe(Odometry, "odom")
        fins = ros.subscribe(JointState, "fins/state")
        wait_for(lambda: len(odom) > 5 and len(fins) > 5 or not p.alive(), 60,
                 what="REMUS odometry and fin state")
        assert p.alive(), p.output()
        assert list(fins.last().name) == ["rudder", "stern_plane"]
        assert "1 thruster [propeller], 2 fins;" in p.output()      # counted in words
        thr = ros.publisher(Float64MultiArray, "thrusters/cmd")
        fin = ros.publisher(Float64MultiArray, "fins/cmd")
        rudder = ros.publisher(Float64, "fins/rudder/cmd")
        rudder_angle = 0.15
        wait_for(lambda: min(thr.get_subscription_count(), fin.get_subscription_count(),
                             rudder.get_subscription_count()) > 0, 30,
                 what="the node subscribed to the command topics")

        def command_and_check():  # like a controller: keep publishing (best-effort topics)
            thr.publish(Float64MultiArray(data=[1200.0]))
            fin.publish(Float64MultiArray(data=[rudder_angle, 0.0]))
            return abs(fins.last().position[0] - rudder_angle) < 1e-3
        wait_for(command_and_check, 30, period=0.05, what="rudder at its commanded angle")
        # positive rudder turns a REMUS to starboard: r > 0 in FRD, yaw rate < 0 about FLU z
        wait_for(lambda: odom.last().twist.twist.angular.z < -0.02, 60, what="a starboard turn")
        assert odom.last().twist.twist.linear.x > 0.5
        # NaN, wrong length and out-of-range fin commands are rejected; the angle stays
        def send_bad_and_check():
            fin.publish(Float64MultiArray(data=[float("nan"), 0.0]))
            fin.publish(Float64MultiArray(data=[0.1]))
            rudder.publish(Float64(data=1.5))  # beyond the 15 deg limit
            out = p.output()
            return ("fins/rudder/cmd: rejected" in out and "non-finite" in out
                    and "expected 2 values" in out)
        wait_for(send_bad_and_check, 30, period=0.1, what="the three rejection warnings")
        t_end = fins.last().header.stamp.sec + 2
        wait_for(lambda: fins.last().header.stamp.sec >= t_end, 30, what="two more seconds")
        assert math.isclose(fins.last().position[0], rudder_angle, abs_tol=1e-3)
        assert p.alive()
    finally:
        assert p.stop() == 0, p.output()
        ros.unsubscribe_all()
