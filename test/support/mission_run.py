"""Running the main job (``python -m marine_sim.ros.mission``) from a test."""
import subprocess
import sys

from support.timing import time_factor_now

# a mission takes about 10 s wall on a quiet 2-core machine: its guard stretches with the load
QUIET_MISSION_S = 120.0


def run_mission(out, *args):
    """``python -m marine_sim.ros.mission --out OUT ARGS``: the completed process."""
    return subprocess.run([sys.executable, "-m", "marine_sim.ros.mission", "--out", str(out),
                           *args], capture_output=True, text=True,
                          timeout=QUIET_MISSION_S * time_factor_now())
