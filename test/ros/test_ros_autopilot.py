"""The `simulator` node with `autopilot:=ardupilot`: a peer that speaks ArduPilot's SITL JSON
flies the node's vehicle in lockstep, and the ROS topics (/clock, odom) follow its frames."""
import socket
import time

import pytest

pytest.importorskip("rclpy")

from nav_msgs.msg import Odometry  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from peers.ardupilot_peer import ArduPilotPeer  # noqa: E402
from support.ros_tools import SimProcess, wait_for  # noqa: E402
from support.timing import slack  # noqa: E402


def free_port(kind=socket.SOCK_DGRAM) -> int:
    """A port on 127.0.0.1 that is free for ``kind`` (UDP by default, SOCK_STREAM: TCP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def t_of(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_node_follows_ardusub_frames(ros):
    port = free_port()
    p = SimProcess("vehicle:=bluerov2_heavy", "autopilot:=ardupilot", f"autopilot_port:={port}",
                   "rate:=400.0", "odometry.rate:=50.0", "seed:=2")
    odom = ros.subscribe(Odometry, "odom", best_effort=False)
    clock = ros.subscribe(Clock, "/clock", best_effort=False)
    peer = ArduPilotPeer(("127.0.0.1", port), frame_rate=1200, timeout=1.0)
    try:
        wait_for(lambda: "autopilot ardupilot on" in p.output() or not p.alive(), 60,
                 what="the node's autopilot link")
        assert p.alive(), p.output()
        wait_for(lambda: ros.node.count_publishers("odom") > 0, 10, what="odom publisher")
        state = None
        for _ in range(200):           # the node may still be starting its socket loop
            try:
                state = peer.step([1500] * 8)
                break
            except socket.timeout:
                peer.restart()
        assert state is not None, p.output()
        # from here a slow reply is the loaded machine, not a node still starting
        peer.sock.settimeout(slack(5.0))
        d0 = state["position"][2]
        dive = [1500] * 4 + [1700] * 4   # ArduSub: M5..M8 above neutral push the vehicle down
        for _ in range(1200 * 3):        # 3 s of autopilot frames
            state = peer.step(dive)
        t_peer = state["timestamp"]
        assert abs(t_peer - (peer.frame_count) / 1200) < 2e-3
        wait_for(lambda: odom.msgs() and t_of(odom.last()) >= t_peer - 0.03, 10,
                 what=f"odometry at the autopilot's time {t_peer} (last: "
                      f"{t_of(odom.last()) if odom.msgs() else None}, {len(odom)} msgs)")
        last = odom.last()
        assert abs(t_of(last) - t_peer) < 0.03               # ROS time follows the frames
        # /clock is another subscription with its own backlog (at 100 Hz): wait for it too
        def clock_t():             # one message's sec and nanosec, not two messages'
            c = clock.last().clock
            return c.sec + c.nanosec * 1e-9
        wait_for(lambda: clock.msgs() and clock_t() >= t_peer - 0.03, 10,
                 what=f"/clock at the autopilot's time {t_peer}")
        assert abs(clock_t() - t_peer) < 0.03
        assert state["position"][2] > d0 + 0.2                # the autopilot made it dive
        assert abs(-last.pose.pose.position.z - state["position"][2]) < 0.05   # same vehicle
        # the autopilot goes silent (1 s): the node says the physics paused, and when it is back
        wait_for(lambda: "ardupilot silent: physics paused" in p.output(), 10,
                 what="the paused message")
        peer.step([1500] * 8)
        wait_for(lambda: p.output().count("autopilot ardupilot: running") >= 2, 10,
                 what="the running-again message (the first was at the start)")
    finally:
        peer.close()
        ros.unsubscribe_all()
        assert p.stop() == 0, p.output()


def test_node_follows_px4_frames_and_sends_odometry(ros):
    """autopilot:=px4 with px4_odometry_rate 50: a PX4-side peer connects over TCP, steps the
    node's vehicle one 4 ms frame per answer, gets ODOMETRY every 5th frame, and odometry on
    ROS follows its time."""
    from peers.px4_peer import Px4Peer

    port = free_port(socket.SOCK_STREAM)
    p = SimProcess("vehicle:=bluerov2_heavy", "autopilot:=px4", f"autopilot_port:={port}",
                   "px4_odometry_rate:=50.0", "rate:=500.0", "odometry.rate:=50.0", "seed:=2")
    odom = ros.subscribe(Odometry, "odom", best_effort=False)
    peer = None
    try:
        wait_for(lambda: "autopilot px4 on" in p.output() or not p.alive(), 60,
                 what="the node's autopilot link")
        assert p.alive(), p.output()
        wait_for(lambda: ros.node.count_publishers("odom") > 0, 10, what="odom publisher")
        peer = Px4Peer(("127.0.0.1", port), boot_frames=0, timeout=10.0, driven=8)
        frames = 0

        def step(n):
            nonlocal frames
            for _ in range(n):
                s = peer.frame(outputs=[0, 0, 0, 0, 0.4, 0.4, 0.4, 0.4])
                frames += 1
            return s.time_usec * 1e-6

        t_peer = step(250)                                    # 1 s of PX4 frames
        odo = [m for m in peer.other if m.get_type() == "ODOMETRY"]
        assert len(odo) == 50 and all(m.frame_id == 1 and m.child_frame_id == 12 for m in odo)
        # time stands still between frames: keep stepping (as PX4 would) until ROS, whose
        # discovery may finish after the first frames, shows the autopilot's time
        end = time.monotonic() + slack(10.0)
        while not (odom.msgs() and t_of(odom.last()) >= t_peer - 0.05):
            assert time.monotonic() < end, f"no odometry at the autopilot's time {t_peer}"
            t_peer = step(5)
            time.sleep(0.01)
        last = odom.last()
        assert abs(t_of(last) - t_peer) < 0.05 and frames * 0.004 == pytest.approx(t_peer)
        odo = [m for m in peer.other if m.get_type() == "ODOMETRY"]
        assert len(odo) == frames // 5
        assert abs(-last.pose.pose.position.z - odo[-1].z) < 0.05      # the same vehicle
    finally:
        if peer is not None:
            peer.close()
        ros.unsubscribe_all()
        assert p.stop() == 0, p.output()


def test_autopilot_counters_and_a_refused_map_reach_diagnostics():
    from marine_sim.autopilot.px4_hil import Px4LinkStatus
    from marine_sim.ros.publishing import autopilot_diagnostics

    st = Px4LinkStatus(out_of_range=56, fill_values=3)
    values = {}
    assert autopilot_diagnostics(st, values, 0, "running") == (0, "running")
    assert values["autopilot_out_of_range"] == 56 and values["autopilot_fill_values"] == 3
    st.mismatch = "channel map m.yaml (airframe x, PX4 >=1.14) does not fit this PX4"
    level, msg = autopilot_diagnostics(st, values, 0, "running")
    assert level == 2 and "REFUSED" in msg and "m.yaml" in msg
