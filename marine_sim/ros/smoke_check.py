"""Smoke check: exit 0 once ``odom`` delivered N messages, 1 after a timeout.

    python -m marine_sim.ros.smoke_check [--count 10] [--timeout 20] [--topic odom]

Used by ``.ci/run`` next to a running ``simulator`` (same ROS_DOMAIN_ID).
"""
from __future__ import annotations

import argparse
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=10, help="messages to wait for")
    ap.add_argument("--timeout", type=float, default=20.0, help="give up after [s, wall]")
    ap.add_argument("--topic", default="odom", help="nav_msgs/Odometry topic (relative)")
    a = ap.parse_args(argv)
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    rclpy.init(args=None)
    node = rclpy.create_node("marine_sim_smoke_check")
    got = []
    node.create_subscription(Odometry, a.topic, got.append,
                             QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT))
    end = time.monotonic() + a.timeout
    try:
        while len(got) < a.count and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if len(got) >= a.count:
        m = got[-1]
        p = m.pose.pose.position
        print(f"smoke_check: {len(got)} messages on {a.topic} (frame {m.header.frame_id}, "
              f"t = {m.header.stamp.sec + m.header.stamp.nanosec * 1e-9:.3f} s, "
              f"position {p.x:.3f} {p.y:.3f} {p.z:.3f})")
        return 0
    print(f"smoke_check: only {len(got)} of {a.count} messages on {a.topic} within "
          f"{a.timeout:g} s", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
