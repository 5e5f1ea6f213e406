"""Fixtures of the ROS tests in this folder."""
import pytest

from support.mission_run import run_mission


@pytest.fixture(scope="session")
def mission(ros_domain_id, tmp_path_factory):
    """One default run of the main job, shared by the tests that read it (the mission test
    and the first of the lockstep test's two runs): (completed process, output folder)."""
    pytest.importorskip("rclpy")
    out = tmp_path_factory.mktemp("mission")
    return run_mission(out), out
