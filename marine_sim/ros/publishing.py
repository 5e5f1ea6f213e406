"""The simulator node's outputs: one runner hook that packs and publishes the due topics.

At each runner :class:`~marine_sim.runtime.runner.Tick` it publishes /clock, odom + /tf +
thrusters/state (+ fins/state), imu/data, pressure + depth and /diagnostics as they are due,
and writes each to the MCAP recorder (except the repeated t = 0 outputs of a lockstep start).
The per-tick topics go out as CDR bytes packed in place (the fast path,
:mod:`marine_sim.ros.serialise`: rclpy's bytes of the same messages, without its per-field
conversion); /diagnostics (1 Hz, strings) and the navigation sensors' topics as message
objects (:mod:`marine_sim.ros.messages`).
"""
from __future__ import annotations

import math

from marine_sim.ros.messages import NavPacker, diagnostics, stamp_ns
from marine_sim.ros.recorder import type_name_of
from marine_sim.ros.serialise import FastPacker
from marine_sim.ros.topics import SIMULATOR_TICK, create_publishers


def autopilot_diagnostics(status, values: dict, level: int, msg: str):
    """The link's counters as ``autopilot_<name>`` (outputs it turned to neutral: out of the
    map's range, fill values, refused frames); a refused channel map is an ERROR."""
    for key, v in vars(status).items():
        if isinstance(v, (bool, int, float, str)):
            values[f"autopilot_{key}"] = v
    mismatch = getattr(status, "mismatch", "")
    if mismatch:
        return 2, f"autopilot outputs REFUSED: {mismatch}"
    return level, msg


def _age(a: float) -> str:
    return f"{a:.3f}" if math.isfinite(a) else "never"


class Publishers:
    """Creates the node's publishers and publishes each runner tick (a runner hook)."""

    def __init__(self, node, runner, frames, sensor_qos: str, publish_clock: bool,
                 recorder=None, backend: str = "sim", tf=None, name: str | None = None,
                 hardware_id: str | None = None):
        """``name`` / ``hardware_id``: the /diagnostics status's (default "<node>: <vehicle>"
        / the vehicle's name; a world names each vehicle by its entry)."""
        self.node, self.runner, self.recorder, self.backend = node, runner, recorder, backend
        # the namespace too: two vehicles' statuses must not read the same in a monitor
        self.status_name = name or f"{node.get_fully_qualified_name()}: {runner.vehicle.name}"
        self.hardware_id = hardware_id or runner.vehicle.name
        self.tf = tf
        self.autopilot = None      # the autopilot link, whose counters go to /diagnostics
        sim = runner.sim
        self.packer = FastPacker(frames, sim.thruster_names, sim.fin_names, tf=tf is not None)
        self.nav = NavPacker(frames, runner.sensors.present, runner.sensors.dvl)
        present = {*self.nav.present, *(["fins"] if sim.fin_names else []),
                   *(["clock"] if publish_clock else []),
                   *(["waves"] if sim.environment.waves is not None else [])}
        pub = create_publishers(node, SIMULATOR_TICK, present, sensor_qos=sensor_qos)
        self.pub = pub
        self.topic = {k: p.topic_name for k, p in pub.items()}
        self.topic["tf"] = "/tf"
        self._send = {k: p.publish for k, p in pub.items()}     # bound once, called per tick
        if tf is not None:
            self._send["tf"] = tf.publish
        self.type = {k: type_name_of(p.msg_type) for k, p in pub.items()}
        self.type["tf"] = "tf2_msgs/msg/TFMessage"
        if recorder is not None:
            for p in pub.values():
                recorder.add_topic(p.topic_name, p.msg_type, p.qos_profile)

    def _nav(self, t, due, s, out) -> None:
        nav = self.nav
        if "dvl" in s:
            twist, alt = nav.pack_dvl(t, s["dvl"])
            out += [("dvl", twist), ("dvl_altitude", alt)]
        if "altimeter" in s:
            out.append(("altimeter", nav.pack_range(t, s["altimeter"])))
        if "gnss" in s:
            fix, vel = nav.pack_gnss(t, s["gnss"])
            out.append(("gnss", fix))
            if vel is not None:
                out.append(("gnss_velocity", vel))
        if "magnetometer" in s:
            out.append(("magnetometer", nav.pack_mag(t, s["magnetometer"])))

    def __call__(self, tick) -> None:
        pk, t, due, s = self.packer, tick.t, tick.due, tick.samples
        out = []
        if "clock" in due and "clock" in self.pub:
            out.append(("clock", pk.pack_clock(t)))
        if "odometry" in due:
            st = s["state"]
            out.append(("odom", pk.pack_odom(t, s["odometry"])))
            if self.tf is not None:   # the same sample as odom
                out.append(("tf", pk.pack_tf(t, s["odometry"].position,
                                             s["odometry"].quaternion)))
            out.append(("thrusters", pk.pack_thrusters(t, st.propeller_speed, st.thrust)))
            if "fins" in self.pub:
                out.append(("fins", pk.pack_fins(t, st.fin_angle)))
            if "wave_elevation" in self.pub:
                out.append(("wave_elevation", self.nav.pack_wave(t, st.position,
                                                                 self.runner.sim.wave_elevation)))
        if "imu" in due:
            out.append(("imu", pk.pack_imu(t, s["imu"])))
        if "depth" in due:
            out.append(("pressure", pk.pack_pressure(t, s["depth"])))
            out.append(("depth", pk.pack_depth(t, s["depth"])))
        if "diagnostics" in due:
            out.append(("diagnostics", self.diagnostics(t, s["state"])))
        self._nav(t, due, s, out)
        rec = None if tick.repeat else self.recorder
        tns = stamp_ns(t)
        send = self._send
        for key, msg in out:
            send[key](msg)
            if rec is None:
                continue
            if isinstance(msg, bytes):      # zero-padded CDR (the fast path)
                rec.write_cdr(self.topic[key], self.type[key], msg, tns)
            else:
                rec.write(self.topic[key], msg, tns)

    def diagnostics(self, t, st):
        r = self.runner
        ages = r.command_ages()
        timeout = r.command_timeout
        sat = r.saturated(st)   # the tick's state: no second snapshot
        sink = r.sink.health()
        timed_out = r.commands_timed_out(ages)
        # a controller that stopped leaves the vehicle idle, which is no fault: OK, said so
        msg = ("idle: the last command timed out, actuators at neutral" if timed_out else
               "paused" if r.paused else "running")
        level = 0
        if sink.get("ok", "true") != "true":
            level, msg = 2, f"backend {self.backend}: link not ok"
        values = {"sim_time": f"{t:.3f}", "vehicle": r.vehicle.name, "backend": self.backend,
                  "backend_ok": sink.get("ok", "true"),
                  "real_time_factor_target": f"{r.real_time_factor:g}",
                  "real_time_factor_achieved": f"{r.achieved_rtf():.3f}",
                  "step_period_error_p99_ms": f"{r.pacer.p99_ms():.3f}",
                  "command_age_thrusters": _age(ages["thrusters"]),
                  "command_age_fins": _age(ages["fins"]),
                  "command_age_wrench": _age(ages["wrench"]), "command_timeout": timeout,
                  "thruster_commands": " ".join(f"{v:g}" for v in r.applied_thrusters),
                  "applied_body_wrench": " ".join(f"{v:g}" for v in r.applied_wrench),
                  "saturated": ",".join(sat), "depth": f"{st.position[2]:.3f}",
                  "rejected_messages": sum(r.rejected.values()),
                  "lockstep_timeouts": r.lockstep_timeouts,
                  "command_wall_timeouts": r.wall_timeouts,
                  "lockstep_late_replies": r.late_replies, "paused": r.paused}
        if self.autopilot is not None:
            level, msg = autopilot_diagnostics(self.autopilot.status, values, level, msg)
        names = r.vehicle.actuators.thruster_names
        values.update({f"command_age_{n}": _age(a)
                       for n, a in zip(names, r.inputs.thruster_ages(r.t))})
        # commands over a limit, clamped to it (malformed ones are in rejected_messages)
        values.update({f"clamped_commands_{n}": int(c)
                       for n, c in zip(names, r.inputs.clamped_thrusters)})
        values.update({f"clamped_commands_fin_{n}": int(c) for n, c in
                       zip(r.vehicle.actuators.fin_names, r.inputs.clamped_fins)})
        if not r.allocator.direct:
            values.update(r.allocator.saturation())
        values.update({f"backend_{k}": v for k, v in sink.items() if k != "ok"})
        if self.backend != "sim":
            rep = r.report
            for i, name in enumerate(names):      # what the hardware reported (NaN: nothing)
                values[f"measured_speed_{name}"] = f"{rep.speed[i]:.3f}"
                values[f"speed_gap_{name}"] = f"{r.speed_gap[i]:.3f}"   # model - measured
                values[f"measured_current_{name}"] = f"{rep.current[i]:.3f}"
                values[f"measured_voltage_{name}"] = f"{rep.voltage[i]:.3f}"
                values[f"measured_temperature_{name}"] = f"{rep.temperature[i]:.1f}"
                values[f"report_age_{name}"] = _age(rep.age[i])
        return diagnostics(t, self.status_name, self.hardware_id, level, msg, values)
