"""Bench commands for real thrusters: ``thruster-test`` and ``hardware-check``.

``register(sub)`` adds both to an argparse sub-parser set (``marine-sim`` hooks it in);
``python -m marine_sim.cli.hardware ...`` runs them without the main CLI.

* ``thruster-test HARDWARE --thruster NAME (--thrust N | --rpm R | --pwm P) --duration S
  --arm [--connection C]``: spins one thruster through the backward chain (``setpoints_for_commands``), says
  when the thruster's limits or the channel's ``max_magnitude`` clip the command, prints
  commanded vs measured every 0.5 s, and stops at neutral at the end, on Ctrl-C (SIGINT) or
  SIGTERM. Without ``--arm`` it refuses (exit 2). It says what went out: exit 1 with a plain
  message when the link was lost while driving (a write error, an adapter unplugged, the
  ESCs silent: it stops driving at once and says how long it drove and what failed) or when
  not every closing neutral frame could be written (the ESC then holds its last command
  until its own timeout). Over MAVLink it also checks what the autopilot did: every
  COMMAND_ACK accepted, the autopilot armed, SERVO_OUTPUT_RAW of the chosen output at the
  pulse sent and every other driven output at neutral; exit 1 when any of them disagrees, or
  when the sink's arm drops during the test (link lost, the autopilot disarmed or ended its
  motor test: then the run stops at once and says so). A run stopped by SIGINT / SIGTERM
  exits 130 / 143 (128 + the signal) once neutral is out, or 1 when the checks above failed.
  ``--connection`` replaces the hardware file's MAVLink connection (a bare ArduSub SITL
  serves TCP 5760, not the ``udpin:...:14550`` the shipped files listen on).
* ``hardware-check HARDWARE``: listens for a few seconds and lists what answers (DroneCAN
  nodes and ESC indices, VESC controller ids, with their status). Values outside the
  thruster's plausible limits (:func:`~marine_sim.runtime.sink.plausible_report`, the sinks'
  rule) are withheld and flagged, never printed as a measurement; another node commanding
  the ESCs, or using our DroneCAN node id, is flagged too (exit 1 for either). It sends
  nothing.
"""
from __future__ import annotations

import dataclasses
import math
import signal
import sys
import threading
import time


from marine_sim.cli.entry import module_main
from marine_sim.errors import MarineSimError

TELEMETRY_PERIOD = 0.5   # [s]
LINK_WAIT = 5.0          # [s] for the ESCs / the autopilot to answer before arming


def register(sub) -> None:
    """Add ``thruster-test`` and ``hardware-check`` to ``sub`` (argparse sub-parsers)."""
    p = sub.add_parser("thruster-test", help="spin one real thruster (needs --arm)",
                       description="Spin one thruster of a hardware file through the "
                                   "backward chain; neutral at the end, on Ctrl-C or SIGTERM.")
    p.add_argument("hardware", help="hardware file (path or shipped name)")
    p.add_argument("--thruster", required=True, help="thruster name from the vehicle file")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--thrust", type=float, help="force on the hull [N]")
    group.add_argument("--rpm", type=float, help="propeller speed [rev/min]")
    group.add_argument("--pwm", type=float, help="ESC pulse [us]")
    p.add_argument("--duration", type=float, default=3.0, help="[s] (default 3)")
    p.add_argument("--arm", action="store_true", help="really send non-neutral commands")
    _link_options(p)
    p.set_defaults(func=run_thruster_test)

    p = sub.add_parser("hardware-check", help="list the ESCs answering on the bus (sends "
                                              "nothing)")
    p.add_argument("hardware", help="hardware file (path or shipped name)")
    p.add_argument("--listen", type=float, default=3.0, help="[s] listening time (default 3)")
    _link_options(p)
    p.set_defaults(func=run_hardware_check)


def _link_options(p) -> None:
    p.add_argument("--interface", help="override can.interface (virtual, slcan, socketcan...)")
    p.add_argument("--channel", help="override can.channel (e.g. a serial device for slcan)")
    p.add_argument("--bitrate", type=int, help="override can.bitrate [bit/s]")
    p.add_argument("--connection", help="override mavlink.connection (a pymavlink connection "
                                        "string, e.g. tcp:127.0.0.1:5760 for a bare ArduSub "
                                        "SITL, udpin:0.0.0.0:14550, /dev/ttyACM0)")


def _load(args):
    from marine_sim.backends.hardware import load_hardware
    from marine_sim.vehicle.file import load_vehicle

    hw = load_hardware(args.hardware)
    if hw.backend == "can":
        overrides = {k: getattr(args, k) for k in ("interface", "channel", "bitrate")
                     if getattr(args, k) is not None}
        hw = dataclasses.replace(hw, can=dataclasses.replace(hw.can, **overrides))
    elif args.interface or args.channel or args.bitrate is not None:
        raise MarineSimError("--interface/--channel/--bitrate apply to backend can only")
    connection = getattr(args, "connection", None)
    if connection is not None:
        if hw.mavlink is None:
            raise MarineSimError("--connection applies to backend mavlink only")
        if not connection.strip():
            raise MarineSimError("--connection: a pymavlink connection string, e.g. "
                                 "tcp:127.0.0.1:5760")
        hw = dataclasses.replace(hw, mavlink=dataclasses.replace(hw.mavlink,
                                                                 connection=connection))
    return hw, load_vehicle(hw.vehicle_path or hw.vehicle)


def one_thruster_setpoints(act, index: int, mode: str, value: float):
    """Setpoints with thruster ``index`` at ``value`` (unit of ``mode``) through the backward
    chain, every other thruster at neutral."""
    from marine_sim.runtime.setpoints import neutral_setpoints, setpoints_for_commands
    from marine_sim.actuators import inverse

    commands = [inverse.esc_neutral(act, i) if mode == "pwm" else 0.0
                for i in range(act.n_thrusters)]
    commands[index] = value
    sp = setpoints_for_commands(act, commands, mode)
    base = neutral_setpoints(act)
    fields = {}
    for f in dataclasses.fields(base):
        if f.name not in ("armed", "expires"):
            arr = getattr(base, f.name).copy()
            arr[index] = getattr(sp, f.name)[index]
            fields[f.name] = arr
    return dataclasses.replace(base, armed=True, **fields)


class _StopFlag:
    """Set by SIGINT / SIGTERM (``signum`` says which); restores the previous handlers on
    exit."""

    def __init__(self):
        self.event = threading.Event()
        self.signum = 0
        self._old = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, _frame) -> None:
        self.signum = self.signum or signum
        self.event.set()

    def __exit__(self, *exc):
        for sig, handler in self._old.items():
            signal.signal(sig, handler)


def run_thruster_test(args) -> int:
    if not args.arm:
        print("thruster-test: refusing to spin a thruster without --arm (this drives real "
              "hardware; check the propeller is clear, then add --arm)", file=sys.stderr)
        return 2
    from marine_sim.backends import make_sink

    hw, vehicle = _load(args)
    act = vehicle.actuators
    if args.thruster not in [ch.name for ch in hw.thrusters]:
        raise MarineSimError(f"{hw.source}: no channel for thruster {args.thruster!r}; "
                             f"mapped: {', '.join(ch.name for ch in hw.thrusters)}")
    if hw.mavlink is not None and hw.mavlink.output == "manual_control":
        raise MarineSimError(f"{hw.source}: thruster-test spins one thruster; output "
                             "manual_control goes through the autopilot's mixer, which moves "
                             "several (use motor_test or rc_override)")
    index = act.thruster_names.index(args.thruster)
    mode, value = next((m, getattr(args, m)) for m in ("thrust", "rpm", "pwm")
                       if getattr(args, m) is not None)
    sp = one_thruster_setpoints(act, index, mode, value)
    print(f"thruster-test {args.thruster} on {_where(hw)}: {mode} {value:g} -> "
          f"thrust {sp.thrust[index]:.2f} N, speed {sp.speed[index]:.2f} rev/s "
          f"({60 * sp.speed[index]:.0f} rpm), unit {sp.unit[index]:+.4f}, "
          f"duty {sp.duty[index]:+.4f}, current {sp.current[index]:.2f} A", flush=True)
    for line in clipping(hw, act, index, mode, value, sp):
        print(f"clipped: {line}", flush=True)
    sink = make_sink(hw, vehicle)
    try:
        sink.open(strict=True)
    except Exception as exc:  # noqa: BLE001 -- any interface error: one clear line
        raise MarineSimError(f"cannot open {_where(hw)}: {exc}") from None
    period = 1.0 / hw.command_rate
    problems = []
    stop = _StopFlag()
    t_armed = math.nan
    try:
        with stop:
            _arm_when_up(sink, hw, stop.event)
            if not stop.event.is_set():
                t_armed = time.monotonic()
                problems = _spin(sink, sp, index, args.duration, period, stop.event)
                if hw.mavlink and not problems and not _link_lost(sink):
                    problems = _verify(sink, sp, args.thruster, period, stop.event)
    finally:
        sink.close()
    closing = sink.health()
    problems = problems + link_problems(closing, sink, t_armed)
    sent, repeats = (int(x) for x in closing["close_neutral"].split("/"))
    print(f"stopped: neutral {'sent' if sent == repeats else 'NOT sent'} ({sent} of {repeats} "
          "closing frames went out), " + ("link closed" if hw.mavlink is None else
                                          f"DISARM {closing.get('disarm_ack') or 'not sent'}"),
          flush=True)
    if hw.mavlink is not None and closing.get("motor_test_lost") \
            and closing["motor_test_lost"] not in problems:
        problems.insert(0, closing["motor_test_lost"])
    if hw.mavlink is not None and closing.get("disarm_ack") not in ("MAV_RESULT_ACCEPTED",):
        problems.append(f"the closing DISARM was not acknowledged "
                        f"({closing.get('disarm_ack') or 'not sent'}): check the autopilot")
    if problems:
        print("thruster-test FAILED: " + "; ".join(problems), file=sys.stderr, flush=True)
        return 1
    if stop.signum:
        print(f"thruster-test: stopped by {signal.Signals(stop.signum).name}", flush=True)
        return 128 + stop.signum
    return 0


def _link_lost(sink) -> bool:
    """The link left "up" or a send failed since the sink opened."""
    return bool(sink.counters["link_losses"] or sink.counters["tx_errors"])


def link_problems(health: dict, sink, t_armed: float) -> list:
    """What did not go out, from the sink's health after close(): the link lost while
    driving (how long after arming, the last frame that went out, how many sends / opens
    failed), and closing neutral frames that could not be written."""
    out = []
    losses, tx_errors = int(health.get("link_losses", 0)), int(health.get("tx_errors", 0))
    open_errors = int(health.get("open_errors", 0))
    if losses or tx_errors:
        last = sink.last_sent - t_armed if math.isfinite(t_armed) else math.nan
        out.append(f"the link was lost {losses} time(s) while driving ({health['last_error']}); "
                   f"{tx_errors} send(s) and {open_errors} reopen(s) failed; the last frame "
                   f"went out {last:.2f} s after arming; neutral was sent while the link was "
                   "down only where a frame could still be written")
    sent, repeats = (int(x) for x in health["close_neutral"].split("/"))
    if sent == 0:
        out.append(f"none of the {repeats} closing neutral frames could be written: the ESC "
                   "(or autopilot) holds the last command it received until its own command "
                   "timeout (if it has one); check the thruster by hand")
    elif sent < repeats:
        out.append(f"only {sent} of {repeats} closing neutral frames could be written")
    return out


def clipping(hw, act, index, mode, value, sp) -> list:
    """Why what goes on the wire is less than asked: the thruster's own limits (the backward
    chain saturates at its speed / voltage / pulse range) and the channel's max_magnitude."""
    from marine_sim.backends.shaping import wire_fractions

    out = []
    got = {"thrust": sp.thrust[index], "rpm": 60.0 * sp.speed[index], "pwm": sp.pwm[index]}[mode]
    unit = {"thrust": "N", "rpm": "rpm", "pwm": "us"}[mode]
    if math.isfinite(got) and abs(got - value) > 1e-6 * max(1.0, abs(value)):
        out.append(f"asked {value:g} {unit}, the thruster's limits give {got:.4g} {unit}")
    k = next(k for k, ch in enumerate(hw.thrusters) if ch.name == act.thruster_names[index])
    ch = hw.thrusters[k]
    f = float(wire_fractions(sp, [ch], [index])[0])
    if math.isfinite(f) and abs(f) > ch.max_magnitude:
        out.append(f"{ch.name}.max_magnitude {ch.max_magnitude:g} limits the wire to "
                   f"{ch.max_magnitude:g} of full scale "
                   f"({_full_scale_text(ch, act.thrusters[index].esc)}); the chain "
                   f"asks {abs(f):.3f}")
    return out


def _full_scale_text(ch, esc) -> str:
    if ch.command == "rpm":
        return f"{ch.max_magnitude * ch.full_scale:.0f} rpm"
    if ch.command == "pwm":      # the vehicle's ESC map, as the wire applies it
        return f"{esc.pulse(-ch.max_magnitude):.0f}..{esc.pulse(ch.max_magnitude):.0f} us"
    if ch.command == "current":
        return f"{ch.max_magnitude * ch.full_scale:.3g} A"
    return f"{ch.command} {ch.max_magnitude:g}"


READBACK_TOLERANCE_US = 5.0
READBACK_WAIT = 1.0      # [s] still commanding, for the read-back to catch up (10 Hz stream)


def _verify(sink, sp, name, period, stop) -> list:
    """Keep commanding up to READBACK_WAIT s until the autopilot's read-back agrees; what
    still disagrees then."""
    end = time.monotonic() + READBACK_WAIT
    while True:
        problems = readback_problems(sink, name)
        if not problems or time.monotonic() > end or stop.is_set():
            sent, out, _age = sink.servo_outputs()[name]
            print(f"read-back: {name} sent {sent:.0f} us, autopilot reports {out:.0f} us",
                  flush=True)
            return problems
        sink.write(sp, 0.0)
        stop.wait(period)


def readback_problems(sink, name: str) -> list:
    """What the autopilot did that disagrees with what was sent: refused commands, not armed,
    the chosen output not at its pulse or another driven output not at neutral."""
    h, problems = sink.health(), []
    # ArduSub refuses motor tests silently in its first 2 s and 10 s after a session: what
    # counts is whether it takes them now
    if h.get("ack.209", "MAV_RESULT_ACCEPTED") != "MAV_RESULT_ACCEPTED":
        problems.append(f"the autopilot refused the motor tests (COMMAND_ACK "
                        f"{h.get('ack.209')}; {h.get('motor_test_denied', '0')} refused in all; "
                        f"it said: {h.get('autopilot_says') or 'nothing'})")
    if h.get("autopilot_armed") != "true":
        problems.append("the autopilot does not report itself armed (HEARTBEAT)")
    outputs = sink.servo_outputs()
    for k, (other, (sent, out, age)) in enumerate(outputs.items()):
        servo = sink.channels[k].index
        target = sent if other == name else sink.escs[k].neutral
        if not math.isfinite(out) or age > 1.0:
            problems.append(f"no SERVO_OUTPUT_RAW read-back of SERVO{servo} ({other})")
            break
        if abs(out - target) > READBACK_TOLERANCE_US:
            what = "sent" if other == name else "should be neutral"
            problems.append(f"SERVO{servo} ({other}) reports {out:.0f} us, {what} {target:.0f} us")
    return problems


def _arm_when_up(sink, hw, stop) -> None:
    """Wait (up to LINK_WAIT s) for the ESCs / the autopilot to answer, then arm; a clear
    error with the sink's health if either fails. Neutral is on the wire meanwhile."""
    end = time.monotonic() + LINK_WAIT
    while sink.health().get("link") != "up" and not stop.is_set():
        if time.monotonic() > end:
            raise MarineSimError(f"no answer on {_where(hw)} within {LINK_WAIT:g} s "
                                 f"(nothing was armed): {_brief(sink.health())}")
        stop.wait(0.05)
    if stop.is_set():
        return
    sink.arm(True)
    if not sink.armed:
        raise MarineSimError(f"arming failed on {_where(hw)}: {_brief(sink.health())}")


def _state(health: dict) -> str:
    """Why the wire is neutral ("driving" when it is not)."""
    reason = health.get("neutral_reason", "")
    return "driving" if reason == "none" else f"neutral: {reason}"


def _brief(health: dict) -> str:
    keys = ("link", "silent", "last_error", "arm_failure", "disarm_reason")
    return ", ".join(f"{k} {health[k]}" for k in keys if health.get(k))


def _spin(sink, sp, index, duration, period, stop) -> list:
    """Drive for ``duration`` s; stops at once, and for good, when the link is lost (a
    reconnected adapter must not start a propeller again behind the operator's back: what
    went out is reported after close) or when the sink's arm is dropped under it (the
    autopilot disarmed or ended the motor test: returned as the problem)."""
    t0 = time.monotonic()
    next_print = t0
    while not stop.is_set():
        now = time.monotonic()
        if now - t0 >= duration:
            break
        if not sink.armed:
            h = sink.health()
            print(f"t {now - t0:5.2f} s  stopped: no longer armed ({h.get('disarm_reason')}); "
                  "nothing is driven", flush=True)
            return [h.get("motor_test_lost") or
                    f"the test stopped after {now - t0:.2f} s: disarmed "
                    f"({h.get('disarm_reason')}; {_brief(h)})"]
        if _link_lost(sink):       # what went out is said after close (link_problems)
            print(f"t {now - t0:5.2f} s  link lost ({sink.last_error}): stopping", flush=True)
            return []
        sink.write(sp, now - t0)
        if now >= next_print:
            next_print += TELEMETRY_PERIOD
            print(f"t {now - t0:5.2f} s  {_telemetry(sink, sp, index)}", flush=True)
        stop.wait(period)
    return []


def _telemetry(sink, sp, index) -> str:
    h, name = sink.health(), sink.thruster_names[index]
    if hasattr(sink, "servo_outputs"):       # MAVLink: the autopilot's read-back, not speed
        sent, out, age = sink.servo_outputs()[name]
        spinning = "" if h.get("autopilot_armed") == "true" else "  NOT SPINNING: the " \
            "autopilot reports its motors disarmed"
        return (f"sent {sent:6.0f} us  reported {out:6.0f} us ({min(age, 99.0):5.3f} s ago)  "
                f"link {h['link']} ({_state(h)}, autopilot armed {h.get('autopilot_armed')})"
                f"{spinning}")
    r = sink.read()
    return (f"cmd {sp.speed[index]:7.2f} rev/s  measured {r.speed[index]:7.2f} rev/s  current "
            f"{r.current[index]:6.2f} A  age {min(r.age[index], 99.0):5.3f} s  link "
            f"{h['link']} ({_state(h)})")


def run_hardware_check(args) -> int:
    from marine_sim.backends.can_sink import make_codec, open_bus

    hw, vehicle = _load(args)
    if hw.backend != "can":
        raise MarineSimError(f"{hw.source}: hardware-check lists CAN buses; backend is "
                             f"{hw.backend}")
    codec = make_codec(hw)
    try:
        bus = open_bus(hw.can)
    except Exception as exc:  # noqa: BLE001
        raise MarineSimError(f"cannot open {_where(hw)}: {exc}") from None
    print(f"hardware-check: listening {args.listen:g} s on {_where(hw)} "
          f"({hw.can.protocol}); sending nothing", flush=True)
    escs, nodes, counts, conflicts = {}, {}, {}, {}
    check = StatusCheck(hw, vehicle.actuators)
    try:
        end = time.monotonic() + args.listen
        while (left := end - time.monotonic()) > 0:
            msg = bus.recv(timeout=left)
            if msg is None:
                continue
            d = codec.decode(msg, time.monotonic())
            counts[d.kind] = counts.get(d.kind, 0) + 1
            if d.kind == "status":
                merged = escs.setdefault(d.status.esc_id, {"frames": 0, "implausible": {}})
                merged["frames"] += 1
                for k, v in check.fields(d.status).items():
                    if isinstance(v, str):
                        merged["implausible"][k] = v
                        merged.pop(k, None)
                    elif not (isinstance(v, float) and math.isnan(v)):
                        merged[k] = v
                        merged["implausible"].pop(k, None)
            elif d.kind == "node":
                nodes[d.node.node_id] = d.node
            elif d.kind in ("command", "conflict"):
                conflicts.setdefault(d.reason.split(":")[0], d.reason)
    finally:
        bus.shutdown()
    _print_check(hw, escs, nodes, counts, conflicts)
    return 1 if conflicts or any(e["implausible"] for e in escs.values()) else 0


class StatusCheck:
    """An ESC status as hardware-check shows it: the fields of the frame, with each report
    value the sinks would drop (:func:`~marine_sim.runtime.sink.plausible_report` on the
    thruster the hardware file maps to that ESC) replaced by the text that says why."""

    FIELD = {"rpm": "speed", "current": "current", "voltage": "voltage",
             "temperature": "temperature"}

    def __init__(self, hw, act):
        from marine_sim.runtime.sink import ReportLimits

        self.limits = ReportLimits.of(act)
        self.channels = {ch.index: (ch, act.thruster_names.index(ch.name))
                         for ch in hw.thrusters}

    def fields(self, status) -> dict:
        from marine_sim.backends.can_sink import report_values
        from marine_sim.runtime.sink import plausible_report

        out = dataclasses.asdict(status)
        if status.esc_id not in self.channels:
            return out
        ch, slot = self.channels[status.esc_id]
        checked = plausible_report(self.limits, slot, **report_values(status, ch))
        for field, name in self.FIELD.items():
            if checked[name] is None:
                out[field] = (f"{field} {out[field]:g} IMPLAUSIBLE for {ch.name}, withheld "
                              f"({self._bound(name, slot)})")
        return out

    def _bound(self, name: str, slot: int) -> str:
        from marine_sim.runtime.sink import TEMPERATURE_RANGE_K

        if name == "temperature":
            return f"outside {TEMPERATURE_RANGE_K[0]:g}..{TEMPERATURE_RANGE_K[1]:g} K"
        if name == "voltage":
            return f"outside 0..{self.limits.voltage[slot]:g} V"
        if name == "speed":
            return f"beyond {60 * self.limits.speed[slot]:.0f} rpm"
        return f"beyond {self.limits.current[slot]:g} A"


def _print_check(hw, escs, nodes, counts, conflicts) -> None:
    names = {ch.index: ch.name for ch in hw.thrusters}
    for text in conflicts.values():
        print(f"WARNING: {text}", flush=True)
    for node in sorted(nodes.values(), key=lambda n: n.node_id):
        print(f"node {node.node_id}: uptime {node.uptime} s, health {node.health}, "
              f"mode {node.mode}")
    for esc_id in sorted(escs):
        e = escs[esc_id]
        fields = ", ".join(f"{k} {e[k]:g}" for k in ("rpm", "current", "voltage",
                                                       "temperature", "error_count", "duty")
                           if k in e)
        wild = "; ".join(e["implausible"].values())
        print(f"esc {esc_id} ({names.get(esc_id, 'not in the hardware file, values unchecked')}"
              f"): from {e.get('source')}, {e['frames']} frames; {fields}"
              + (f"; {wild}" if wild else ""))
    missing = [f"{ch.name} (index {ch.index})" for ch in hw.thrusters if ch.index not in escs]
    print(f"frames: {counts or 'none'}")
    print(f"missing: {', '.join(missing) if missing else 'none'}", flush=True)


def _where(hw) -> str:
    return f"{hw.can.interface}:{hw.can.channel}" if hw.can else hw.mavlink.connection


def main(argv=None) -> int:
    return module_main(register, "python -m marine_sim.cli.hardware", argv)


if __name__ == "__main__":
    raise SystemExit(main())
