"""The allocator node in front of the simulator: saturation is reported, and one command path.

* A wrench beyond what the thrusters give is allocated with its direction kept (the
  allocation's rule) and said so: /diagnostics of the allocator carry the saturated
  thrusters, the fraction met and a count, and a throttled warning quotes the shortfall in
  the wrench's own frame.
* With the allocator and the simulator both subscribed to /cmd_wrench, both would drive the
  thrusters (the simulator's built-in allocation and the allocator's /thrusters/cmd). The
  simulator refuses the ambiguous one: it says so once, ignores /cmd_wrench (counted) while
  the allocator runs, and takes it back when the allocator has gone.
"""
import os
import subprocess

import numpy as np
import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from support.ros_tools import SIMULATOR, SimProcess, terminate, wait_for  # noqa: E402


def values(arr, name):
    for st in arr.status:
        if st.name.lstrip("/").startswith(name):      # "/simulator: uris", "allocator: uris"
            return {kv.key: kv.value for kv in st.values}, st
    return None, None


def allocator():
    return subprocess.Popen([str(SIMULATOR.parent / "allocator")], env=dict(os.environ),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_the_allocator_reports_saturation(ros):
    proc = allocator()
    try:
        cmds = ros.subscribe(Float64MultiArray, "thrusters/cmd", best_effort=False)
        diag = ros.subscribe(DiagnosticArray, "/diagnostics", best_effort=False)
        pub = ros.publisher(WrenchStamped, "cmd_wrench")
        msg = WrenchStamped()
        msg.wrench.force.x = 100.0    # surge 100 N: 50 N a horizontal URIS thruster, 20.6 N max

        def saturated():
            pub.publish(msg)
            last = diag.last()
            v = values(last, "allocator")[0] if last is not None else None
            return v if v and v["allocation_saturated"] else None
        v = wait_for(saturated, 30, period=0.1, what="the allocator's saturation report")
        assert v["allocation_saturated"] == "t1_port,t2_starboard"
        assert 0.0 < float(v["allocation_scale"]) < 0.5          # 2 x 20.6 N of 100 N
        assert int(v["allocation_saturated_count"]) >= 1
        unachieved = [float(x) for x in v["allocation_unachieved"].split()]
        assert unachieved[0] > 50.0 and np.allclose(unachieved[1:], 0.0, atol=1e-6)
        wait_for(lambda: cmds.last() is not None, 10, what="the allocator's thruster commands")
        assert np.all(np.array(cmds.last().data[:2]) < 21.0)
    finally:
        ros.unsubscribe_all()
        assert terminate(proc) == 0
    out = proc.stdout.read()
    assert "/cmd_wrench: saturated: t1_port,t2_starboard at a limit" in out, out
    # 100 N wanted, 2 x 20.592 N given: 58.8 N short, in the wrench's frame (FLU)
    assert "not achieved [58.8, 0, 0, 0, 0, 0] (N, N m in FLU)" in out, out


def test_allocator_and_simulator_on_one_cmd_wrench_is_refused_until_it_goes(ros):
    sim = SimProcess("vehicle:=uris", "real_time_factor:=1.0", "diagnostics_rate:=10.0",
                     "command_timeout:=5.0")
    alloc = allocator()
    diag = ros.subscribe(DiagnosticArray, "/diagnostics", best_effort=False)
    pub = ros.publisher(WrenchStamped, "cmd_wrench")
    msg = WrenchStamped()
    msg.wrench.force.x = 6.0          # 3 N on each horizontal thruster, either path
    try:
        wait_for(lambda: "two command paths" in sim.output() or not sim.alive(), 30,
                 what="the simulator to see the allocator")
        assert "node /allocator subscribes /cmd_wrench and publishes /thrusters/cmd" \
            in sim.output()

        def simulator_values():
            for _, m in reversed(diag.items):
                v, _st = values(m, "simulator")
                if v is not None:
                    return v
            return None

        def applied():
            pub.publish(msg)
            v = simulator_values()
            return v is not None and v["thruster_commands"] == "3 3 0 0" and v
        v = wait_for(applied, 30, period=0.1, what="the allocator's thrusters/cmd applied")
        assert v["command_age_wrench"] == "never"            # the built-in path took none
        wait_for(lambda: "rejected message (ignored: node /allocator also takes cmd_wrench"
                 in sim.output(), 10, what="the ignored cmd_wrench warning")
        assert terminate(alloc) == 0
        wait_for(lambda: "has gone: taking /cmd_wrench again" in sim.output(), 30,
                 what="the simulator to take cmd_wrench back")

        def taken():
            pub.publish(msg)
            v = simulator_values()
            return v is not None and v["command_age_wrench"] != "never"
        wait_for(taken, 20, period=0.1, what="cmd_wrench through the built-in allocation")
    finally:
        ros.unsubscribe_all()
        if alloc.poll() is None:
            terminate(alloc)
        assert sim.stop() == 0, sim.output()
