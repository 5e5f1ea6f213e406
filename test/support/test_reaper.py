"""The run's reaper finds what a test left running: every process started during the run
carries its mark (process_reaper.RUN_MARK, inherited through the environment)."""
from __future__ import annotations

import subprocess
import sys
import time

from support.process_reaper import marked_processes


def test_a_left_process_is_found_by_its_mark():
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        end = time.monotonic() + 5
        while proc.pid not in [pid for pid, _c in marked_processes()]:
            assert time.monotonic() < end, marked_processes()
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait(5)
    assert proc.pid not in [pid for pid, _c in marked_processes()]
