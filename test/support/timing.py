"""How much slower than a quiet 2-core machine this one runs: waits and timing allowances in the
tests stretch by it, so a loaded machine makes the suite slow, not failing. On a quiet machine
the factor is 1 and every bound is the strict one."""
from __future__ import annotations

import os
import time


def _measured_factor() -> float:
    """How much slower than a quiet 2-core machine this one runs now, >= 1: the larger of the
    load per core (a process gets 1/load of a core once load > cores) and a short CPU probe
    timed against its quiet figure. MARINE_SIM_TEST_TIME_FACTOR overrides it."""
    if os.environ.get("MARINE_SIM_TEST_TIME_FACTOR"):
        return max(1.0, float(os.environ["MARINE_SIM_TEST_TIME_FACTOR"]))
    try:
        load = os.getloadavg()[0] / (os.cpu_count() or 1)
    except OSError:
        load = 1.0
    t0 = time.perf_counter()
    x = 0
    for k in range(200_000):
        x += k * k
    probe = (time.perf_counter() - t0) / PROBE_QUIET_S
    return min(MAX_TIME_FACTOR, max(1.0, load, probe))


PROBE_QUIET_S = 0.015        # the probe above on a quiet 2-core machine (Python 3.11)
MAX_TIME_FACTOR = 8.0
TIME_FACTOR = _measured_factor()     # measured once per run


def _load_factor() -> float:
    """The load per core now (1-minute average), >= 1: free to read before every wait."""
    try:
        return max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))
    except OSError:
        return 1.0


def time_factor_now() -> float:
    """The run's measured factor, or the load when asked, whichever is larger (a machine that
    got busy after the run started)."""
    return min(MAX_TIME_FACTOR, max(TIME_FACTOR, _load_factor()))


def wait_until(cond, timeout: float, step: float = 0.01) -> bool:
    """Poll ``cond()`` every ``step`` s until it is true (True) or ``timeout`` wall seconds
    have passed (its last value). The timeout is taken as given: stretch it with
    :func:`slack` where a slow machine would otherwise fail the test."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(step)
    return bool(cond())


def slack(base: float) -> float:
    """A scheduling allowance [s] of ``base`` on a quiet machine, stretched by the load now."""
    return base * time_factor_now()
