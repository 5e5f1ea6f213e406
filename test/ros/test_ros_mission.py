"""The main job end to end: `python -m marine_sim.ros.mission` flies URIS through the real
simulator node (lockstep) and leaves an MCAP file and a plot."""
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")


def test_mission_runs_and_leaves_mcap_and_plot(ros_domain_id, tmp_path):
    r = subprocess.run([sys.executable, "-m", "marine_sim.ros.mission", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "depth reached" in r.stdout and "final pose" in r.stdout
    assert "heading 90." in r.stdout or "heading 89." in r.stdout
    assert (tmp_path / "mission.mcap").stat().st_size > 10000
    assert (tmp_path / "mission.png").stat().st_size > 10000
