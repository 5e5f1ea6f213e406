"""The simulator node's autopilot in the loop: the PX4 or ArduPilot link that drives its
runner (``autopilot:=px4|ardupilot``), served until shutdown, its state changes in the log.

:func:`make_autopilot_link` validates the link's parameters once and raises
:class:`~marine_sim.ros.params.ParameterError` (exit 2) with the parameter named.
"""
from __future__ import annotations

import time


def make_autopilot_link(runner, cfg, vehicle):
    """The PX4 or ArduPilot link that drives the runner's simulator (None without one):
    :func:`marine_sim.autopilot.links.make_link` with the node's parameters."""
    if cfg.autopilot == "none":
        return None
    from marine_sim.autopilot.links import LinkOptions, make_link
    from marine_sim.errors import MarineSimError
    from marine_sim.ros.params import ParameterError

    try:
        link, _cmap = make_link(cfg.autopilot, runner, LinkOptions(
            port=cfg.autopilot_port or None, channel_map=cfg.autopilot_map or None,
            seed=None if cfg.seed < 0 else cfg.seed, odometry_rate=cfg.px4_odometry_rate,
            px4_pressure=cfg.px4_pressure))
    except (MarineSimError, ValueError) as e:
        raise ParameterError([f"`autopilot` = {cfg.autopilot}: {e}"]) from None
    return link


def serve_autopilot(node, runner, link, cfg, ok) -> None:
    """Let the autopilot drive: each of its frames steps the physics; the runner follows."""
    plant = link.plant
    node.get_logger().info(
        f"autopilot {cfg.autopilot} on {link.address[0]}:{link.address[1]}: it drives the "
        "thrusters (the command topics are ignored); time follows its frames")
    watch = _StateWatch(node.get_logger(), link, cfg.autopilot)
    link.serve(duration=cfg.duration or None, should_stop=_stop_check(runner, watch, ok),
               on_frame=lambda _link: runner.after_external_step(plant.taken))


STOP_CHECK_PERIOD = 0.01   # [s wall] between checks of rclpy's context and the link's state


def _stop_check(runner, watch, ok):
    """The link's ``should_stop``, called after every frame (thousands a second): the
    runner's stop flag (set by SIGINT/SIGTERM and on errors) at every call; the state watch
    and rclpy's ``ok()`` (a lock and a call into rcl: 2 % of the node's time when checked per
    frame) at most every STOP_CHECK_PERIOD."""
    next_check = 0.0

    def should_stop() -> bool:
        nonlocal next_check
        if runner.stopped:
            return True
        now = time.monotonic()
        if now < next_check:
            return False
        next_check = now + STOP_CHECK_PERIOD
        return watch() or not ok()
    return should_stop


class _StateWatch:
    """Says in the log when the autopilot link changes state (a silent autopilot pauses the
    physics: no ticks, so no topics and no /diagnostics until it is back); repeated every
    REPEAT s while paused. Called from the link's loop (at least every 0.1 s); returns False."""

    REPEAT = 5.0

    def __init__(self, log, link, name):
        self.log, self.link, self.name = log, link, name
        self.state, self.said = link.status.state, time.monotonic()
        self.mismatch = ""

    def __call__(self) -> bool:
        mismatch = getattr(self.link.status, "mismatch", "")
        if mismatch and mismatch != self.mismatch:
            self.log.error(f"autopilot {self.name}: REFUSED, {mismatch}")
        self.mismatch = mismatch
        state, now = self.link.status.state, time.monotonic()
        if state != self.state or (state == "paused" and now - self.said > self.REPEAT):
            t = self.link.plant.t
            if state == "paused":
                self.log.warning(f"autopilot {self.name} silent: physics paused at sim time "
                                 f"{t:.3f} s (no topics until it answers again)")
            else:
                self.log.info(f"autopilot {self.name}: {state} at sim time {t:.3f} s")
            self.state, self.said = state, now
        return False
