"""The main job end to end: `python -m marine_sim.ros.mission` flies URIS through the real
simulator node (lockstep), checks each phase's target, shows its progress, and leaves a
rosbag2 bag and a plot; a run that is cut short or misses a target fails loudly.

The wall-clock watch (marine_sim.ros.mission.Progress) has no fixed limit: checked with a
clock that runs at 0.1x real time (a machine far slower than any test machine), where the old
fixed 120 s limit cut the mission at 18 of 50 s and exited 0.
"""
import math

import numpy as np
import pytest

from marine_sim.ros import mission as M

from support.mission_run import run_mission


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_a_slow_run_is_never_cut_while_sim_time_advances():
    clock = FakeClock()
    watch = M.Progress(M.END, stall=60.0, max_wall=3600.0, period=5.0, clock=clock)
    lines = []
    for k in range(1, 2501):                  # 50 s of 20 ms periods at 0.08x real time
        clock.now = k * 0.25
        watch.update(k * 0.02)
        assert watch.expired() is None, k
        if (line := watch.line()) is not None:
            lines.append(line)
    assert clock.now == 625.0 and watch.t == pytest.approx(M.END)
    assert len(lines) == 125                  # one every 5 s wall
    assert "sim time  20.0 of 50 s, 0.08x real time, about 375 s wall to go" in lines[49]


def test_a_stalled_or_hopeless_run_is_cut_with_the_reason():
    clock = FakeClock()
    watch = M.Progress(M.END, stall=60.0, max_wall=3600.0, clock=clock)
    clock.now = 100.0
    assert watch.expired() is None            # a slow start-up is not a stall
    watch.update(10.0)
    clock.now = 159.0
    assert watch.expired() is None
    clock.now = 161.0                         # no new sim time for 61 s wall
    assert "sim time stopped at 10.00 s" in watch.expired()
    clock = FakeClock()
    watch = M.Progress(M.END, stall=1e9, max_wall=100.0, clock=clock)
    clock.now = 60.0
    watch.update(6.0)                         # 0.1x real time: 500 s for the whole mission
    assert "more than --max-wall 100 s" in watch.expired()


def _log(depth=2.0, u=0.5, yaw=math.pi / 2):
    """A controller log (t, N, E, D, roll, pitch, yaw, u, v, w, X..N) of constant values."""
    t = np.arange(0.0, M.END + 1e-9, 0.02)
    log = np.zeros((t.size, 16))
    log[:, 0], log[:, 3], log[:, 6], log[:, 7] = t, depth, yaw, u
    return log


def test_each_phase_target_is_checked_on_the_log():
    assert all(M.check_target(tg, _log())[0] for tg in M.TARGETS)
    ok, text = M.check_target(M.TARGETS[0], _log(depth=1.5))          # the dive
    assert not ok and "dive 2 m" in text and "1.50 m" in text and "NOT MET" in text
    ok, text = M.check_target(M.TARGETS[3], _log(yaw=math.radians(80.0)))
    assert not ok and "80.00 deg" in text
    # heading wraps: 89.9 deg and -270.1 deg are the same direction
    assert M.check_target(M.TARGETS[3], _log(yaw=math.radians(-270.1)))[0]


def test_the_thrust_plot_names_each_thruster():
    pytest.importorskip("matplotlib")
    t = np.linspace(0, 1, 5)
    fig = M.mission_figure("uris", t, t, t, np.zeros((5, 3)), list(t), [[1, 2, 3, 4]] * 5,
                           ["t1_port", "t2_starboard", "t3_fore", "t4_aft"])
    legend = fig.axes[3].get_legend()
    assert [x.get_text() for x in legend.get_texts()] == \
        ["t1_port", "t2_starboard", "t3_fore", "t4_aft"]


# ------------------------------------------------------------------------------ the job
def test_mission_flies_every_phase_and_leaves_a_bag_and_a_plot(mission):
    r, tmp_path = mission
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.count(": met") == len(M.TARGETS) and "NOT MET" not in r.stdout
    assert "depth reached" in r.stdout and "final pose" in r.stdout
    assert "heading 90." in r.stdout or "heading 89." in r.stdout
    assert (tmp_path / "mission.mcap").stat().st_size > 10000
    assert (tmp_path / "mission.png").stat().st_size > 10000
    rosbags = pytest.importorskip("rosbags.rosbag2")
    with rosbags.Reader(tmp_path) as bag:       # the output folder is a rosbag2 bag
        topics = {c.topic for c in bag.connections}
        assert {"/odom", "/cmd_wrench", "/robot_description"} <= topics
        assert bag.duration >= 50_000_000_000


def test_a_mission_cut_short_fails_loudly(ros_domain_id, tmp_path):
    """A controller answering every 3 s wall (a stuck machine) with --stall 1: the mission
    stops with exit 1 and says why, instead of a summary and exit 0."""
    pytest.importorskip("rclpy")
    r = run_mission(tmp_path, "--stall", "1", "--slowdown", "3")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "mission: FAILED, cut short: sim time stopped at" in r.stderr, r.stderr


def test_a_missed_phase_target_fails_naming_it(ros_domain_id, tmp_path):
    """A seabed at 1.5 m: the dive to 2 m cannot be flown; the mission stops after the dive
    phase (15 s sim) with exit 1 naming it."""
    pytest.importorskip("rclpy")
    r = run_mission(tmp_path, "--sim-param", "seabed_depth:=1.5")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "mission: FAILED: dive 2 m" in r.stderr and "NOT MET" in r.stderr, r.stderr
    assert "sim time 15.0 s" in r.stdout          # stopped at the end of the dive
