"""Rate-limited warnings go through rclpy's throttle filter, each subject on its own budget:
counted in the log lines a real rclpy logger writes (captured at the file descriptor)."""
import math
import time

import pytest

pytest.importorskip("rclpy")

from geometry_msgs.msg import WrenchStamped  # noqa: E402

PERIOD = 0.3   # s


@pytest.fixture
def context(ros_domain_id):
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()


def test_one_warning_per_period_for_each_subject(context, capfd):
    """Two subjects warned in turn: each is logged at once, then not again until PERIOD has
    passed since its last logged line, whatever the other does. Checked against the wall
    times read around each call (so a slow machine changes the count, never the verdict)."""
    from rclpy.logging import get_logger

    from marine_sim.ros.throttle import ThrottledWarnings

    warnings = ThrottledWarnings(get_logger("throttle_test"), PERIOD)
    calls = []                         # (subject, wall before, wall after, logged)
    first = None
    while first is None or calls[-1][1] < first + 2.5 * PERIOD:
        for subject in ("a", "b"):
            t0 = time.monotonic()
            logged = warnings.warn(subject, f"warning about {subject}")
            calls.append((subject, t0, time.monotonic(), logged))
        first = calls[0][2] if first is None else first
        time.sleep(0.01)
    err = capfd.readouterr().err
    for subject in ("a", "b"):
        mine = [c for c in calls if c[0] == subject]
        assert mine[0][3], "the first warning of a subject is logged"
        last = None
        for _s, t0, t1, logged in mine:
            if last is not None and logged:        # its clock read >= the last one's + PERIOD
                assert t1 - last[0] >= PERIOD
            elif last is not None:                 # its clock read < the last one's + PERIOD
                assert t0 - last[1] < PERIOD
            if logged:
                last = (t0, t1)
        n = sum(c[3] for c in mine)
        assert n >= 2                  # the loop ran 2.5 periods past the first one
        assert err.count(f"warning about {subject}") == n


def test_the_allocator_warns_once_per_kind_and_counts_every_rejection(context, capfd):
    """Non-finite and out-of-range wrenches interleaved, and a saturating one: every rejected
    message is counted, each kind of problem and the saturation logged once per 2 s."""
    from marine_sim.ros.allocator_node import (SATURATION_WARN_PERIOD, WARN_PERIOD,
                                               AllocatorNode)

    a = AllocatorNode(context=context)
    try:
        nan, far, big = WrenchStamped(), WrenchStamped(), WrenchStamped()
        nan.wrench.force.x = math.nan
        far.wrench.torque.z = 5e7          # beyond +-MAX_WRENCH
        big.wrench.force.x = 100.0         # URIS gives 2 x 20.6 N: saturated
        t0 = time.monotonic()
        for _ in range(10):
            a._on_wrench(nan)
            a._on_wrench(far)
            a._on_wrench(big)
        elapsed = time.monotonic() - t0
        err = capfd.readouterr().err
    finally:
        a.close()
    assert a.rejected == 20 and a.allocations == 10
    for text, period in (("rejected message (non-finite", WARN_PERIOD),
                         ("rejected message (component beyond", WARN_PERIOD),
                         ("/cmd_wrench: saturated: t1_port,t2_starboard", SATURATION_WARN_PERIOD)):
        assert 1 <= err.count(text) <= 1 + int(elapsed / period), (text, err)
    # the count in each line is of every rejection so far, logged or not
    assert "keeping the previous command [1 rejected so far]" in err
    assert "keeping the previous command [2 rejected so far]" in err
