"""The ``simulator`` node: ROS I/O over the ROS-free :class:`~marine_sim.runtime.runner.Runner`.

Run ``simulator --ros-args -p vehicle:=uris -r __ns:=/uris`` (console script) or
``ros2 run marine_sim simulator``.  All names are relative, so a namespace applies.

Threads: an rclpy executor spins the subscriptions, services and the graph check in a
background thread; the runner's physics loop runs in the main thread.  Callbacks only convert
messages and hand them to the runner, which validates them (a problem gets a throttled warning
naming the topic; the previous valid command stays until it times out) and applies them at a
step boundary.  Pacing, lockstep (the rule is in :mod:`marine_sim.runtime.runner`), sensors and the
command timeout are the runner's.
"""
from __future__ import annotations

import sys
import threading
from dataclasses import replace

# Nothing heavy is imported at module level: main() installs its signal handlers first, so a
# SIGINT/SIGTERM during start-up (imports, JIT compile) exits cleanly instead of a traceback.


class SimulatorNode:
    """The rclpy node, its runner and its interfaces, from validated parameters.

    Raises :class:`~marine_sim.ros.params.ParameterError` (or VehicleFileError) for a bad
    configuration; :meth:`run` runs the physics until shutdown or ``duration``.
    """

    def __init__(self, context=None, node_name: str = "simulator"):
        from rclpy.node import Node

        self.context = context
        self.node = Node(node_name, context=context)
        self.recorder = None
        try:
            self._build()
        except Exception:
            self.node.destroy_node()
            raise

    def _build(self):
        from std_srvs.srv import SetBool, Trigger

        from marine_sim.frames import frame_prefix_for, frame_set
        from marine_sim.ros import params
        from marine_sim.ros.autopilot_link import make_autopilot_link
        from marine_sim.ros.backend import make_sink, on_arm
        from marine_sim.ros.subscriptions import CommandSubscriptions
        from marine_sim.ros.publishing import Publishers
        from marine_sim.ros.tf import make_tf
        from marine_sim.runtime.runner import Runner
        from marine_sim.vehicle.file import load_vehicle

        node = self.node
        specs = params.core_specs()
        values = params.declare(node, specs)
        if values["world"]:
            return self._build_world(values, specs)
        self.world = None
        try:
            veh = load_vehicle(values["vehicle"])
        except (OSError, ValueError) as e:   # VehicleFileError is a ValueError
            raise params.ParameterError([f"`vehicle` = {values['vehicle']!r}: {e}"]) from None
        sspecs = params.sensor_specs(veh.sensor_config.values)
        values.update(params.declare(node, sspecs))
        params.check_given(node, [s.name for s in specs + sspecs])
        cfg = params.validate(values, specs + sspecs)
        if veh.actuators.n_thrusters:
            try:
                veh.actuators.mode_code(cfg.command_mode)
            except ValueError as e:
                raise params.ParameterError([f"`command_mode`: {e}"]) from None
        self.cfg, self.vehicle = cfg, veh
        self.frames = frame_set(cfg.frame_convention,
                                frame_prefix_for(cfg.frame_prefix, node.get_namespace()))
        sink, sink_every = make_sink(node, cfg, veh)
        rcfg = params.runner_config(cfg)
        if sink is not None:
            rcfg = replace(rcfg, events={**rcfg.events, "sink": sink_every})
        self.runner = Runner(veh, rcfg, sink)
        if cfg.record:
            from marine_sim.ros.recorder import McapRecorder
            self.recorder = McapRecorder(cfg.record, {
                "vehicle": veh.name, "vehicle_file": veh.source, "rate": cfg.rate,
                "frame_convention": cfg.frame_convention, "command_mode": cfg.command_mode,
                "seed": cfg.seed})
        self.link = make_autopilot_link(self.runner, cfg, veh)
        self.tf, self.description = make_tf(node, self.frames, veh, self.recorder)
        self.outputs = Publishers(node, self.runner, self.frames, cfg.sensor_qos,
                                  cfg.publish_clock, self.recorder, cfg.backend, self.tf)
        self.outputs.autopilot = self.link
        self.runner.add_hook(self.outputs)
        self.inputs = CommandSubscriptions(node, self.runner, self.frames, cfg, veh, self.recorder)
        self.srv = [node.create_service(Trigger, "reset", self._on_reset),
                    node.create_service(SetBool, "pause", self._on_pause)]
        if cfg.backend != "sim":
            self.srv.append(node.create_service(
                SetBool, "arm", lambda q, a: on_arm(node, self.runner, q, a)))
        node.add_on_set_parameters_callback(self._on_set_parameters)
        self._log_start()

    def _build_world(self, values, specs):
        """``world`` set: every vehicle of the world file (:mod:`marine_sim.ros.world_node`)."""
        from marine_sim.ros import params
        from marine_sim.ros.world_node import WorldParts

        sspecs = params.sensor_specs()
        values.update(params.declare(self.node, sspecs))
        params.check_given(self.node, [s.name for s in specs + sspecs])
        self.cfg = params.validate(values, specs + sspecs)
        self.world = WorldParts(self.node, self.cfg, self.context,
                                services=(self._on_reset, self._on_pause))
        self.runner, self.link = self.world.runner, None
        self.recorder = self.world.recorder
        self.node.add_on_set_parameters_callback(self._on_set_parameters)

    def _log_start(self):
        """The start pose and the configuration, once."""
        from marine_sim.schema import counted

        cfg, veh, node = self.cfg, self.vehicle, self.node
        r, act = self.runner, self.vehicle.actuators
        pos, eul = r.start_pose
        node.get_logger().info(
            f"start pose N {pos[0]:.3f} m, E {pos[1]:.3f} m, depth {pos[2]:.3f} m, roll "
            f"{eul[0]:.3f}, pitch {eul[1]:.3f}, yaw {eul[2]:.3f} rad (NED/FRD)")
        node.get_logger().info(
            f"vehicle `{veh.name}` ({veh.source}), {counted(act.n_thrusters, 'thruster')} "
            f"[{', '.join(act.thruster_names)}], {counted(act.n_fins, 'fin')}; "
            f"physics {cfg.rate:g} Hz (h = {cfg.integration_step:g} s), real_time_factor "
            f"{cfg.real_time_factor:g}, frames {self.frames.world}/{self.frames.body}, "
            f"command_mode {cfg.command_mode}, command QoS {cfg.command_qos}"
            + (f", lockstep at {cfg.rate / cfg.lockstep_every:g} Hz on "
               f"[{', '.join(cfg.lockstep_inputs) or 'any command'}]" if cfg.lockstep else "")
            + (f", recording to {cfg.record}" if cfg.record else "")
            + (f"; cmd_wrench applied directly to the hull ({r.allocator.reason})"
               if r.allocator.direct else ""))

    # ------------------------------------------------------------------------------ services
    def _on_reset(self, request, response):
        """std_srvs/Trigger `reset` (a world's: every vehicle, from any of its nodes)."""
        ok = self.runner.request_reset(5.0)
        scope = "world " if self.world is not None else ""
        response.success = bool(ok)
        response.message = (
            f"{scope}reset to the initial state at sim time {self.runner.t:.3f} s" if ok
            else "a world flown by autopilots resets when they restart"
            if getattr(self.runner, "links", None)
            else "physics loop did not acknowledge the reset within 5 s")
        if ok:
            self.node.get_logger().info(response.message)
        return response

    def _on_pause(self, request, response):
        """std_srvs/SetBool `pause` (a world's: every vehicle, from any of its nodes)."""
        self.runner.set_paused(request.data)
        scope = "world " if self.world is not None else ""
        response.success = True
        response.message = scope + ("paused" if request.data else "running") + \
            f" at sim time {self.runner.t:.3f} s"
        self.node.get_logger().info(response.message)
        return response

    def _on_set_parameters(self, plist):
        from rcl_interfaces.msg import SetParametersResult

        from marine_sim.ros import params

        specs = {s.name: s for s in params.core_specs()}
        for p in plist:
            s = specs.get(p.name)
            if s is not None and s.runtime:
                problems = params.runtime_problems(s, p.value, self.cfg.backend)
                if problems:
                    return SetParametersResult(successful=False, reason="; ".join(problems))
        for p in plist:
            if p.name == "real_time_factor":
                for r in getattr(self.runner, "runners", {}).values():   # a world's vehicles
                    r.real_time_factor = float(p.value)
                self.runner.real_time_factor = float(p.value)
                self.runner.pacer.rebase_at(self.runner.k)
            elif p.name == "command_timeout":
                for r in getattr(self.runner, "runners", {"": self.runner}).values():
                    r.command_timeout = float(p.value)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------------------ running
    def run(self):
        """The physics loop (blocks until shutdown, :meth:`stop` or ``duration``)."""
        import rclpy

        ok = self.context.ok if self.context is not None else rclpy.ok
        if self.world is not None:
            self.world.run(ok)
            return
        if self.link is None:
            self.runner.run(ok)
            return
        from marine_sim.ros.autopilot_link import serve_autopilot

        serve_autopilot(self.node, self.runner, self.link, self.cfg, ok)

    def stop(self):
        self.runner.stop()

    def close(self):
        if getattr(self, "world", None) is not None:
            self.world.close()
        else:
            if getattr(self, "link", None) is not None:
                self.link.close()
            if getattr(self, "runner", None) is not None:
                self.runner.close()
            if self.recorder is not None:
                self.recorder.close()
        try:
            self.node.destroy_node()
        except Exception:  # noqa: BLE001
            pass


def main(args=None) -> int:
    """Console script ``simulator``: exit 0 on SIGINT/SIGTERM (at any moment, start-up
    included) or after ``duration``, 2 on invalid parameters, vehicle or hardware file, 1 if
    the physics fails (e.g. non-finite state). Outputs go neutral on every exit path
    (:func:`marine_sim.ros.node_main.node_main`)."""
    from marine_sim.ros.node_main import node_main

    return node_main("simulator", SimulatorNode, _spin_and_run, args, hint=(
        " (see the parameter descriptions: `ros2 param describe /simulator <name>`)"))


def _spin_and_run(sim, stop) -> int:
    """Callbacks in an executor thread, the physics here (until :meth:`SimulatorNode.stop`,
    which a signal calls, or ``duration``); an exception in either stops both: 1 for the
    physics."""
    from marine_sim.ros.node_main import spin_until_stopped

    nodes = [sim.node] + (sim.world.nodes if getattr(sim, "world", None) is not None else [])

    def spin():
        try:
            spin_until_stopped(nodes, stop)    # a world's vehicle nodes: commands, services
        except Exception as e:  # noqa: BLE001 - a callback failed: stop, outputs to neutral
            print(f"simulator: callback failed, stopping: {type(e).__name__}: {e}",
                  file=sys.stderr, flush=True)
            sim.stop()
    th = threading.Thread(target=spin, daemon=True)
    th.start()
    code = 0
    try:
        sim.run()
    except Exception as e:  # noqa: BLE001 - e.g. NonFiniteStateError from the core
        print(f"simulator: {type(e).__name__}: {e}", file=sys.stderr, flush=True)
        code = 1
    sim.stop()
    stop.set()
    th.join(4.0)
    return code


if __name__ == "__main__":
    sys.exit(main())
