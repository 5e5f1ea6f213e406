"""Wanted-wrench input checks: check_wrench, ``marine-sim allocate``
(exit 2, clear message) and the ``allocator`` node (throttled warning naming the topic, counted,
the previous command kept)."""
import importlib.util
import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

from marine_sim.actuators.allocation import MAX_WRENCH, allocate, check_wrench
from marine_sim.vehicle.file import load_vehicle
from support.timing import slack


def test_check_wrench_accepts_the_bound_and_refuses_beyond():
    assert check_wrench([0, 0, 0, 0, 0, 0]) is None
    assert check_wrench([MAX_WRENCH, -MAX_WRENCH, 0, 0, 0, 0]) is None
    beyond = np.nextafter(MAX_WRENCH, math.inf)
    assert "beyond" in check_wrench([0, 0, 0, 0, 0, beyond])
    assert "beyond" in check_wrench([1e308, 0, 0, 0, 0, 0])
    for bad in (math.nan, math.inf, -math.inf):
        assert "non-finite" in check_wrench([0, 0, bad, 0, 0, 0])
    assert "6 numbers" in check_wrench([1, 2, 3])
    assert "6 numbers" in check_wrench(["a"] * 6)


def test_allocate_refuses_a_huge_wrench_without_numpy_warnings():
    act = load_vehicle("bluerov2_heavy").actuators
    with warnings.catch_warnings():
        warnings.simplefilter("error")       # no overflow RuntimeWarning on the way
        with pytest.raises(ValueError, match="beyond"):
            allocate(act, [1e308, 0, 0, 0, 0, 0])


def test_allocate_cli_exits_2_with_a_clear_message():
    exe = os.path.join(os.path.dirname(sys.executable), "marine-sim")
    p = subprocess.run([exe, "allocate", "remus100", "--wrench", "1e308,0,0,0,0,0"],
                       capture_output=True, text=True, timeout=slack(60.0))
    assert p.returncode == 2, p.stdout + p.stderr
    assert "--wrench" in p.stderr and "beyond" in p.stderr and "1e+06" in p.stderr
    assert "RuntimeWarning" not in p.stderr and p.stdout == ""


@pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="needs rclpy")
def test_allocator_node_rejects_and_keeps_previous_command(ros):
    from geometry_msgs.msg import WrenchStamped
    from std_msgs.msg import Float64MultiArray
    from support.ros_tools import SIMULATOR, terminate, wait_for

    proc = subprocess.Popen([str(SIMULATOR.parent / "allocator")],
                            env=dict(os.environ, PYTHONUNBUFFERED="1",
                                     RCUTILS_LOGGING_BUFFERED_STREAM="0"),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    import threading
    reader = threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")),
                              daemon=True)
    reader.start()
    try:
        cmds = ros.subscribe(Float64MultiArray, "thrusters/cmd", best_effort=False)
        pub = ros.publisher(WrenchStamped, "cmd_wrench")
        good = WrenchStamped()
        good.wrench.force.x = 6.0      # URIS: 3 N on each horizontal thruster (FLU surge)
        wait_for(lambda: pub.publish(good) or len(cmds) > 0, 30, period=0.1,
                 what="thrusters/cmd from the allocator")
        previous = list(cmds.last().data)
        assert np.allclose(previous, [3.0, 3.0, 0.0, 0.0], atol=1e-6)
        n_before = len(cmds)
        bad = WrenchStamped()
        bad.wrench.force.x = 1e308
        for _ in range(3):
            pub.publish(bad)
        wait_for(lambda: any("rejected so far" in ln for ln in lines), 15, period=0.05,
                 what="the allocator's rejection warning")
        text = "".join(lines)
        assert "cmd_wrench: rejected message" in text and "beyond" in text
        assert proc.poll() is None
        # nothing published for the rejected messages: every command is the previous one
        assert len(cmds) >= n_before
        assert all(list(m.data) == previous for m in cmds.msgs())
    finally:
        ros.unsubscribe_all()
        assert terminate(proc) == 0            # SIGTERM: a clean exit
