"""The ``record`` parameter: what a crash can lose, and what a bad path gets.

* A node killed with SIGKILL (no chance to finish the file) leaves an MCAP without its summary
  and footer; it must still open and hold everything up to at most 1 s (wall clock) before the
  kill (the recorder hands a finished chunk to the OS every 0.5 s).
* A ``record`` path that cannot be written (a directory, a parent that is a file or missing) is
  refused like every other parameter: one message naming `record`, exit code 2, nothing created.

Expected values come from the protocol (the /clock period is 1/clock_rate; the MCAP magic) and
from the stated loss bound, not from the recorder's code.
"""
import io
import os
import signal
import struct
import subprocess

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mcap_ros2")

from rosgraph_msgs.msg import Clock  # noqa: E402

from marine_sim.ros import params as P  # noqa: E402
from marine_sim.ros.recorder import McapRecorder, check_record_path, read_messages  # noqa: E402

from support.ros_tools import SIMULATOR, TIME_FACTOR, SimProcess, wait_for  # noqa: E402
from support.timing import slack  # noqa: E402

LOSS_BOUND_S = 1.0       # the stated bound: at most this much (wall clock) is lost in a crash
CLOCK_RATE = 100.0       # /clock default rate [Hz, sim time]
MCAP_MAGIC = b"\x89MCAP0\r\n"


def sim_seconds(clock_msg):
    return clock_msg.clock.sec + clock_msg.clock.nanosec * 1e-9


# ------------------------------------------------------------------ path checks (no DDS needed)
def test_empty_record_path_means_off():
    assert check_record_path("") is None


def test_new_file_in_existing_directory_is_accepted_and_not_created(tmp_path):
    target = tmp_path / "run.mcap"
    assert check_record_path(str(target)) is None
    assert not target.exists()   # checking writes nothing


def test_existing_file_is_accepted(tmp_path):
    target = tmp_path / "old.mcap"
    target.write_bytes(b"previous run")
    assert check_record_path(str(target)) is None


@pytest.mark.parametrize("make, needle", [
    (lambda d: d, "is a directory"),
    (lambda d: str(d) + os.sep, "is a directory"),
    (lambda d: d / "missing" / "deeper" / "run.mcap", "does not exist"),
])
def test_unwritable_paths_named_with_a_reason(tmp_path, make, needle):
    path = str(make(tmp_path))
    msg = check_record_path(path)
    assert msg is not None and "`record`" in msg and needle in msg, msg
    assert not (tmp_path / "missing").exists()   # no directory is ever created


def test_parent_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "plain").write_text("x")
    msg = check_record_path(str(tmp_path / "plain" / "run.mcap"))
    assert msg is not None and "`record`" in msg and "not a directory" in msg, msg


def test_validate_reports_the_record_path(tmp_path):
    with pytest.raises(P.ParameterError) as e:
        P.validate({"record": str(tmp_path)})
    assert len(e.value.problems) == 1 and "`record`" in e.value.problems[0]
    assert P.validate({"record": str(tmp_path / "ok.mcap")}).record == str(tmp_path / "ok.mcap")


def test_record_description_says_no_directory_is_created():
    spec = next(s for s in P.core_specs() if s.name == "record")
    assert "must exist" in spec.description and "not created" in spec.description


# ------------------------------------------------------------------ recorder without a node
def clock_msg(t_ns):
    m = Clock()
    m.clock.sec, m.clock.nanosec = divmod(t_ns, 10 ** 9)
    return m


def test_open_recording_is_readable_after_the_flush_period(tmp_path):
    """Without close (as in a crash), the messages reach the file within the flush period."""
    path = tmp_path / "open.mcap"
    rec = McapRecorder(path)
    try:
        for k in range(50):
            rec.write("/clock", clock_msg(k * 10 ** 7), k * 10 ** 7)
        got = wait_for(lambda: len(list(read_messages(path))) == 50 and list(read_messages(path)),
                       timeout=10 * LOSS_BOUND_S, what="the 50 messages on disk")
        assert [t for *_, t in got] == [k * 10 ** 7 for k in range(50)]
        assert not path.read_bytes().endswith(MCAP_MAGIC)   # no footer yet: a crashed file
    finally:
        rec.close()
    assert path.read_bytes().endswith(MCAP_MAGIC)


def test_truncated_recording_reads_as_a_prefix(tmp_path):
    """A file cut at any byte (a kill during a write) yields a prefix of the messages."""
    path = tmp_path / "whole.mcap"
    rec = McapRecorder(path)
    times = []
    for k in range(200):
        rec.write("/clock", clock_msg(k * 10 ** 7), k * 10 ** 7)
        times.append(k * 10 ** 7)
        if k % 20 == 19:
            rec.flush()
    rec.close()
    data = path.read_bytes()
    cut_file = tmp_path / "cut.mcap"
    lengths = set()
    for cut in range(0, len(data), max(1, len(data) // 97)):
        cut_file.write_bytes(data[:cut])
        got = [t for *_, t in read_messages(cut_file)]
        assert got == times[:len(got)], cut
        lengths.add(len(got))
    assert len(lengths) > 5   # the cuts did land after different chunks


# ------------------------------------------------------------------ the node
def test_killed_node_recording_holds_all_but_the_last_second(ros, tmp_path):
    rec = tmp_path / "crash.mcap"
    clock = ros.subscribe(Clock, "/clock", best_effort=False)
    # sensors at 10 Hz: ~10 s of data fit in one chunk, so only the periodic flush bounds
    # the loss (not the chunk size)
    p = SimProcess("vehicle:=uris", "real_time_factor:=1.0", f"record:={rec}", "imu.rate:=10.0",
                   "odometry.rate:=10.0", "magnetometer.rate:=10.0")
    try:
        wait_for(lambda: not p.alive() or (clock.last() is not None
                                          and sim_seconds(clock.last()) >= 3.0),
                 60, what="3 s of sim time")
        assert p.alive(), p.output()
        t_seen = sim_seconds(clock.last())   # the node's sim time is at least this at the kill
        p.proc.send_signal(signal.SIGKILL)
        p.proc.wait(10 * TIME_FACTOR)
    finally:
        ros.unsubscribe_all()
        p.stop()
    assert p.proc.returncode == -signal.SIGKILL
    assert not rec.read_bytes().endswith(MCAP_MAGIC)   # really unfinished: no footer

    # the mcap library's linear reader reads the unfinished file up to its truncated tail (in
    # file order: sorting by log time would read to the end first, and fail there)
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    linear = []
    try:
        for _schema, channel, message in NonSeekingReader(io.BytesIO(rec.read_bytes())) \
                .iter_messages(log_time_order=False):
            linear.append((channel.topic, message.log_time))
    except (McapError, struct.error):
        pass   # the truncated tail: a record cut short by the kill
    assert linear, "nothing readable in the killed node's recording"

    msgs = list(read_messages(rec))
    assert [(topic, t) for topic, _s, _m, t in msgs] == linear
    topics = {topic for topic, *_ in msgs}
    assert {"/odom", "/imu/data", "/clock", "/thrusters/state"} <= topics, topics
    clocks = [sim_seconds(m) for topic, _s, m, _t in msgs if topic == "/clock"]
    # no gap from the start to the end: every /clock tick, 1/clock_rate apart
    assert clocks[0] <= 1.0 / CLOCK_RATE + 1e-9
    steps = [b - a for a, b in zip(clocks, clocks[1:])]
    assert max(steps) == pytest.approx(1.0 / CLOCK_RATE, abs=1e-6)
    assert clocks[-1] >= t_seen - LOSS_BOUND_S, (clocks[-1], t_seen)


def under_a_file(d):
    (d / "plain").write_text("x")
    return d / "plain" / "run.mcap"


@pytest.mark.parametrize("make, needle", [
    (lambda d: d, "is a directory"),
    (under_a_file, "not a directory"),
    (lambda d: d / "missing" / "run.mcap", "does not exist"),
])
def test_node_refuses_a_bad_record_path(ros_domain_id, tmp_path, make, needle):
    path = make(tmp_path)
    before = sorted(os.listdir(tmp_path))
    r = subprocess.run([str(SIMULATOR), "--ros-args", "-p", f"record:={path}"],
                       capture_output=True, text=True, timeout=slack(60.0))
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    assert r.stderr.count("`record`") == 1 and needle in r.stderr, r.stderr
    assert "refusing to start" in r.stderr
    assert sorted(os.listdir(tmp_path)) == before   # nothing created
