"""Rate-limited warnings through rclpy's own throttle filter (``throttle_duration_sec``).

A warning with one subject is ``logger.warning(text, throttle_duration_sec=PERIOD,
throttle_time_source_type=steady_clock())`` at its own line: rclpy throttles per call site
(file, line) of one logger object. One call site that warns about several subjects (each
topic and kind of problem) would share one budget, so :class:`ThrottledWarnings` keeps a
logger object of the node's logger name per subject (the same output and /rosout as the
node's logger). The time source is the steady clock: a period is wall seconds whatever the
sim time does.
"""
from __future__ import annotations

import functools


@functools.cache
def steady_clock():
    """The steady rclpy Clock every throttled warning is timed by (one object: rclpy refuses
    a filter parameter that changes between calls of one call site)."""
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


class ThrottledWarnings:
    """``warn(key, text)``: a warning under ``logger``'s name, at most once per ``period``
    [s, steady clock] for each ``key`` (a hashable: the topic and the kind of problem)."""

    def __init__(self, logger, period: float):
        self.name, self.period = logger.name, float(period)
        self._by_key: dict = {}

    def warn(self, key, text: str) -> bool:
        """True if the warning was logged, False while ``key`` is throttled."""
        log = self._by_key.get(key)
        if log is None:
            from rclpy.logging import get_logger

            log = self._by_key[key] = get_logger(self.name)
        return log.warning(text, throttle_duration_sec=self.period,
                           throttle_time_source_type=steady_clock())
