"""MAVLink output sink: the protocol adapter for an ArduSub flight controller (pymavlink; UDP,
TCP or serial), which owns the ESCs.

The safety rules are :class:`~marine_sim.backends.sink_core.GuardedSink`'s (arm gate, stale /
link-loss / exception neutral, shaping in fractions of full scale, back-off, health keys); the
far end has arming, so link loss, an exception or an autopilot that reports itself disarmed
drop our arm too (re-arming is explicit). This module opens the connection, encodes one frame
in the configured output form, sends our HEARTBEAT and reads what comes back. The link is up
while the autopilot's HEARTBEAT is younger than ``link_timeout``.

Outputs (``MavlinkLink.output``; each thruster's ``servo`` = the SERVOn output, 1-based, as
SERVO_OUTPUT_RAW numbers it):

* ``motor_test``: MAV_CMD_DO_MOTOR_TEST per thruster and period with param1 = servo - 1
  (ArduSub passes param1 unchanged to ``AP_MotorsMatrix::output_test_num``: a 0-based motor
  index; motor n drives SERVOn under the default SERVOn_FUNCTION), param2 1 = PWM, param3
  pulse [us], param4 0.5 s, param6 2 = board order. Sent only while armed (ArduSub refuses it
  disarmed and then locks motor tests out for 2 s); ArduSub ends the test after a 500 ms
  refresh gap by disarming its motors behind its arming state (later ARMs are ACKed but
  nothing spins until a reboot), so the sink disarms explicitly, and waits for the ACK, before
  it stops refreshing. Neutral MANUAL_CONTROL rides along to feed the pilot-input failsafe
  (FS_PILOT_INPUT disarms FS_PILOT_TIMEOUT s after the last one on real hardware). When the
  motor-test session ends without our acknowledged DISARM -- ArduSub says "Motor test timed
  out!", reports itself disarmed while we drive, or the link is lost while tests run (a stall
  longer than the link timeout: ArduSub saw the 500 ms gap) -- the sink drops its arm and
  says so in ``motor_test_lost`` (health): ArduSub is then likely stuck until it reboots.
* ``rc_override``: RC_CHANNELS_OVERRIDE with the pulse on channel ``servo`` (SERVOn_FUNCTION =
  RCINn passthrough: benches only). ArduSub counts only MANUAL_CONTROL as pilot input, which
  would overwrite RC 1-10: the failsafe parameters are read and shown in health().
* ``manual_control``: through ArduSub's own mixer (stabilisation and failsafes stay in
  charge). The pulses the simulated hull's allocation asks for are solved into sticks by
  inverting ArduSub's pilot chain (:class:`~marine_sim.backends.ardusub_pilot.PilotChain`) with
  the gains read from the autopilot (PARAM_REQUEST_READ): until they are read, arming is
  refused and the sticks are neutral; what the mixer cannot produce is in health().

PX4 is not an output side for this sink: its commander handles motor / actuator tests only
while *disarmed* (test spins, never thrust under control); use the PX4 HIL/offboard paths.
"""
from __future__ import annotations

import math
import select
import threading
import time

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav2

from marine_sim.backends import ardusub_pilot as pilot
from marine_sim.backends.hardware import HardwareConfig
from marine_sim.backends.mavlink_io import open_connection, output_messages, receive
from marine_sim.backends.sink_core import LOG, GuardedSink
from marine_sim.errors import MarineSimError

ARM_ACK_TIMEOUT_S = 2.0
DISARM_ACK_TIMEOUT_S = 1.5
CLOSE_DRAIN_S = 0.2            # read on after the DISARM's ACK so the close is no TCP reset
PARAM_RETRY_S = 1.0
_SAFETY_ARMED = mav2.MAV_MODE_FLAG_SAFETY_ARMED
_SERVO_OUTPUT_RAW_ID = mav2.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW
SERVO_REPORT_INTERVAL_US = 100_000   # 10 Hz read-back of the autopilot's outputs
NEUTRAL_STICKS = (0, 0, 500, 0)
ACCEPTED = "MAV_RESULT_ACCEPTED"
MOTOR_TEST_TIMEOUT_TEXT = "Motor test timed out"    # ArduSub/motors.cpp verify_motor_test


class MavlinkSink(GuardedSink):
    """OutputSink for an ArduSub autopilot (see the module docstring)."""

    name = "mavlink"
    far_end_arming = True

    def __init__(self, hw: HardwareConfig, vehicle):
        if hw.mavlink is None:
            raise MarineSimError(f"{hw.source}: mavlink: section missing for backend mavlink")
        names = tuple(vehicle.actuators.thruster_names)
        missing = [c.name for c in hw.thrusters if c.name not in names]
        if missing:
            raise MarineSimError(f"{hw.source}: thrusters {missing}: not thrusters of vehicle "
                                 f"{vehicle.name} ({', '.join(names)})")
        super().__init__(hw, vehicle, sorted(hw.thrusters, key=lambda c: names.index(c.name)))
        self.link = hw.mavlink
        self.protocol = f"mavlink {self.link.output}"
        self.servos = [c.index for c in self.channels]
        # the pulse of a wire fraction is each thruster's ESC map, the one the hull reads
        self.escs = [vehicle.actuators.thrusters[i].esc for i in self.slots]
        self._neutral_pulses = np.array([e.neutral for e in self.escs], dtype=float)
        self._send_lock = threading.Lock()         # one writer on the connection at a time
        self._ack = threading.Condition(self._state)
        self._conn = None
        self._hb_t, self._arm_t, self.autopilot_armed = -math.inf, math.inf, False
        self._acks: dict = {}                      # command -> (result name, monotonic time)
        self._servo, self._servo_t = np.full(16, math.nan), -math.inf
        self._sent = self._neutral_pulses.copy()
        self._next_hb, self._was_up, self._param_t = 0.0, False, -math.inf
        self.params: dict = {}
        self._wanted_params = pilot.FAILSAFE_PARAMS + (
            pilot.GAIN_PARAMS + tuple(f"MOT_{s}_DIRECTION" for s in self.servos)
            if self.link.output == "manual_control" else ())
        self.chain: pilot.PilotChain | None = None
        self.mixer_error_us = 0.0
        self.disarm_ack = ""        # its answer to our last DISARM (at close or arm(False))
        self._testing = False       # motor tests sent since our last acknowledged DISARM
        self.motor_test_lost = ""   # why the motor-test session ended behind our back
        self.autopilot_says = ""                  # its last STATUSTEXT

    # ------------------------------------------------------------------ adapter hooks
    def _open_link(self, reopen: bool) -> None:
        self._conn = open_connection(self.link)
        with self._state:
            self._hb_t, self.autopilot_armed, self._was_up = -math.inf, False, False

    def _close_link(self) -> None:
        if self._testing:          # closed with motor tests running and no acknowledged DISARM
            self._lose_motor_test(
                f"the link was lost while motor tests ran (no HEARTBEAT for "
                f"{self.hw.link_timeout:g} s: the autopilot stalled or the link broke)"
                if self.link_state == "lost" else
                "the link closed before the autopilot acknowledged a DISARM")
        conn, self._conn = self._conn, None
        if conn is not None:
            conn.close()

    def _last_heard(self) -> float:
        return self._hb_t

    def _frames(self, fractions, now: float) -> list:
        conn = self._conn
        if conn is None:
            return []
        out = self.link.output
        pulses = self._neutral_pulses.copy() if fractions is None \
            else np.array([e.pulse(f) for e, f in zip(self.escs, fractions)])
        self._sent = pulses
        if out == "manual_control":
            sticks = NEUTRAL_STICKS
            if fractions is not None and self.chain is not None:
                wanted = pilot.ardusub_outputs(pulses)
                sticks, self.mixer_error_us = self.chain.sticks_for_outputs(wanted)
                # the target of the inversion: within 10 % (+2 us) of the largest pulse asked
                if self.mixer_error_us > 0.1 * pilot.ARDUSUB_SCALE_US * np.max(np.abs(wanted)) + 2:
                    self.counters["mixer_shortfalls"] += 1
            return output_messages(conn.mav, self.link, self.servos, sticks)
        if out == "motor_test":
            if not (self.armed and self.autopilot_armed):
                return []      # ArduSub refuses (and locks out) motor tests while disarmed
            self._testing = True
        return output_messages(conn.mav, self.link, self.servos, pulses)

    def _periodic(self, now: float) -> list:
        conn = self._conn
        if conn is None:
            return []
        mav, msgs = conn.mav, []
        if now >= self._next_hb:
            beat = 1.0 / self.link.heartbeat_rate
            self._next_hb = self._next_hb + beat if now - self._next_hb < beat else now + beat
            msgs.append(mav.heartbeat_encode(mav2.MAV_TYPE_GCS, mav2.MAV_AUTOPILOT_INVALID, 0, 0,
                                             mav2.MAV_STATE_ACTIVE))
        up = self.link_state == "up"
        if up and not self._was_up:
            # SERVO_OUTPUT_RAW is our read-back: ask for it rather than hope it streams
            msgs.append(self._command_msg(mav, mav2.MAV_CMD_SET_MESSAGE_INTERVAL,
                                          float(_SERVO_OUTPUT_RAW_ID),
                                          float(SERVO_REPORT_INTERVAL_US)))
            self.counters["stream_requests"] += 1
        self._was_up = up
        missing = [p for p in self._wanted_params if p not in self.params]
        if up and missing and now - self._param_t >= PARAM_RETRY_S:
            self._param_t = now
            msgs += [mav.param_request_read_encode(self.link.target_system,
                                                   self.link.target_component,
                                                   p.encode(), -1) for p in missing]
        if self.link.output == "motor_test" and self.armed:
            msgs += output_messages(mav, _manual(self.link), (), NEUTRAL_STICKS)
        return msgs

    def _transmit(self, msgs) -> None:
        with self._send_lock:
            conn = self._conn
            if conn is None:
                raise ConnectionError("connection closed")
            for msg in msgs:
                conn.mav.send(msg)
                self.counters["tx_frames"] += 1

    def _receive(self, timeout: float) -> None:
        conn = self._conn
        fd = getattr(conn, "fd", None)
        if conn is None or fd is None:
            time.sleep(timeout)
            return
        select.select([fd], [], [], timeout)
        for msg in receive(conn, self.counters):
            self._handle(msg, time.monotonic())

    def _far_end_arm(self, on: bool) -> str:
        if on and self.link.output == "manual_control" and self.chain is None:
            missing = [p for p in self._wanted_params if p not in self.params]
            return f"autopilot parameters not read yet: {', '.join(missing)}"
        result = self._command(mav2.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if on else 0.0,
                               ARM_ACK_TIMEOUT_S if on else DISARM_ACK_TIMEOUT_S)
        if on:
            if result != ACCEPTED:
                return result
            # ArduSub ACKs an ARM while it boots (outputs still at 1000 us) and in its stuck
            # state after a motor-test timeout: armed is when its HEARTBEAT says so
            with self._ack:
                armed = self._ack.wait_for(lambda: self.autopilot_armed, ARM_ACK_TIMEOUT_S)
            if not armed:
                return ("ARM acknowledged but the autopilot's HEARTBEAT does not say armed "
                        "(still booting, or stuck after a motor-test timeout: reboot it)")
            self._arm_t = time.monotonic()
            self.motor_test_lost = ""
            return ""
        self.disarm_ack = result
        if result == ACCEPTED:
            self._testing = False
        elif self._testing:
            self._lose_motor_test(f"our DISARM was answered {result}")
        if result != ACCEPTED:
            self._incident("disarm", f"DISARM not acknowledged by the autopilot ({result}): "
                           "check it is disarmed")
        return ""

    def _before_close(self) -> None:
        if self._conn is None or not math.isfinite(self._hb_t):
            return
        self._far_end_arm(False)
        if self.disarm_ack != ACCEPTED:
            LOG.warning("mavlink sink: closing without an acknowledged DISARM (%s)",
                        self.disarm_ack)
        time.sleep(CLOSE_DRAIN_S)

    def _extra_health(self) -> dict:
        now = time.monotonic()
        h = {"autopilot_armed": str(self.autopilot_armed).lower(),
             "heartbeat_age_s": "inf" if not math.isfinite(self._hb_t)
             else f"{now - self._hb_t:.3f}", "disarm_ack": self.disarm_ack,
             "autopilot_says": self.autopilot_says, "motor_test_lost": self.motor_test_lost}
        h.update({f"ack.{k}": v[0] for k, v in self._acks.items()})
        h.update({f"param.{k}": f"{v:g}" for k, v in self.params.items()})
        if self.link.output == "manual_control":
            h["mixer_error_us"] = f"{self.mixer_error_us:.1f}"
            if self.chain is not None:
                h["pilot_gain"] = f"{self.chain.scale[0]:g}"
        if "FS_PILOT_INPUT" in self.params:
            h["pilot_input_failsafe"] = (
                "off" if self.params["FS_PILOT_INPUT"] == 0 else
                f"on: disarms {self.params.get('FS_PILOT_TIMEOUT', math.nan):g} s after the "
                "last MANUAL_CONTROL" + (" (fed with neutral sticks)"
                                         if self.link.output != "rc_override" else
                                         " (rc_override does not feed it)"))
        for name, (sent, out, age) in self._servo_outputs(now).items():
            h[f"servo.{name}"] = f"sent {sent:.0f} us, reported {out:.0f} us ({age:.2f} s ago)"
        return h

    # ------------------------------------------------------------------ read-back
    def servo_outputs(self) -> dict:
        """{thruster: (sent [us], SERVO_OUTPUT_RAW of its servo [us], age [s])}; NaN/inf when
        nothing was sent or reported."""
        with self._state:
            return self._servo_outputs(time.monotonic())

    def _servo_outputs(self, now: float) -> dict:
        return {c.name: (float(self._sent[k]), float(self._servo[c.index - 1])
                         if c.index <= 16 else math.nan, now - self._servo_t)
                for k, c in enumerate(self.channels)}

    def servo_reading(self) -> tuple:
        """(SERVO_OUTPUT_RAW servo1..16 [us], age [s]) as last reported."""
        with self._state:
            return self._servo.copy(), time.monotonic() - self._servo_t

    def read(self):
        """No ESC telemetry over this path: only the age of the servo read-back per thruster."""
        rep = super().read()
        rep.age[self.slots] = time.monotonic() - self._servo_t
        return rep

    # ------------------------------------------------------------------ messages in
    def _handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            self.counters["rx_malformed"] += 1
            return
        self.counters["rx_frames"] += 1
        if msg.get_srcSystem() != self.link.target_system:
            return
        with self._state:
            if kind == "HEARTBEAT" and msg.get_srcComponent() == self.link.target_component \
                    and msg.type != mav2.MAV_TYPE_GCS:
                self._hb_t = now
                self.autopilot_armed = bool(msg.base_mode & _SAFETY_ARMED)
                self._ack.notify_all()
                if self.armed and not self.autopilot_armed and now > self._arm_t:
                    if self._testing:
                        self._lose_motor_test("the autopilot reports its motors disarmed "
                                              "while we drove them")
                    self.drop_arm("autopilot reports disarmed")
            elif kind == "SERVO_OUTPUT_RAW" and msg.port == 0:
                self._servo[:] = [getattr(msg, f"servo{k}_raw", 0) for k in range(1, 17)]
                self._servo_t = now
            elif kind == "COMMAND_ACK":
                name = mav2.enums["MAV_RESULT"].get(msg.result)
                self._acks[msg.command] = (name.name if name else str(msg.result), now)
                if msg.command == mav2.MAV_CMD_DO_MOTOR_TEST and msg.result != 0:
                    self.counters["motor_test_denied"] += 1
                self._ack.notify_all()
            elif kind == "STATUSTEXT":             # why ArduSub refused something, in its words
                text = msg.text.decode(errors="replace") if isinstance(msg.text, bytes) \
                    else str(msg.text)
                self.autopilot_says = text.rstrip("\0")
                if MOTOR_TEST_TIMEOUT_TEXT in self.autopilot_says and self._testing:
                    self._lose_motor_test(f'the autopilot said "{self.autopilot_says}"')
                    self.drop_arm("autopilot ended the motor test")
            elif kind == "PARAM_VALUE":
                pid = msg.param_id.decode() if isinstance(msg.param_id, bytes) else msg.param_id
                if pid in self._wanted_params and math.isfinite(msg.param_value):
                    self.params[pid] = float(msg.param_value)
                    self._update_chain()

    def _lose_motor_test(self, why: str) -> None:
        """The motor-test session ended without our acknowledged DISARM: ArduSub 4.1 then has
        its motors disarmed behind its arming state (a DISARM is refused, an ARM acknowledged
        without spinning) until it reboots; since ArduPilot d5ec5f1dfc (2021-10,
        ArduSub/motors.cpp ``verify_motor_test``: ``AP::arming().disarm(MOTORTEST)``) the
        timeout disarms fully. Said once, plainly; the caller drops our arm (the
        link loss and our own DISARM have already)."""
        self._testing = False
        self.counters["motor_test_lost"] += 1
        self.motor_test_lost = (f"motor test ended behind our back: {why}. ArduSub ends a "
                                "motor test 500 ms after the last one it received. ArduSub 4.1 "
                                "and older then disarm their motors without clearing the "
                                "arming state (HEARTBEAT still armed): nothing spins now, a DISARM "
                                "is refused and a new ARM may be acknowledged without spinning "
                                "until the autopilot reboots. Reboot it if its HEARTBEAT still "
                                "says armed; newer ArduSub (ArduPilot d5ec5f1dfc, 2021-10) "
                                "disarms fully and can be armed again.")
        self._incident("motor_test_lost", self.motor_test_lost)

    def _update_chain(self) -> None:
        if self.link.output == "manual_control" and self.chain is None \
                and all(p in self.params for p in self._wanted_params):
            self.chain = pilot.PilotChain.from_params(self.link.frame, self.servos, self.params)

    # ------------------------------------------------------------------ commands
    def _command_msg(self, mav, command: int, p1: float, p2: float = 0.0):
        return mav.command_long_encode(self.link.target_system, self.link.target_component,
                                       command, 0, p1, p2, 0, 0, 0, 0, 0)

    def _command(self, command: int, p1: float, wait: float, p2: float = 0.0) -> str:
        """COMMAND_LONG to the autopilot; the COMMAND_ACK result name ('timeout' if none)."""
        t0 = time.monotonic()
        conn = self._conn
        if conn is None:
            return "no connection"
        try:
            self._transmit([self._command_msg(conn.mav, command, p1, p2)])
        except Exception as exc:  # noqa: BLE001 -- reported as the result
            return f"send failed: {exc}"
        with self._ack:
            ok = self._ack.wait_for(lambda: self._acks.get(command, ("", -1.0))[1] >= t0, wait)
            return self._acks[command][0] if ok else "timeout"

    def local_address(self):
        """(host, port) our socket is bound to (UDP/TCP), else None."""
        try:
            return self._conn.port.getsockname()
        except (OSError, AttributeError):
            return None


def _manual(link):
    """``link`` as seen by the MANUAL_CONTROL encoder (same target, manual_control form)."""
    from dataclasses import replace
    return replace(link, output="manual_control")
