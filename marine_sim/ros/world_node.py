"""The simulator node with a world file (``simulator --ros-args -p world:=FILE``).

One process, one :class:`~marine_sim.runtime.world.WorldRunner`, one clock:

* the node itself (``/simulator``) publishes ``/clock`` from the world's counter, the static
  transforms ``<frame> -> <name>/odom`` (REP-105: each vehicle's odom frame at its start
  position, in the world frame's axes) on ``/tf_static``, and serves ``reset`` and ``pause``
  for the whole world;
* each vehicle gets an rclpy node ``simulator`` in the namespace ``/<name>``, so its topics
  and services are the single-vehicle node's under its name (``/rov1/odom``,
  ``/rov1/thrusters/cmd``, ``/rov1/robot_description``, ``/rov1/reset``, ...), its frames are
  prefixed ``<name>/`` (``rov1/odom``, ``rov1/base_link``), and its ``/diagnostics`` status
  is named ``<name>: <vehicle>``. Its ``reset`` and ``pause`` act on the world too (one clock).

The node parameters (rate, real_time_factor, clock_rate, diagnostics_rate, seed, frame
convention, QoS, command timeout, record, duration) apply to every vehicle; each vehicle's
sensors run at its vehicle file's rates; the world file gives the rest. A recording holds
every vehicle's topics under their full names.
"""
from __future__ import annotations

from dataclasses import replace


class WorldParts:
    """The world node's parts over ``node`` (the root ``simulator`` node)."""

    def __init__(self, node, cfg, context=None, services=None):
        """``services``: the (reset, pause) service callbacks every node of the world serves
        (the simulator node's, acting on ``self.runner``)."""
        from marine_sim.autopilot.links import attach_world_links
        from marine_sim.backends.world_sinks import open_world_sinks
        from marine_sim.errors import MarineSimError
        from marine_sim.ros import params
        from marine_sim.runtime.world import WorldConfig, WorldRunner
        from marine_sim.vehicle.world import load_world

        self.node, self.cfg, self.context = node, cfg, context
        self.on_reset, self.on_pause = services
        self.nodes: list = []
        self.recorder = None
        try:
            world = load_world(cfg.world)
        except (OSError, MarineSimError, ValueError) as e:
            raise params.ParameterError([f"`world` = {cfg.world!r}: {e}"]) from None
        if cfg.lockstep or cfg.autopilot != "none" or cfg.backend != "sim":
            raise params.ParameterError([
                "`world` sets each vehicle's autopilot and hardware in the world file: leave "
                "`lockstep`, `autopilot` and `backend` at their defaults"])
        self.world = world
        try:
            sinks, rates = open_world_sinks(world)
        except (OSError, MarineSimError, ValueError) as e:
            raise params.ParameterError([str(e)]) from None
        events = {"diagnostics": cfg.diagnostics_every}
        if cfg.publish_clock:
            events["clock"] = cfg.clock_every
        self.runner = WorldRunner(world, WorldConfig(
            rate=cfg.rate, integration_step=cfg.integration_step,
            real_time_factor=cfg.real_time_factor, events=events,
            command_timeout=cfg.command_timeout, duration=cfg.duration,
            seed=None if cfg.seed < 0 else cfg.seed, gravity=cfg.gravity),
            sinks=sinks, sink_every={n: max(1, round(cfg.rate / r)) for n, r in rates.items()})
        try:
            attach_world_links(self.runner)
            self._build(world, sinks)
        except Exception:
            self.close()
            raise

    def _build(self, world, sinks):
        from rclpy.node import Node
        from std_srvs.srv import SetBool, Trigger

        from marine_sim.frames import frame_set
        from marine_sim.ros.backend import on_arm
        from marine_sim.ros.publishing import Publishers
        from marine_sim.ros.subscriptions import CommandSubscriptions
        from marine_sim.ros.tf import make_tf
        from marine_sim.ros.topics import SIMULATOR_TICK, by_key, msg_class

        cfg, node = self.cfg, self.node
        if cfg.record:
            from marine_sim.ros.recorder import McapRecorder
            self.recorder = McapRecorder(cfg.record, {
                "world": world.source, "rate": cfg.rate, "seed": cfg.seed,
                "frame_convention": cfg.frame_convention,
                "vehicles": ", ".join(f"{v.name}={v.vehicle.name}" for v in world.vehicles)})
        self.frames, self.outputs, self.inputs, self.tf = {}, {}, {}, {}
        self.srv = []
        for entry in world.vehicles:
            name, r = entry.name, self.runner.runners[entry.name]
            vnode = Node("simulator", namespace=name, context=self.context)
            self.nodes.append(vnode)
            frames = frame_set(cfg.frame_convention, f"{name}/", origin=entry.start[:3])
            vcfg = replace(cfg, command_mode=entry.mode)
            tf, _description = make_tf(vnode, frames, entry.vehicle, self.recorder)
            out = Publishers(vnode, r, frames, cfg.sensor_qos, False, self.recorder,
                             "sim" if entry.hardware is None else "hardware", tf,
                             name=f"{name}: {entry.vehicle.name}", hardware_id=name)
            out.autopilot = self.runner.links.get(name)
            r.add_hook(out)
            self.inputs[name] = CommandSubscriptions(vnode, r, frames, vcfg, entry.vehicle,
                                                     self.recorder)
            self.srv += [vnode.create_service(Trigger, "reset", self.on_reset),
                         vnode.create_service(SetBool, "pause", self.on_pause)]
            if entry.hardware is not None:
                self.srv.append(vnode.create_service(
                    SetBool, "arm", lambda q, a, vnode=vnode, r=r: on_arm(vnode, r, q, a)))
            self.frames[name], self.outputs[name], self.tf[name] = frames, out, tf
        self.srv += [node.create_service(Trigger, "reset", self.on_reset),
                     node.create_service(SetBool, "pause", self.on_pause)]
        self._publish_world_tf()
        if cfg.publish_clock:
            from marine_sim.ros.recorder import type_name_of
            from marine_sim.ros.serialise import FastClock

            clock = by_key(SIMULATOR_TICK)["clock"]
            Clock = msg_class(clock.type)
            self._clock, self._clock_type = FastClock(), type_name_of(Clock)
            self._clock_pub = node.create_publisher(Clock, clock.name, 10)
            if self.recorder is not None:
                self.recorder.add_topic(self._clock_pub.topic_name, Clock,
                                        self._clock_pub.qos_profile)
            self.runner.add_hook(self._on_clock)
        node.get_logger().info(
            f"world {world.source}: {len(world.vehicles)} vehicles "
            f"[{', '.join(f'{v.name} ({v.vehicle.name})' for v in world.vehicles)}] in frame "
            f"`{world.frame}`, physics {cfg.rate:g} Hz, real_time_factor "
            f"{cfg.real_time_factor:g}"
            + (f"; autopilots: {', '.join(self.runner.links)}" if self.runner.links else ""))

    def _publish_world_tf(self) -> None:
        """``<frame> -> <name>/odom`` for every vehicle, one latched message."""
        from marine_sim.ros import tf as ros_tf

        if not ros_tf.available():
            return
        self.world_tf = ros_tf.WorldTfPublisher(self.node, self.world.frame,
                                                list(self.frames.values()))
        if self.recorder is not None:
            self.recorder.write(ros_tf.TF_STATIC_TOPIC, self.world_tf.msg, 0)

    def _on_clock(self, tick) -> None:
        from marine_sim.ros.messages import stamp_ns

        if "clock" not in tick.due:
            return
        data = self._clock.pack(tick.t)
        self._clock_pub.publish(data)
        if self.recorder is not None:
            self.recorder.write_cdr(self._clock_pub.topic_name, self._clock_type, data,
                                    stamp_ns(tick.t))

    # ---------------------------------------------------------------------------- running
    def run(self, ok) -> None:
        self.runner.run(ok)

    def stop(self) -> None:
        self.runner.stop()

    def close(self) -> None:
        self.runner.close()
        if self.recorder is not None:
            self.recorder.close()
        for n in self.nodes:
            try:
                n.destroy_node()
            except Exception:  # noqa: BLE001
                pass
