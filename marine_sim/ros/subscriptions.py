"""The simulator node's command inputs: subscriptions -> the runner, warnings, graph check.

Callbacks only convert messages and hand them to the runner, which validates them; a problem
gets a warning throttled per topic and kind of problem (the runner counts every one), and the
previous valid command stays until it times out. Every received message is recorded.
"""
from __future__ import annotations

import math
import time

WARN_PERIOD = 2.0        # s (wall) between repeated warnings for the same topic and problem


class CommandSubscriptions:
    """thrusters/cmd, thrusters/<name>/cmd, fins/cmd, fins/<name>/cmd, cmd_wrench."""

    def __init__(self, node, runner, frames, cfg, vehicle, recorder=None):
        from marine_sim.ros.topics import SIMULATOR_INPUTS, by_key, msg_class, qos_profile

        self.node, self.runner, self.frames, self.cfg = node, runner, frames, cfg
        self.vehicle, self.recorder = vehicle, recorder
        self._last_warn: dict = {}
        self._clock_warned = False
        r = runner
        qos = qos_profile("command", command_qos=self.cfg.command_qos)
        T = by_key(SIMULATOR_INPUTS)      # names and types: the table docs/reference.md lists
        inputs = [(T["thrusters"].name, msg_class(T["thrusters"].type),
                   lambda m, s: r.submit_thrusters(m.data, source=s)),
                  (T["fins"].name, msg_class(T["fins"].type),
                   lambda m, s: r.submit_fins(m.data, source=s)),
                  (T["wrench"].name, msg_class(T["wrench"].type), self._wrench)]
        for i, n in enumerate(r.sim.thruster_names):
            inputs.append((T["thruster"].name.format(name=n), msg_class(T["thruster"].type),
                           lambda m, s, i=i: r.submit_thrusters([m.data], i, source=s)))
        for j, n in enumerate(r.sim.fin_names):
            inputs.append((T["fin"].name.format(name=n), msg_class(T["fin"].type),
                           lambda m, s, j=j: r.submit_fins([m.data], j, source=s)))
        from marine_sim.ros import params

        unknown = set(self.cfg.lockstep_inputs) - {name for name, _, _ in inputs}
        if unknown:
            raise params.ParameterError([f"`lockstep_inputs`: no command topic {sorted(unknown)}; "
                                         f"use some of {', '.join(n for n, _, _ in inputs)}"])
        self.subs = [node.create_subscription(t, name, self._handler(name, fn), qos)
                     for name, t, fn in inputs]
        self._graph_timer = node.create_timer(1.0, self._check_graph)

    def _handler(self, source: str, fn):
        topic = self.node.resolve_topic_name(source)

        def callback(msg):
            if self.recorder is not None:
                self.recorder.write(topic, msg, int(round(self.runner.t * 1e9)))
            problem = fn(msg, source)
            if problem is not None:
                self._warn(topic, problem, problem.split(" ", 1)[0])
        return callback

    def _wrench(self, msg, source):
        f, tq = msg.wrench.force, msg.wrench.torque
        vals = [f.x, f.y, f.z, tq.x, tq.y, tq.z]
        # A wrench is checked once, where it enters the runtime: Runner.submit_wrench
        # (allocation.check_wrench: finite, +-MAX_WRENCH), the entry every source goes through;
        # the allocator behind it is told so (WrenchAllocator). wrench_in before it only flips
        # signs (FLU -> FRD), so the runner refuses exactly the messages a check here would.
        try:
            tau = self.frames.wrench_in(vals[:3], vals[3:], msg.header.frame_id)
        except ValueError as e:
            return self.runner.count_rejected(source, str(e))
        st = msg.header.stamp
        return self.runner.submit_wrench(tau, source, st.sec * 1_000_000_000 + st.nanosec)

    def _warn(self, topic: str, reason: str, kind: str = "") -> None:
        """Throttled (per topic and kind of problem) warning; the runner counts each one."""
        now = time.monotonic()
        if now - self._last_warn.get((topic, kind), -math.inf) >= WARN_PERIOD:
            self._last_warn[(topic, kind)] = now
            n = sum(self.runner.rejected.values())
            self.node.get_logger().warning(
                f"{topic}: rejected message ({reason}); keeping the previous valid command "
                f"until it times out [{n} rejected so far]")

    def _check_graph(self):
        """Warn about command topics for thrusters/fins this vehicle does not have, and about
        a second /clock publisher."""
        from marine_sim.schema import closest

        try:
            ns = self.node.get_namespace().rstrip("/")
            sim = self.runner.sim
            for name, _types in self.node.get_topic_names_and_types():
                for kind, known in (("thrusters", sim.thruster_names),
                                    ("fins", sim.fin_names)):
                    pre = f"{ns}/{kind}/"
                    if not (name.startswith(pre) and name.endswith("/cmd")):
                        continue
                    mid = name[len(pre):-len("/cmd")]
                    if mid and "/" not in mid and mid not in known \
                            and self.node.count_publishers(name) > 0:
                        self.runner.count_rejected(name, "unknown")
                        self._warn(name, f"no {kind[:-1]} named `{mid}` on vehicle "
                                   f"`{self.vehicle.name}`{closest(mid, known)}; "
                                   f"{kind}: [{', '.join(known)}]", "unknown")
            if self.cfg.publish_clock and not self._clock_warned \
                    and self.node.count_publishers("/clock") > 1:
                self._clock_warned = True
                self.node.get_logger().warning(
                    "another node publishes /clock on this domain: two clocks make sim time "
                    "jump back and forth. Run one simulator with publish_clock:=true and every "
                    "other with publish_clock:=false")
        except Exception as e:  # noqa: BLE001 - never die on a graph query
            self.node.get_logger().debug(f"graph check failed: {e}")
