"""Shared pytest fixtures (keep minimal).

ROS 2 tests: every run gets its own random ROS_DOMAIN_ID (set in os.environ before rclpy
starts, inherited by the simulator subprocesses) so parallel runs never hear each other.
"""
import os
import random

import pytest


@pytest.fixture(scope="session")
def ros_domain_id():
    """A random DDS domain for this test session (1..100), exported in os.environ."""
    dom = os.environ.get("MARINE_SIM_TEST_DOMAIN") or str(
        random.Random(os.getpid() ^ int.from_bytes(os.urandom(4), "little")).randint(1, 100))
    os.environ["ROS_DOMAIN_ID"] = dom
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    return int(dom)


@pytest.fixture(scope="session")
def ros(ros_domain_id):
    """An rclpy context with one test node spun in a background thread (see test/test_ros_tools.py)."""
    from test_ros_tools import RosHarness

    h = RosHarness()
    yield h
    h.close()
