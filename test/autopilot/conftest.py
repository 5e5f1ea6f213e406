"""Fixtures of the autopilot-link tests."""
from __future__ import annotations

import threading

import pytest

from marine_sim.autopilot.px4_hil import Px4HilLink


@pytest.fixture
def px4_serving():
    """``make(plant, channel_map, **link_kw)`` -> a :class:`Px4HilLink` on a free port of
    127.0.0.1, serving in a thread; every link made is stopped and closed when the test ends."""
    made = []

    def make(plant, channel_map, **kw):
        link = Px4HilLink(plant, channel_map, port=0, **kw)
        stop = threading.Event()
        th = threading.Thread(target=link.serve, kwargs=dict(should_stop=stop.is_set),
                              daemon=True)
        th.start()
        made.append((link, stop, th))
        return link
    yield make
    for link, stop, th in made:
        stop.set()
        th.join(3)
        link.close()
