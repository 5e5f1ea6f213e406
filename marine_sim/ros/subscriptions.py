"""The simulator node's command inputs: subscriptions -> the runner, warnings, graph check.

Callbacks only convert messages and hand them to the runner, which validates them; a problem
gets a warning throttled per topic and kind of problem (the runner counts every one), and the
previous valid command stays until it times out. Every received message is recorded.
"""
from __future__ import annotations

import time

from marine_sim.actuators.allocation import check_wrench as wrench_problem
from marine_sim.ros.messages import stamp_ns
from marine_sim.ros.throttle import ThrottledWarnings

WARN_PERIOD = 2.0        # s (wall) between repeated warnings for the same topic and problem


def received_at(info) -> float | None:
    """When the middleware received a message [s, time.monotonic], from its MessageInfo's
    ``received_timestamp`` (ns, the system clock): a command that waited in the reader's queue
    while the executor was busy (a node behind real time) times out from its arrival, not from
    its callback. None when the middleware gives no timestamp."""
    try:
        stamp = int(info["received_timestamp"])
    except (KeyError, TypeError, ValueError):
        return None
    if stamp <= 0:
        return None
    waited = max(0.0, (time.time_ns() - stamp) * 1e-9)
    return time.monotonic() - waited


class CommandSubscriptions:
    """thrusters/cmd, thrusters/<name>/cmd, fins/cmd, fins/<name>/cmd, cmd_wrench."""

    def __init__(self, node, runner, frames, cfg, vehicle, recorder=None):
        from marine_sim.ros.topics import SIMULATOR_INPUTS, by_key, msg_class, qos_profile

        self.node, self.runner, self.frames, self.cfg = node, runner, frames, cfg
        self.vehicle, self.recorder = vehicle, recorder
        self._warnings = ThrottledWarnings(node.get_logger(), WARN_PERIOD)
        self._clock_warned = self._tf_warned = False
        # another node that takes this cmd_wrench and publishes this thrusters/cmd (the
        # allocator node): while one runs, the built-in path refuses cmd_wrench (two command
        # paths would each drive the thrusters); its name, "" when none
        self.wrench_taken_by = ""
        r = runner
        qos = qos_profile("command", command_qos=self.cfg.command_qos)
        T = by_key(SIMULATOR_INPUTS)      # names and types: the table docs/reference.md lists
        inputs = [(T["thrusters"].name, msg_class(T["thrusters"].type),
                   lambda m, s, rx: r.submit_thrusters(m.data, source=s, received=rx))]
        if r.sim.fin_names:      # no fins/cmd on a vehicle without fins (its `when`)
            inputs.append((T["fins"].name, msg_class(T["fins"].type),
                           lambda m, s, rx: r.submit_fins(m.data, source=s, received=rx)))
        inputs.append((T["wrench"].name, msg_class(T["wrench"].type), self._wrench))
        for i, n in enumerate(r.sim.thruster_names):
            inputs.append((T["thruster"].name.format(name=n), msg_class(T["thruster"].type),
                           lambda m, s, rx, i=i: r.submit_thrusters([m.data], i, source=s,
                                                                    received=rx)))
        for j, n in enumerate(r.sim.fin_names):
            inputs.append((T["fin"].name.format(name=n), msg_class(T["fin"].type),
                           lambda m, s, rx, j=j: r.submit_fins([m.data], j, source=s,
                                                               received=rx)))
        from marine_sim.ros import params

        unknown = set(self.cfg.lockstep_inputs) - {name for name, _, _ in inputs}
        if unknown:
            raise params.ParameterError([f"`lockstep_inputs`: no command topic {sorted(unknown)}; "
                                         f"use some of {', '.join(n for n, _, _ in inputs)}"])
        self.subs = [node.create_subscription(t, name, self._handler(name, fn), qos)
                     for name, t, fn in inputs]
        if recorder is not None:   # what is received is recorded with the QoS it is taken with
            for sub in self.subs:
                recorder.add_topic(sub.topic_name, sub.msg_type, sub.qos_profile)
        self._graph_timer = node.create_timer(1.0, self._check_graph)

    def _handler(self, source: str, fn):
        topic = self.node.resolve_topic_name(source)

        def callback(msg, info):
            if self.recorder is not None:
                self.recorder.write(topic, msg, stamp_ns(self.runner.t))
            problem = fn(msg, source, received_at(info))
            if problem is not None:
                self._warn(topic, problem, problem.split(" ", 1)[0])
        return callback

    def _wrench(self, msg, source, received):
        f, tq = msg.wrench.force, msg.wrench.torque
        vals = [f.x, f.y, f.z, tq.x, tq.y, tq.z]
        if self.wrench_taken_by:
            return self.runner.count_rejected(
                source, f"ignored: {self.wrench_taken_by} also takes cmd_wrench and publishes "
                "thrusters/cmd, which this node applies; one command path at a time (stop "
                "that node, or remap its output; docs/ros.md, the allocator node)")
        # A wrench is refused where it enters the runtime: Runner.submit_wrench (the one rule,
        # allocation.check_wrench: finite, +-MAX_WRENCH), the entry every source goes through.
        # wrench_in before it only flips signs (FLU -> FRD), so the runner refuses exactly the
        # messages a check here would.
        try:
            tau = self.frames.wrench_in(vals[:3], vals[3:], msg.header.frame_id)
        except ValueError as e:
            return self.runner.count_rejected(source, str(e))
        st = msg.header.stamp
        problem = self.runner.submit_wrench(tau, source, st.sec * 1_000_000_000 + st.nanosec,
                                            received=received)
        if problem is not None:
            # the runner refused the FRD values; say it with the values as sent (the same
            # check on the same numbers up to sign, so it fails as well)
            problem = wrench_problem(vals) or problem
        return problem

    def _warn(self, topic: str, reason: str, kind: str = "") -> None:
        """Throttled (per topic and kind of problem) warning; the runner counts each one."""
        n = sum(self.runner.rejected.values())
        self._warnings.warn((topic, kind), f"{topic}: rejected message ({reason}); keeping the "
                            f"previous valid command until it times out [{n} rejected so far]")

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
            self._check_wrench_paths()
            if self.cfg.publish_clock and not self._clock_warned \
                    and self.node.count_publishers("/clock") > 1:
                self._clock_warned = True
                self.node.get_logger().warning(
                    "another node publishes /clock on this domain: two clocks make sim time "
                    "jump back and forth. Run one simulator with publish_clock:=true and every "
                    "other with publish_clock:=false")
            if not self._tf_warned and self.frames.prefix == "":
                self._check_tf_twin()
        except Exception as e:  # noqa: BLE001 - never die on a graph query
            self.node.get_logger().debug(f"graph check failed: {e}")

    def _check_tf_twin(self) -> None:
        """Frames without a prefix (``frame_prefix:=''``) are every simulator's ``odom ->
        base_link``: another node of our name publishing /tf (a second simulator, in another
        namespace) publishes the same transform, and TF takes both. Warned once."""
        me = (self.node.get_name(), self.node.get_namespace())
        twins = [f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                 for i in self.node.get_publishers_info_by_topic("/tf")
                 if i.node_name == me[0] and (i.node_name, i.node_namespace) != me]
        if twins:
            self._tf_warned = True
            self.node.get_logger().error(
                f"another simulator ({', '.join(sorted(set(twins)))}) publishes /tf and this one "
                f"publishes its frames without a prefix ({self.frames.world} -> "
                f"{self.frames.body}): if it does too, TF gets one transform from two vehicles. "
                "Leave frame_prefix at 'auto' (the namespace) or give each a prefix of its own")

    def _check_wrench_paths(self) -> None:
        """A node (other than this one) subscribed to this cmd_wrench that publishes this
        thrusters/cmd is an allocator in front of the simulator: refuse the built-in path
        while it is there, loudly, and take it back when it has gone."""
        node = self.node
        me = (node.get_namespace().rstrip("/") + "/" + node.get_name())
        wrench = node.resolve_topic_name("cmd_wrench")
        thrusters = node.resolve_topic_name("thrusters/cmd")

        def fqn(info):
            return info.node_namespace.rstrip("/") + "/" + info.node_name

        takers = {fqn(i) for i in node.get_subscriptions_info_by_topic(wrench)} - {me}
        both = sorted(takers & {fqn(i) for i in node.get_publishers_info_by_topic(thrusters)})
        other = f"node {both[0]}" if both else ""
        if other and not self.wrench_taken_by:
            node.get_logger().error(
                f"{other} subscribes {wrench} and publishes {thrusters}: two command paths "
                f"to the same thrusters. Ignoring {wrench} here while it runs (its "
                f"{thrusters} drive the thrusters); counted in rejected_messages")
        elif self.wrench_taken_by and not other:
            node.get_logger().warning(f"{self.wrench_taken_by} has gone: taking {wrench} "
                                      "again (built-in allocation)")
        self.wrench_taken_by = other
