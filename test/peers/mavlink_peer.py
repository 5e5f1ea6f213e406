"""A pymavlink peer on 127.0.0.1 that plays ArduSub 4.1's side of a GCS link (test helper).

Written from the firmware (ArduSub/motors.cpp, joystick.cpp, control_manual.cpp,
GCS_Mavlink.cpp, AP_Motors6DOF.cpp, Parameters.cpp) and checked against the recordings of
the real binary in test/data/traces/ (test_mavlink_peer_conformance.py); it shares
no code with marine_sim:

* HEARTBEAT as MAV_TYPE_SUBMARINE with SAFETY_ARMED while the *motors* are armed. ArduSub
  keeps two states: AP_Arming's and the motors'. ARM/DISARM (COMMAND_LONG 400) change both,
  ACK after the change. A motor test that times out disarms only the motors: a later DISARM
  is FAILED, a later ARM ACCEPTED without arming the motors (the stuck state of the traces).
* MAV_CMD_DO_MOTOR_TEST: param1 a **0-based** motor index (0..7 with FRAME_CONFIG 2), needs
  armed motors, param6 board order, PWM or percent throttle; FAILED (4) otherwise. A test
  writes only its own output; outputs hold until the session ends 500 ms after the last test
  (all back to 1500, motors disarmed, 10 s cooldown for the next session). Starting one while
  disarmed locks initialisation out for 2 s.
* MANUAL_CONTROL from the GCS (sysid 255) to us: the pilot chain (gain from JS_GAIN_DEFAULT,
  JS_THR_GAIN, ACRO_YAW_P) into the vectored 6-DOF mixer with MOT_n_DIRECTION, pulses
  1500 + 400 out on SERVO1..8 while armed and not in a motor test; it feeds the pilot-input
  failsafe (``pilot_failsafe``: on real hardware FS_PILOT_INPUT disarms FS_PILOT_TIMEOUT s
  after the last one; compiled out in SITL, so off by default).
* RC_CHANNELS_OVERRIDE on passthrough outputs (SERVOn_FUNCTION = RCINn): the pulse goes
  straight to servo n (bench set-up).
* PARAM_REQUEST_READ by name -> PARAM_VALUE (no answer for an unknown name, as ArduPilot).
* SERVO_OUTPUT_RAW (port 0, servo 1-16) at ``servo_rate`` or the SET_MESSAGE_INTERVAL asked.
``heartbeat_enabled = False`` silences it; ``stall(s)`` freezes it for s seconds as SIGSTOP
freezes SITL (nothing read, nothing sent; on resume its timers run first, so a motor test
older than 500 ms times out -- with the STATUSTEXT "Motor test timed out!" of the traces --
before the messages queued meanwhile are read).
"""
from __future__ import annotations

import collections
import select
import threading
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

NEUTRAL = 1500
ARMED_FLAG = mav2.MAV_MODE_FLAG_SAFETY_ARMED
BASE_MODE = (mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav2.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
             | mav2.MAV_MODE_FLAG_STABILIZE_ENABLED)
MANUAL_MODE = 19
ACCEPTED, FAILED = mav2.MAV_RESULT_ACCEPTED, mav2.MAV_RESULT_FAILED
# AP_Motors6DOF.cpp SUB_FRAME_VECTORED_6DOF: (roll, pitch, yaw, throttle, forward, lateral)
VECTORED_6DOF = [(0, 0, 1, 0, -1, 1), (0, 0, -1, 0, -1, -1), (0, 0, -1, 0, 1, 1),
                 (0, 0, 1, 0, 1, -1), (1, -1, 0, -1, 0, 0), (-1, -1, 0, -1, 0, 0),
                 (1, 1, 0, -1, 0, 0), (-1, 1, 0, -1, 0, 0)]
DEFAULT_PARAMS = {"JS_GAIN_DEFAULT": 0.5, "JS_GAIN_MIN": 0.25, "JS_GAIN_MAX": 1.0,
                  "JS_GAIN_STEPS": 4, "JS_THR_GAIN": 1.0, "ACRO_YAW_P": 3.375,
                  "FS_PILOT_INPUT": 1, "FS_PILOT_TIMEOUT": 3.0, "FRAME_CONFIG": 2,
                  **{f"MOT_{n}_DIRECTION": 1 for n in range(1, 9)}}


def constrain(v, lo, hi):
    return max(lo, min(hi, v))


def ardusub_manual_control_rc(x: int, y: int, z: int, r: int, gain: float = 0.5,
                              throttle_gain: float = 1.0) -> dict:
    """RC channels 3..6 [us] that ArduSub makes of MANUAL_CONTROL (joystick.cpp):
    rpyScale = 0.4 gain, throttleScale = 0.8 gain JS_THR_GAIN; clamped to 1100..1900."""
    rpy, thr = 0.4 * gain, 0.8 * gain * throttle_gain
    clamp = lambda v: int(constrain(v, 1100, 1900))   # noqa: E731
    return {3: clamp(z * thr + 1500 - 500 * thr), 4: clamp(1500 + r * rpy),
            5: clamp(1500 + x * rpy), 6: clamp(1500 + y * rpy)}


def ardusub_motor_pulses(rc: dict, params: dict) -> list:
    """SERVO1..8 [us] of the vectored 6-DOF mixer for RC 3..6 (control_manual.cpp: norm inputs,
    yaw x ACRO_YAW_P / 3.375; AP_Motors6DOF::output_armed_stabilizing_vectored_6dof)."""
    norm = lambda us: constrain((us - 1500) / 400, -1.0, 1.0)   # noqa: E731
    throttle, yaw = norm(rc[3]), norm(rc[4]) * params["ACRO_YAW_P"] / 3.375
    forward, lateral = norm(rc[5]), norm(rc[6])
    rpt = [throttle * m[3] for m in VECTORED_6DOF]
    yfl = [yaw * m[2] + forward * m[4] + lateral * m[5] for m in VECTORED_6DOF]
    rpt_max, yfl_max = max([1.0] + [abs(v) for v in rpt]), max([1.0] + [abs(v) for v in yfl])
    out = []
    for n in range(8):
        thrust = constrain(params[f"MOT_{n + 1}_DIRECTION"] * (rpt[n] / rpt_max
                                                              + yfl[n] / yfl_max), -1.0, 1.0)
        out.append(int(constrain(1500 + thrust * 400, 1100, 1900)))
    return out


class ArduSubPeer:
    """Run with ``start()``; it listens on 127.0.0.1:``port`` (``udpin``, or ``tcpin`` for
    ``transport="tcp"``, like SITL's TCP 5760); port 0 picks a free one."""

    def __init__(self, sysid: int = 1, compid: int = 1, heartbeat_rate: float = 10.0,
                 servo_rate: float = 20.0, transport: str = "udp", port: int = 0,
                 params: dict | None = None, pilot_failsafe: bool = False):
        self.conn = mavutil.mavlink_connection(f"{transport}in:127.0.0.1:{port}",
                                               source_system=sysid, source_component=compid)
        self.conn.first_byte = False
        self.conn.mav = mav2.MAVLink(self.conn, srcSystem=sysid, srcComponent=compid)
        self.conn.mav.robust_parsing = True
        self.port = (self.conn.listen if transport == "tcp" else self.conn.port).getsockname()[1]
        self.sysid, self.compid = sysid, compid
        self.heartbeat_rate, self.servo_rate = heartbeat_rate, servo_rate
        self.params = {**DEFAULT_PARAMS, **(params or {})}
        self.pilot_failsafe = pilot_failsafe
        self.heartbeat_enabled = True
        self.refuse_arm = False
        self.unanswered: set = set()           # parameters it does not answer for
        self.arming_armed = False              # AP_Arming's state
        self.motors_armed = False              # the motors' state (the HEARTBEAT's)
        self.motor_test = False
        self.gain = self._boot_gain()
        self.servo = [NEUTRAL] * 8 + [0] * 8
        self._last_motor_test = self._test_fail = self._init_fail = -1e9
        self._last_pilot = -1e9
        self.manual_rc = {}
        self.failsafe_disarms = 0
        self._stalled_until = -1e9
        self.log = collections.deque(maxlen=200_000)   # (monotonic receive time, message)
        self.bad = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ardusub-peer", daemon=True)

    @property
    def armed(self) -> bool:
        return self.motors_armed

    def _boot_gain(self) -> float:
        p = self.params
        lo, hi, default = p["JS_GAIN_MIN"], p["JS_GAIN_MAX"], p["JS_GAIN_DEFAULT"]
        steps = p["JS_GAIN_STEPS"]
        if steps == 1 or (hi + 0.01 > default > lo - 0.01):
            gain = constrain(default, lo, hi)
        else:
            gain = lo + (steps // 2 - 1) * (hi - lo) / (steps - 1)
        return constrain(gain, 0.1, 1.0)

    # -- control from the test
    def start(self) -> "ArduSubPeer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.conn.close()

    def stall(self, seconds: float) -> None:
        """Freeze for ``seconds`` (module docstring)."""
        with self._lock:
            self._stalled_until = time.monotonic() + seconds

    def failsafe_disarm(self) -> None:
        """Disarm on the autopilot's own initiative, as an ArduSub failsafe does."""
        with self._lock:
            self._disarm()

    def messages(self, kind: str, since: float = -1.0) -> list:
        """[(t, msg)] received from the sink of type ``kind`` after monotonic ``since``."""
        with self._lock:
            return [(t, m) for t, m in self.log if t > since and m.get_type() == kind]

    # -- the ArduSub side
    def _run(self) -> None:
        next_hb = next_servo = 0.0
        stalled = False
        while not self._stop.is_set():
            if time.monotonic() < self._stalled_until:
                stalled = True
                time.sleep(0.002)
                continue
            if stalled:                 # resumed: the scheduler's timers before the queue
                stalled = False
                with self._lock:
                    self._tick(time.monotonic())
            try:
                select.select([self.conn.fd], [], [], 0.002)
            except (OSError, ValueError):
                time.sleep(0.002)
            while True:
                msg = self.conn.recv_msg()
                if msg is None:
                    break
                self._handle(msg, time.monotonic())
            now = time.monotonic()
            with self._lock:
                self._tick(now)
                if self.heartbeat_enabled and now >= next_hb:
                    self._heartbeat()
                    next_hb = now + 1.0 / self.heartbeat_rate
                if self.servo_rate > 0 and now >= next_servo:
                    self.conn.mav.servo_output_raw_send(int(now * 1e6) & 0xFFFFFFFF, 0,
                                                        *[int(v) for v in self.servo])
                    next_servo = now + 1.0 / self.servo_rate

    def _heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(
            mav2.MAV_TYPE_SUBMARINE, mav2.MAV_AUTOPILOT_ARDUPILOTMEGA,
            BASE_MODE | (ARMED_FLAG if self.motors_armed else 0), MANUAL_MODE,
            mav2.MAV_STATE_ACTIVE if self.motors_armed else mav2.MAV_STATE_STANDBY)

    def _disarm(self) -> None:
        self.arming_armed = self.motors_armed = False
        self.servo[:8] = [NEUTRAL] * 8

    def _tick(self, now: float) -> None:
        if self.motor_test and now > self._last_motor_test + 0.5:
            # verify_motor_test: "Motor test timed out!" -> motors.armed(false), not AP_Arming
            self.motor_test = False
            self.motors_armed = False
            self._test_fail = now
            self.servo[:8] = [NEUTRAL] * 8
            self.conn.mav.statustext_send(mav2.MAV_SEVERITY_INFO, b"Motor test timed out!")
        if self.pilot_failsafe and self.motors_armed and self.params["FS_PILOT_INPUT"] \
                and now > self._last_pilot + self.params["FS_PILOT_TIMEOUT"]:
            self.failsafe_disarms += 1
            self._disarm()
        if not self.motors_armed and not self.motor_test and self.manual_rc:
            self.servo[:8] = [NEUTRAL] * 8
        elif self.motors_armed and not self.motor_test and self.manual_rc:
            self.servo[:8] = ardusub_motor_pulses(self.manual_rc, self.params)

    def _handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        with self._lock:
            if kind == "BAD_DATA":
                self.bad += 1
                return
            self.log.append((now, msg))
            if kind == "COMMAND_LONG" and msg.target_system == self.sysid:
                self.conn.mav.command_ack_send(msg.command, self._command(msg, now))
            elif kind == "RC_CHANNELS_OVERRIDE" and msg.target_system == self.sysid:
                for ch in range(1, 17):
                    v = getattr(msg, f"chan{ch}_raw")
                    if v not in (0, 65535, 65534):
                        self.servo[ch - 1] = v
            elif kind == "MANUAL_CONTROL" and msg.target == self.sysid \
                    and msg.get_srcSystem() == 255:
                self.manual_rc = ardusub_manual_control_rc(msg.x, msg.y, msg.z, msg.r,
                                                           self.gain,
                                                           self.params["JS_THR_GAIN"])
                self._last_pilot = now
            elif kind == "PARAM_REQUEST_READ" and msg.target_system == self.sysid:
                name = msg.param_id.decode() if isinstance(msg.param_id, bytes) else msg.param_id
                if name in self.params and name not in self.unanswered:
                    names = sorted(self.params)
                    self.conn.mav.param_value_send(name.encode(), float(self.params[name]),
                                                   mav2.MAV_PARAM_TYPE_REAL32, len(names),
                                                   names.index(name))

    def _command(self, msg, now: float) -> int:
        if msg.command == mav2.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 == 1:
                if self.refuse_arm:
                    return mav2.MAV_RESULT_DENIED
                if not self.arming_armed:      # already armed (stuck): ACCEPTED, nothing moves
                    self.arming_armed = self.motors_armed = True
                    self._last_pilot = now
                return ACCEPTED
            if not self.motors_armed:          # disarmed, or stuck after a motor-test timeout
                return FAILED
            self._disarm()
            return ACCEPTED
        if msg.command == mav2.MAV_CMD_DO_MOTOR_TEST:
            return ACCEPTED if self._motor_test(msg, now) else FAILED
        if msg.command == mav2.MAV_CMD_SET_MESSAGE_INTERVAL and int(msg.param1) == 36:
            self.servo_rate = 1e6 / msg.param2 if msg.param2 > 0 else 0.0
            return ACCEPTED
        return mav2.MAV_RESULT_UNSUPPORTED

    def _motor_test(self, msg, now: float) -> bool:
        self._last_motor_test = now
        if not self.motor_test:
            if now < self._init_fail + 2.0:
                return False
            if now < self._test_fail + 10.0 or not self.motors_armed:
                self._init_fail = now          # "motor test initialization failed!"
                return False
            self.motor_test = True
            self.servo[:8] = [NEUTRAL] * 8     # enable_motor_output: all to neutral
        motor = int(msg.param1)
        if int(msg.param6) != mav2.MOTOR_TEST_ORDER_BOARD or \
                int(msg.param2) == mav2.MOTOR_TEST_THROTTLE_PILOT or not 0 <= motor < 8:
            return False
        pwm = msg.param3 if int(msg.param2) == mav2.MOTOR_TEST_THROTTLE_PWM \
            else 1100 + constrain(msg.param3, 0, 100) / 100 * 800
        self.servo[motor] = int(constrain(round(pwm), 1100, 1900))
        return True


def ardusub_rig_file(tmp_path, port: int, output: str = "rc_override"):
    """A hardware file for BlueROV2 Heavy through an ArduSub peer on 127.0.0.1:``port``:
    8 thrusters on servo outputs 1..8, 20 Hz, stale 0.3 s, link 0.6 s."""
    lines = ["vehicle: bluerov2_heavy", "backend: mavlink", "command_rate: 20",
             "stale_timeout: 0.3", "link_timeout: 0.6", "mavlink:",
             f"  connection: udpout:127.0.0.1:{port}", f"  output: {output}",
             "thrusters:"] + [f"  - {{name: t{i}, servo: {i}, command: pwm}}" for i in range(1, 9)]
    path = tmp_path / "ardusub_rig.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path
