"""The link state machine of every hardware sink (backends.link_monitor), on its own: times
are given, so each rule is checked at its boundary. The sinks over real buses (CAN, MAVLink)
are test_backends_can*.py / test_backends_mavlink*.py."""
from __future__ import annotations

import logging
from collections import Counter

import pytest

from marine_sim.backends.link_monitor import BACKOFF_FIRST, BACKOFF_MAX, LinkMonitor

TIMEOUT = 0.5      # [s] link_timeout


@pytest.fixture
def mon():
    return LinkMonitor(TIMEOUT, Counter(), lambda: "test")


def up(mon, now):
    """Open at ``now``, a frame out, the far end heard at once: up."""
    mon.opened(now)
    mon.sent()
    assert mon.update(now, last_heard=now) == ""
    assert mon.state == "up"


def test_a_link_is_up_only_once_heard_and_a_frame_went_out(mon):
    assert mon.state == "closed" and not mon.open
    mon.opened(10.0)
    assert (mon.state, mon.open, mon.counters["opens"]) == ("waiting", True, 1)
    assert mon.update(10.1, last_heard=10.1) == ""     # heard, but nothing sent yet
    assert mon.state == "waiting"
    mon.sent()
    assert mon.update(10.2, last_heard=10.1) == "" and mon.state == "up"


def test_a_fresh_open_gets_link_timeout_for_the_far_end_then_it_is_lost(mon):
    mon.opened(10.0)
    mon.sent()
    assert mon.update(10.0 + TIMEOUT, last_heard=-1e9) == ""      # still its grace time
    assert mon.update(10.0 + TIMEOUT + 1e-6, last_heard=-1e9) == \
        "silent: nothing heard for link_timeout"


def test_silence_after_up_is_one_loss_one_warn_and_one_info_when_it_ends(mon, caplog):
    caplog.set_level(logging.INFO, logger="marine_sim.backends")
    up(mon, 1.0)
    why = mon.update(1.0 + TIMEOUT + 0.01, last_heard=1.0)
    assert why
    mon.lose(why, 1.6)
    assert (mon.state, mon.counters["link_losses"]) == ("lost", 1)
    assert mon.update(1.7, last_heard=1.0) == ""          # lost stays lost: no second loss
    # the outage goes on: reopen failures and a failed write are counted with it, no WARN
    mon.open_failed(1.8, "OSError: gone")
    mon.write_failed("write error: OSError: gone")
    mon.lose("write error", 1.9)
    assert mon.counters["link_losses"] == 1 and mon.last_error == "link down (write error)"
    mon.opened(2.5)
    assert mon.state == "reconnecting" and mon.in_outage
    mon.sent()
    assert mon.update(2.6, last_heard=2.6) == ""
    assert mon.state == "up" and not mon.in_outage
    warns = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    infos = [r.getMessage() for r in caplog.records if r.levelno == logging.INFO]
    assert warns == ["test sink: link lost (silent: nothing heard for link_timeout): "
                     "neutral, reopening"]
    assert infos == ["test sink: link up again after 1.000 s (1 more sends and 1 opens "
                     "failed meanwhile)"]


def test_a_link_that_never_came_up_is_not_counted_as_a_loss(mon, caplog):
    mon.opened(0.0)
    mon.lose("silent", 1.0)
    assert mon.counters["link_losses"] == 0
    assert "link not up (silent): neutral, retrying" in caplog.text


def test_the_backoff_doubles_to_its_limit_and_restarts_when_up(mon):
    waits = []
    for k in range(8):
        mon.open_failed(float(k), "OSError")
        waits.append(round(mon.reopen_at - k, 9))
    assert mon.state == "no link" and mon.counters["open_errors"] == 8
    assert waits[0] == BACKOFF_FIRST and waits[1] == 2 * BACKOFF_FIRST
    assert max(waits) == BACKOFF_MAX and waits[-1] == BACKOFF_MAX
    assert all(b >= a for a, b in zip(waits, waits[1:]))
    up(mon, 20.0)
    assert mon.backoff == BACKOFF_FIRST
    mon.reopen_at_once()          # a write error: the next open waits for nothing
    assert mon.backoff == 0.0
    mon.grow_backoff()
    assert mon.backoff == BACKOFF_FIRST


def test_an_incident_is_logged_once_until_the_link_is_up_again(mon, caplog):
    for _ in range(3):
        mon.incident("rx", "receive: ValueError")
    assert caplog.text.count("receive: ValueError") == 1 and mon.last_error == \
        "receive: ValueError"
    up(mon, 1.0)
    mon.incident("rx", "receive: ValueError again")
    assert "receive: ValueError again" in caplog.text


def test_closing_counts_a_generation_only_for_an_open_link(mon):
    assert not mon.closing()
    mon.opened(0.0)
    g = mon.generation
    assert mon.closing() and not mon.open and mon.generation == g + 1
    assert not mon.closing() and mon.generation == g + 1
