"""Hardening of the simulator node: signals at any moment of start-up, pwm below/above the
ESC range refused (0 = no pulse accepted), saturation and every command source's age in
/diagnostics, the one-/clock rule for several simulators on a domain."""
import signal
import subprocess
import time

import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from support.ros_tools import SIMULATOR, SimProcess, publish_until, wait_for  # noqa: E402
from support.timing import slack  # noqa: E402


def diag_values(msg):
    return {kv.key: kv.value for kv in msg.status[0].values}


def wait_until_catching_sigterm(pid: int, timeout: float = 30.0) -> None:
    """Until the process catches SIGTERM (Linux /proc SigCgt), i.e. the simulator's main() has
    installed its handlers. Before that the interpreter itself is still starting, and a signal
    ends it the way CPython does (under load that window exceeded 50 ms)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with open(f"/proc/{pid}/status") as f:
            caught = next(int(line.split()[1], 16) for line in f if line.startswith("SigCgt:"))
        if caught & (1 << (signal.SIGTERM - 1)):
            return
        time.sleep(0.001)
    raise AssertionError(f"process {pid} never installed a SIGTERM handler")


@pytest.mark.parametrize("signum, delay", [(signal.SIGINT, 0.05), (signal.SIGINT, 0.6),
                                           (signal.SIGTERM, 0.05), (signal.SIGTERM, 1.5)])
def test_signal_during_start_up_exits_cleanly(ros_domain_id, signum, delay):
    proc = subprocess.Popen([str(SIMULATOR), "--ros-args", "-p", "vehicle:=bluerov2_heavy"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wait_until_catching_sigterm(proc.pid)
    time.sleep(delay)            # the moment of the signal (after main() began) is the variable
    proc.send_signal(signum)
    out, _ = proc.communicate(timeout=slack(60.0))
    assert proc.returncode == 0, out
    assert "Traceback" not in out and "KeyboardInterrupt" not in out, out


def test_pwm_past_the_esc_range_is_clamped_garbage_refused_and_saturation_reported(ros):
    p = SimProcess("vehicle:=bluerov2_heavy", "command_mode:=pwm", "diagnostics_rate:=10.0",
                   "command_timeout:=5.0", "real_time_factor:=1.0")
    diag = ros.subscribe(DiagnosticArray, "/diagnostics", best_effort=False)
    pub = ros.publisher(Float64MultiArray, "thrusters/cmd")
    wpub = ros.publisher(WrenchStamped, "cmd_wrench")
    try:
        wait_for(lambda: len(diag) >= 1 or not p.alive(), 60, what="diagnostics")
        wait_for(lambda: pub.get_subscription_count() > 0, 10, what="command subscription")
        # neutral until the node shows it took one: the counts below are exact
        publish_until(lambda: pub.publish(Float64MultiArray(data=[1500.0] * 8)),
                      lambda: diag_values(diag.last())["command_age_thrusters"] != "never",
                      what="the node to take a neutral command")
        # 1 and 2800 us: no command at all (farther outside than the range is wide), refused
        for bad in (1.0, 2800.0):
            pub.publish(Float64MultiArray(data=[bad] + [1500.0] * 7))
        wait_for(lambda: p.output().count("rejected message") >= 1, 10, what="a warning")
        wait_for(lambda: int(diag_values(diag.last())["rejected_messages"]) >= 2, 10,
                 what="2 rejections counted")
        assert "t1 = 1 us outside [300, 2700] us (or 0 us: no pulse)" in p.output()
        assert diag_values(diag.last())["thruster_commands"].split()[0] == "1500"
        # a little past the ESC range: clamped to it and counted, not refused
        for over in (1099.0, 1000.0, 1901.0, 2000.0):
            pub.publish(Float64MultiArray(data=[over] + [1500.0] * 7))
        wait_for(lambda: int(diag_values(diag.last())["clamped_commands_t1"]) == 4, 10,
                 what="4 clamped commands counted for t1")
        d = diag_values(diag.last())
        assert d["thruster_commands"].split()[0] == "1900" and d["saturated"] == "t1"
        assert int(d["rejected_messages"]) == 2 and d["clamped_commands_t2"] == "0"
        full = [1900.0, 1100.0] + [1500.0] * 4 + [0.0, 1900.0]
        pub.publish(Float64MultiArray(data=full))      # 0 = no pulse: accepted
        wait_for(lambda: diag_values(diag.last())["saturated"] == "t1,t2,t8", 10,
                 what="t1, t2, t8 at their limits")
        m = WrenchStamped()
        m.header.frame_id = "base_link"
        m.wrench.force.x = 1.0
        wait_for(lambda: wpub.get_subscription_count() > 0, 10, what="cmd_wrench subscription")
        publish_until(lambda: wpub.publish(m),
                      lambda: diag_values(diag.last())["command_age_wrench"] != "never",
                      what="the wrench command's age")
    finally:
        ros.unsubscribe_all()
        assert p.stop() == 0, p.output()


def test_two_vehicles_one_clock(ros):
    a = SimProcess("vehicle:=bluerov2_heavy", "real_time_factor:=1.0", ns="/rov")
    b = SimProcess("vehicle:=otter", "real_time_factor:=1.0", "publish_clock:=false",
                   ns="/boat")
    clock = ros.subscribe(Clock, "/clock", best_effort=False)
    try:
        wait_for(lambda: len(clock) >= 200 or not (a.alive() and b.alive()), 60,
                 what="2 s of /clock")
        times = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clock.msgs()]
        assert all(t1 > t0 for t0, t1 in zip(times, times[1:]))      # no backward jump
        c = SimProcess("vehicle:=uris", "real_time_factor:=1.0", ns="/third")
        try:           # a second /clock publisher is named with the rule to fix it
            wait_for(lambda: "another node publishes /clock" in c.output() + a.output(), 30,
                     what="the two-clocks warning")
        finally:
            assert c.stop() == 0, c.output()
    finally:
        ros.unsubscribe_all()
        assert a.stop() == 0, a.output()
        assert b.stop() == 0, b.output()


def test_two_simulators_without_frame_prefixes_are_told_and_named_apart(ros):
    """Two simulators in two namespaces with ``frame_prefix:=''`` both publish ``odom ->
    base_link`` on /tf (1,152 transforms from two sources, unwarned): each says so once,
    naming the other; their /diagnostics statuses carry their namespaces (they read the same)."""
    a = SimProcess("vehicle:=bluerov2_heavy", "real_time_factor:=1.0", "frame_prefix:=''",
                   ns="/rov")
    b = SimProcess("vehicle:=bluerov2_heavy", "real_time_factor:=1.0", "frame_prefix:=''",
                   "publish_clock:=false", ns="/boat")
    diag = ros.subscribe(DiagnosticArray, "/diagnostics", best_effort=False)
    try:
        for me, other in ((a, "/boat/simulator"), (b, "/rov/simulator")):
            wait_for(lambda me=me, other=other: f"another simulator ({other}) publishes /tf"
                     in me.output() or not me.alive(), 60, what="the TF warning")
            assert me.alive(), me.output()
        wait_for(lambda: {s.name for m in diag.msgs() for s in m.status} >= {
            "/rov/simulator: bluerov2_heavy", "/boat/simulator: bluerov2_heavy"}, 30,
            what="both diagnostics")
        time.sleep(1.5)                                           # a graph check more
        assert a.output().count("publishes /tf") == 1 == b.output().count("publishes /tf")
    finally:
        ros.unsubscribe_all()
        assert a.stop() == 0, a.output()
        assert b.stop() == 0, b.output()
