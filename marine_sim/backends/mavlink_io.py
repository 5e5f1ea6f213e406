"""MAVLink connection plumbing for the MAVLink sink: open a pymavlink connection with our own
MAVLink 2 parser, read what arrived without ever raising on corrupt input, and build the
messages that put one output frame on the wire (:func:`output_messages`).

UDP datagrams and stream transports (TCP, serial) differ: a datagram ends its frames (a partial
frame left over is truncated and is dropped, never joined to the next datagram), while a stream
is parsed across reads.
"""
from __future__ import annotations

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

from marine_sim.backends.hardware import MavlinkLink
from marine_sim.backends.ardusub_pilot import rc_override_channels

MAX_FRAMES_PER_DRAIN = 1000    # bounded: a flood cannot starve the output
MOTOR_TEST_TIMEOUT_S = 0.5     # the autopilot stops the motor by itself if we die


def open_connection(link: MavlinkLink):
    """A pymavlink connection for ``link`` with our own MAVLink 2 (ardupilotmega) parser and
    encoder, robust parsing on. Raises whatever pymavlink raises (refused, no device, ...)."""
    conn = mavutil.mavlink_connection(
        link.connection, baud=link.baud, source_system=link.system_id,
        source_component=link.component_id, retries=0, autoreconnect=False)
    # pymavlink's auto-switch on the first byte would rewrite a global dialect: ours is fixed
    conn.first_byte = False
    conn.mav = mav2.MAVLink(conn, srcSystem=link.system_id, srcComponent=link.component_id)
    conn.mav.robust_parsing = True
    return conn


def receive(conn, counts: dict) -> list:
    """The messages waiting on ``conn`` (at most MAX_FRAMES_PER_DRAIN reads); corrupt input is
    counted in ``counts["rx_malformed"]`` (BAD_DATA messages are returned for the caller to
    count) and never raises."""
    out = []
    for _ in range(MAX_FRAMES_PER_DRAIN):
        if isinstance(conn, mavutil.mavudp):
            data = conn.recv()
            if not data:
                break
            out += parse_datagram(conn.mav, data, counts)
        else:
            try:
                msg = conn.recv_msg()
            except Exception:                      # noqa: BLE001 - corrupt input never raises out
                counts["rx_malformed"] += 1
                continue
            if msg is None:
                break
            out.append(msg)
    return out


def parse_datagram(mav, data: bytes, counts: dict) -> list:
    """Every frame in one UDP datagram; a partial frame left over is dropped and counted."""
    try:
        msgs = mav.parse_buffer(data) or []
    except Exception:                              # noqa: BLE001
        counts["rx_malformed"] += 1
        msgs = []
    if mav.buf_len() > 0:
        mav.buf, mav.buf_index, mav.expected_length = bytearray(), 0, mav2.HEADER_LEN_V1 + 2
        counts["rx_malformed"] += 1
    return msgs


def output_messages(mav, link, servos, frame) -> list:
    """The MAVLink messages that put one frame on the wire in ``link.output``'s form:
    MANUAL_CONTROL (frame = x, y, z, r sticks), one MAV_CMD_DO_MOTOR_TEST per driven servo
    (param1 = servo - 1, ArduSub's 0-based motor index; param2 PWM, param3 pulse [us], param4
    timeout, param6 board order) or one RC_CHANNELS_OVERRIDE (frame = pulses [us] per servo)."""
    ts, tc = link.target_system, link.target_component
    if link.output == "manual_control":
        return [mav.manual_control_encode(ts, *frame, 0)]
    if link.output == "motor_test":
        return [mav.command_long_encode(ts, tc, mav2.MAV_CMD_DO_MOTOR_TEST, 0, servo - 1,
                                        mav2.MOTOR_TEST_THROTTLE_PWM, float(p),
                                        MOTOR_TEST_TIMEOUT_S, 0, mav2.MOTOR_TEST_ORDER_BOARD, 0)
                for servo, p in zip(servos, frame)]
    return [mav.rc_channels_override_encode(ts, tc, *rc_override_channels(servos, frame))]
