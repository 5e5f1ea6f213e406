"""Shared pytest fixtures (keep minimal).

ROS 2 tests: every run gets its own random ROS_DOMAIN_ID (set in os.environ before rclpy
starts, inherited by the simulator subprocesses) so parallel runs never hear each other, and
DDS discovery stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: loopback only,
no multicast out of any other interface).
"""
import importlib.util
import os
import random
import signal
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

# The ROS 2 tests need rclpy: from the PyPI Jazzy wheels (Python 3.11, installed by `make
# setup`) or a sourced ROS 2 install. Without it they are not collected, and the header says so.
HAVE_RCLPY = importlib.util.find_spec("rclpy") is not None
# before any rclpy context or simulator subprocess exists: tests never leave the machine
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
collect_ignore_glob = [] if HAVE_RCLPY else ["ros/test_ros_*.py"]
# every process this run starts inherits the run's mark (process_reaper.RUN_MARK)
from support.process_reaper import marked_processes  # noqa: E402


def pytest_sessionfinish(session, exitstatus):
    """No process outlives the run: stop the simulators still registered, then kill whatever
    else carries the mark, and fail the run naming them (a test that leaks is a defect)."""
    try:
        from support.ros_tools import reap_all
        reap_all()
    except ImportError:
        pass
    left = marked_processes()
    for pid, _cmd in left:
        try:
            os.kill(pid, signal.SIGTERM)
        except OSError:
            pass
    time.sleep(0.5 if left else 0.0)
    for pid, _cmd in marked_processes():
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    if left:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        text = "\n".join(f"  pid {pid}: {cmd[:160]}" for pid, cmd in left)
        if reporter is not None:
            reporter.write_line(f"marine_sim: {len(left)} process(es) outlived their test "
                                f"and were killed:\n{text}", red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter):
    """Say when the test node's executor raised (RosHarness keeps spinning past it)."""
    try:
        from support.ros_tools import SPIN_ERRORS
    except ImportError:
        return
    if SPIN_ERRORS:
        terminalreporter.write_line(f"marine_sim: the test node's executor raised "
                                    f"{len(SPIN_ERRORS)} times, first: {SPIN_ERRORS[0]}")


def pytest_report_header(config):
    if not HAVE_RCLPY:
        return ("marine_sim: rclpy not importable -> the ROS 2 node tests (test/ros/test_ros_*.py) "
                "are NOT run; use Python 3.11 (PyPI ROS 2 wheels) or source a ROS 2 Jazzy install")
    return None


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
    """An rclpy context with one test node spun in a background thread (see test/support/ros_tools.py)."""
    from support.ros_tools import RosHarness

    h = RosHarness()
    yield h
    h.close()
