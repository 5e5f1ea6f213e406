"""The ``allocator`` node: cmd_wrench (geometry_msgs/WrenchStamped) -> thrusters/cmd (+ fins/cmd).

Uses the same vehicle file and the same allocation (:func:`marine_sim.actuators.allocate`,
via :class:`marine_sim.runtime.wrench.WrenchAllocator`) as the simulator's built-in cmd_wrench
path, so a controller can sit in front of this node and drive the simulator or a real vehicle.
The wrench's frame is resolved by :mod:`marine_sim.frames` ('' = the convention's body
frame, base_link = FLU, base_link_frd = FRD).  The surge speed used for the propellers' advance
speed (and the fins' authority) comes from ``odom`` when it is published.

Parameters: vehicle, command_mode (thrust|rpm|voltage|pwm|normalized), frame_convention,
frame_prefix, per_thruster (also publish thrusters/<name>/cmd), command_qos (the cmd_wrench
subscription: reliable, as the simulator's, | best_effort).  Publications: thrusters/cmd
(Float64MultiArray, vehicle-file order), fins/cmd when the vehicle has fins.

A cmd_wrench that fails :func:`marine_sim.actuators.allocation.check_wrench` (non-finite, or a
component beyond +-MAX_WRENCH N / N m) or cannot be allocated is rejected: a warning naming the
topic (throttled per kind of problem), counted in ``rejected``, and nothing is published, so
the previous command stays in force.
"""
from __future__ import annotations

import math
import sys

import numpy as np

from marine_sim.actuators.allocation import check_wrench
from marine_sim.actuators.modes import mode_help
from marine_sim.frames import frd_to_flu
from marine_sim.ros import params
from marine_sim.ros.throttle import ThrottledWarnings, steady_clock

SPECS = [
    params.Spec("vehicle", "uris", "vehicle file: a shipped name (config/<name>.yaml) or a path"),
    params.Spec("command_mode", "thrust", f"unit of thrusters/cmd: {mode_help()}",
                choices=params.COMMAND_MODES),
    params.Spec("frame_convention", "enu", "default body frame of an unstamped wrench: enu = "
                "base_link (FLU), ned = base_link_frd (FRD)", choices=params.CONVENTIONS),
    params.Spec("frame_prefix", "auto", "prefix of the frame ids: 'auto' = the node's namespace, "
                "'' = none, or e.g. 'uris/'"),
    params.Spec("per_thruster", False, "also publish thrusters/<name>/cmd (std_msgs/Float64)"),
    params.Spec("command_qos", "reliable", "QoS reliability of the cmd_wrench subscription: "
                "reliable (no command is lost; as the simulator's) | best_effort",
                choices=("reliable", "best_effort")),
    params.Spec("diagnostics_rate", 1.0, "/diagnostics publication rate [Hz, wall clock]: "
                "allocations, saturation, rejected wrenches", 0.01, 100.0),
]
WARN_PERIOD = 2.0              # s (wall) between warnings of a rejected cmd_wrench, per kind
SATURATION_WARN_PERIOD = 2.0   # s (wall) between warnings of a saturating cmd_wrench


class AllocatorNode:
    def __init__(self, context=None):
        import rclpy

        from marine_sim.ros.topics import (ALLOCATOR_INPUTS, ALLOCATOR_OUTPUTS, by_key,
                                           create_publishers, msg_class, qos_profile)
        from marine_sim.runtime.wrench import WrenchAllocator
        from marine_sim.frames import frame_prefix_for, frame_set
        from marine_sim.vehicle.file import load_vehicle

        self.node = rclpy.create_node("allocator", context=context)
        node = self.node
        try:
            v = params.declare(node, SPECS)          # checked: ParameterError names a bad one
            params.check_given(node, [s.name for s in SPECS])
            try:
                veh = load_vehicle(v["vehicle"])
            except (OSError, ValueError) as e:
                raise params.ParameterError([f"`vehicle` = {v['vehicle']!r}: {e}"]) from None
            act = veh.actuators
            if act.n_thrusters == 0:
                raise params.ParameterError([f"`vehicle`: `{veh.name}` has no thrusters to "
                                        "allocate to"])
            try:
                act.mode_code(v["command_mode"])
            except ValueError as e:
                raise params.ParameterError([f"`command_mode`: {e}"]) from None
        except Exception:
            node.destroy_node()
            raise
        self.vehicle, self.act = veh, act
        self.frames = frame_set(v["frame_convention"],
                                frame_prefix_for(v["frame_prefix"], node.get_namespace()))
        self.alloc = WrenchAllocator(act, v["command_mode"])
        self.alloc(np.zeros(6))
        # names, types, QoS: the tables docs/reference.md lists
        out, inp = by_key(ALLOCATOR_OUTPUTS), by_key(ALLOCATOR_INPUTS)
        self._Float64 = msg_class(out["thruster"].type)
        self._Array = msg_class(out["thrusters"].type)
        pub = create_publishers(node, [t for t in ALLOCATOR_OUTPUTS
                                       if t.key not in ("thruster", "diagnostics")],
                                {"fins"} if act.n_fins else set())
        self.pub, self.fin_pub = pub["thrusters"], pub.get("fins")
        one = out["thruster"]
        self.one = ([node.create_publisher(self._Float64, one.name.format(name=n),
                                           qos_profile(one.qos))
                     for n in act.thruster_names] if v["per_thruster"] else [])
        w, o = inp["wrench"], inp["odom"]
        self.sub = node.create_subscription(
            msg_class(w.type), w.name, self._on_wrench,
            qos_profile(w.qos, command_qos=v["command_qos"]))
        # best effort matches every odometry publisher, reliable or not
        self.odom = node.create_subscription(msg_class(o.type), o.name, self._on_odom,
                                             qos_profile(o.qos))
        self.speed = 0.0
        self.rejected = 0
        self.allocations = 0
        self._rejections = ThrottledWarnings(node.get_logger(), WARN_PERIOD)
        self._diag = create_publishers(node, [t for t in ALLOCATOR_OUTPUTS
                                              if t.key == "diagnostics"], set())["diagnostics"]
        self._diag_timer = node.create_timer(1.0 / v["diagnostics_rate"], self._diagnostics)
        from marine_sim.schema import counted

        node.get_logger().info(f"allocating cmd_wrench to {counted(act.n_thrusters, 'thruster')}"
                               f" [{', '.join(act.thruster_names)}] of `{veh.name}` in "
                               f"{v['command_mode']} mode")

    def stop(self) -> None:
        """Nothing to stop: the node publishes only in answer to a cmd_wrench (the spin loop
        ends on the stop flag)."""

    def close(self) -> None:
        self.node.destroy_node()

    def _warn(self, kind, text):
        """Count a rejected cmd_wrench; warn at most every WARN_PERIOD per kind of problem."""
        self.rejected += 1
        self._rejections.warn(kind, f"{self.sub.topic_name}: rejected message ({text}); "
                              f"keeping the previous command [{self.rejected} rejected so far]")

    def _warn_saturation(self, frame_id: str) -> None:
        """A wrench beyond what the actuators give: say so (throttled), in the wrench's own
        frame (what the user sent), not the core's FRD."""
        a = self.alloc.last
        if a is None or not np.any(a.saturated):
            return
        sat = self.alloc.saturation()["allocation_saturated"]
        frd = frame_id.endswith("_frd") or (frame_id == "" and not self.frames.enu)
        un = a.unachieved if frd else np.concatenate(
            [frd_to_flu(a.unachieved[:3]), frd_to_flu(a.unachieved[3:])])
        un = np.where(np.abs(un) < 1e-9 * max(1.0, float(np.abs(un).max())), 0.0, un) + 0.0
        self.node.get_logger().warning(
            f"{self.sub.topic_name}: saturated: {sat} at a limit, {100 * a.scale:.0f} % of the "
            f"wanted wrench given; not achieved [{', '.join(f'{x:.3g}' for x in un)}] "
            f"(N, N m in {'FRD' if frd else 'FLU'}) [{self.alloc.saturated_count} saturated "
            "so far]", throttle_duration_sec=SATURATION_WARN_PERIOD,
            throttle_time_source_type=steady_clock())

    def _diagnostics(self):
        from marine_sim.ros.messages import diagnostics

        values = {"vehicle": self.vehicle.name, "allocations": self.allocations,
                  "rejected_messages": self.rejected, **self.alloc.saturation()}
        sat = values["allocation_saturated"]
        msg = f"saturated: {sat}" if sat else ("allocating" if self.allocations else "idle")
        t = self.node.get_clock().now().nanoseconds * 1e-9
        self._diag.publish(diagnostics(t, f"{self.node.get_name()}: {self.vehicle.name}",
                                       self.vehicle.name, 0, msg, values))

    def _on_odom(self, msg):
        u = msg.twist.twist.linear.x       # surge is +x in both FLU and FRD
        if math.isfinite(u):
            self.speed = u

    def _on_wrench(self, msg):
        f, t = msg.wrench.force, msg.wrench.torque
        vals = [f.x, f.y, f.z, t.x, t.y, t.z]
        problem = check_wrench(vals)
        if problem:
            self._warn("finite" if problem.startswith("non-finite") else "range", problem)
            return
        try:
            tau = self.frames.wrench_in(vals[:3], vals[3:], msg.header.frame_id)
            thr, fins, _ = self.alloc(tau, speed=self.speed)
        except ValueError as e:
            self._warn("value", str(e))
            return
        self.allocations += 1
        self._warn_saturation(msg.header.frame_id)
        self.pub.publish(self._Array(data=[float(x) for x in thr]))
        for p, x in zip(self.one, thr):
            p.publish(self._Float64(data=float(x)))
        if self.fin_pub is not None and fins is not None:
            self.fin_pub.publish(self._Array(data=[float(x) for x in fins]))


def main(args=None) -> int:
    """Console script ``allocator``: exit 0 on SIGINT/SIGTERM (at any moment, start-up
    included), 2 on invalid parameters (:func:`marine_sim.ros.node_main.node_main`)."""
    from marine_sim.ros.node_main import node_main, spin_until_stopped

    return node_main("allocator", AllocatorNode,
                     lambda a, stop: spin_until_stopped([a.node], stop), args)


if __name__ == "__main__":
    sys.exit(main())
