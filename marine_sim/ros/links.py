"""What the simulator node plugs into its runner: a hardware sink, an autopilot link, TF.

Each factory validates its part of the configuration once and raises
:class:`~marine_sim.ros.params.ParameterError` (exit 2) with the parameter named.
"""
from __future__ import annotations

import time


def make_sink(node, cfg, vehicle):
    """(sink, its update period in physics steps) for backend can | mavlink, else (None, 0).
    The sink is opened here and starts disarmed."""
    if cfg.backend == "sim":
        return None, 0
    from marine_sim.backends import make_sink as backend_sink
    from marine_sim.backends.hardware import load_hardware
    from marine_sim.errors import MarineSimError
    from marine_sim.ros.params import ParameterError
    from marine_sim.schema import counted

    try:
        hw = load_hardware(cfg.hardware)
        if hw.backend != cfg.backend:
            raise MarineSimError(f"{hw.source}: backend is {hw.backend}, the node's `backend` "
                                 f"is {cfg.backend}")
        sink = backend_sink(hw, vehicle)
    except (OSError, MarineSimError, ValueError) as e:
        raise ParameterError([f"`hardware` = {cfg.hardware!r}: {e}"]) from None
    sink.open()
    node.get_logger().info(
        f"backend {cfg.backend}: {hw.source}, {counted(len(hw.thrusters), 'thruster')} at "
        f"{hw.command_rate:g} Hz; DISARMED until the `arm` service is called")
    return sink, max(1, round(cfg.rate / hw.command_rate))


def on_arm(node, runner, request, response):
    """std_srvs/SetBool `arm`: arm (True) or disarm the sink; logged with the wall time."""
    sink = runner.sink
    sink.arm(bool(request.data))
    state = "ARMED" if sink.armed else "DISARMED"
    response.success = sink.armed == bool(request.data)
    response.message = (f"{state} via service `arm` at {time.strftime('%H:%M:%S')} wall, sim "
                        f"time {runner.t:.3f} s"
                        + ("" if response.success else f"; {sink.health()}"))
    node.get_logger().warning(response.message)
    return response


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


def make_tf(node, frames, vehicle, recorder):
    """(/tf broadcaster or None, robot_description publisher); without tf2_msgs the node
    runs without TF and says so once."""
    from marine_sim.ros import tf as ros_tf

    description = ros_tf.RobotDescriptionPublisher(node, frames, vehicle)
    if recorder is not None:    # latched like the topic: a replay hands it to late joiners
        dp = description.publisher
        recorder.add_topic(dp.topic_name, dp.msg_type, dp.qos_profile)
        recorder.write(dp.topic_name, dp.msg_type(data=description.urdf), 0)
    if not ros_tf.available():
        node.get_logger().warning(
            "tf2_msgs is not importable: no /tf or /tf_static (in this repository `bash "
            "tools/build_ros_messages.sh .venv` builds it; a ROS 2 install has it)")
        return None, description
    tf = ros_tf.TfBroadcaster(node, frames, vehicle)
    tf.publish_static(0.0)
    if recorder is not None:
        for p in (tf.publisher, tf.static_publisher):
            recorder.add_topic(p.topic_name, p.msg_type, p.qos_profile)
        recorder.write(tf.static_publisher.topic_name, tf.static_msg(0.0), 0)
    return tf, description
