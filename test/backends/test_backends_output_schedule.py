"""When a hardware sink's output thread runs a cycle (backends.output_schedule), on its own:
the times are given, so each rule is checked exactly. The sinks' threads on real buses are
test_backends_can*.py / test_backends_mavlink*.py."""
from __future__ import annotations

import math

import pytest

from marine_sim.backends.output_schedule import (DEADLINE_MARGIN, FRESH_MIN_GAP,
                                                 REFRESH_AFTER_FRESH, OutputSchedule)

P = 0.02           # [s] one output period (50 Hz)


def test_refreshes_keep_an_absolute_schedule_whatever_a_cycle_takes():
    s = OutputSchedule(P, now=1.0)
    assert s.due(fresh=False) == 1.0
    starts = []
    for k in range(5):
        start = s.due(fresh=False) + 0.3 * P * (k % 2)    # some cycles start late
        starts.append(start)
        s.cycle_done(start, fresh=False, now=start + 0.004)
    assert s.next_refresh == pytest.approx(1.0 + 5 * P)   # no drift from the late starts


def test_a_schedule_a_whole_period_behind_is_rebased_not_caught_up():
    s = OutputSchedule(P, now=1.0)
    s.cycle_done(1.0 + 3.5 * P, fresh=False, now=1.0 + 3.6 * P)
    assert s.next_refresh == pytest.approx(1.0 + 4.5 * P)      # start + one period


def test_fresh_setpoints_go_at_once_but_at_most_every_half_period():
    s = OutputSchedule(P, now=0.0)
    s.cycle_done(0.0, fresh=False, now=0.0)
    assert s.due(fresh=True) == -math.inf                  # nothing fresh went yet: at once
    s.cycle_done(0.005, fresh=True, now=0.006)
    # the gap runs from the fresh cycle's start: a cycle that takes long does not stretch it
    assert s.due(fresh=True) == pytest.approx(0.005 + FRESH_MIN_GAP * P)
    assert s.due(fresh=False) == pytest.approx(0.006 + REFRESH_AFTER_FRESH * P)


def test_a_forced_cycle_before_the_refresh_leaves_the_schedule():
    s = OutputSchedule(P, now=1.0)
    s.cycle_done(1.0, fresh=False, now=1.0)
    s.cycle_done(1.0 + 0.3 * P, fresh=False, now=1.0 + 0.31 * P)    # a neutral() in between
    assert s.next_refresh == pytest.approx(1.0 + P)


def test_deadlines_wake_a_cycle_just_after_them_once():
    s = OutputSchedule(P, now=1.0)
    s.cycle_done(1.0, fresh=False, now=1.0)
    stale_at, silent_at = 1.0 + 0.25 * P, 1.0 + 0.75 * P
    assert s.due(False, (stale_at, silent_at, math.inf), last_cycle=1.0) == \
        pytest.approx(stale_at + DEADLINE_MARGIN)
    # a cycle ran after the first deadline: only the second one is still to wake for
    assert s.due(False, (stale_at, silent_at), last_cycle=stale_at + DEADLINE_MARGIN) == \
        pytest.approx(silent_at + DEADLINE_MARGIN)
    # past the refresh, a deadline does not delay it
    assert s.due(False, (1.0 + 2 * P,), last_cycle=1.0) == pytest.approx(1.0 + P)
