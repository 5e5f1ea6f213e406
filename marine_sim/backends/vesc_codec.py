"""VESC CAN codec (CAN mode "VESC"; vedderb/bldc comm_can.c, datatypes.h CAN_PACKET_ID).

Commands: 29-bit id ``(command << 8) | controller_id``, 4-byte big-endian int32: SET_DUTY (0,
duty x 100000), SET_CURRENT (1, A x 1000), SET_RPM (3, ERPM = mechanical rpm x pole pairs).
Status broadcasts decoded: STATUS (9: ERPM int32, motor current int16 x 10, duty int16 x 1000),
STATUS_4 (16: FET temp x 10 degC, motor temp x 10, input current x 10, PID pos x 50), STATUS_5
(27: tachometer int32, input voltage int16 x 10).

Neutral is SET_CURRENT 0 whatever the command form: it releases the motor (SET_DUTY 0 and
SET_RPM 0 make the VESC actively hold zero, i.e. brake).

Why no library: ``pyvesc`` (1.0.5) speaks the VESC UART packet protocol (COMM_PACKET_ID,
start byte, CRC16 framing: its SetDutyCycle is COMM id 5, not CAN_PACKET_SET_DUTY 0) and has
no CAN frames; ``cantools`` would need a DBC file for the VESC, which neither it nor the
firmware ships (we would have to write one, i.e. this table again). The layout is four
``struct`` formats, checked in the tests against the firmware's documented example (51 A on
id 23 -> id 0x0117, data 00 00 C7 38).
"""
from __future__ import annotations

import math
import struct

import can

from marine_sim.backends.can_codec import CanCodec, Decoded, EscStatus

SET_DUTY, SET_CURRENT, SET_RPM = 0, 1, 3
STATUS_1, STATUS_4, STATUS_5 = 9, 16, 27
COMMAND_IDS = {"duty": SET_DUTY, "current": SET_CURRENT, "rpm": SET_RPM}
DUTY_SCALE, CURRENT_SCALE = 100_000, 1000
INT32_MAX = 2**31 - 1
ZERO_CELSIUS = 273.15


def vesc_id(command: int, controller: int) -> int:
    return ((command & 0xFF) << 8) | (controller & 0xFF)


def command_message(command: int, controller: int, value: int) -> can.Message:
    value = int(max(-INT32_MAX, min(INT32_MAX, value)))
    return can.Message(arbitration_id=vesc_id(command, controller),
                       data=struct.pack(">i", value), is_extended_id=True)


def decode_command(msg: can.Message):
    """(command, controller id, int32 value) of a VESC command frame, or None."""
    if not msg.is_extended_id or msg.is_error_frame or msg.is_remote_frame:
        return None
    command, controller = (msg.arbitration_id >> 8), msg.arbitration_id & 0xFF
    if command not in (SET_DUTY, SET_CURRENT, SET_RPM) or len(msg.data) not in (4, 6):
        return None
    return command, controller, struct.unpack_from(">i", bytes(msg.data), 0)[0]


def status_messages(controller: int, erpm: float, current: float, duty: float,
                    temp_fet_c: float, current_in: float, tacho: int,
                    voltage: float) -> list[can.Message]:
    """STATUS, STATUS_4 and STATUS_5 frames as the firmware sends them (simulated VESC)."""
    def i16(x):
        return int(max(-32768, min(32767, round(x))))
    s1 = struct.pack(">ihh", int(round(erpm)), i16(current * 10), i16(duty * 1000))
    s4 = struct.pack(">hhhh", i16(temp_fet_c * 10), i16(temp_fet_c * 10), i16(current_in * 10), 0)
    s5 = struct.pack(">ihh", int(tacho), i16(voltage * 10), 0)
    return [can.Message(arbitration_id=vesc_id(c, controller), data=d, is_extended_id=True)
            for c, d in ((STATUS_1, s1), (STATUS_4, s4), (STATUS_5, s5))]


class VescCodec(CanCodec):
    """One command frame per configured controller per cycle."""

    protocol = "vesc"

    def __init__(self, channels, node_id: int = 0):
        super().__init__(channels, node_id)
        self._neutral = [command_message(SET_CURRENT, ch.index, 0) for ch in self.channels]
        self._pole_pairs = {ch.index: ch.pole_pairs for ch in self.channels}

    def counts_per_unit(self, k: int) -> float:
        ch = self.channels[k]
        if ch.command == "duty":
            return float(DUTY_SCALE)
        if ch.command == "current":
            return ch.full_scale * CURRENT_SCALE
        return ch.full_scale * ch.pole_pairs          # rpm -> ERPM

    def encode(self, wire) -> list[can.Message]:
        return [command_message(COMMAND_IDS[ch.command], ch.index, value)
                for ch, value in zip(self.channels, wire)]

    def neutral(self) -> list[can.Message]:
        return list(self._neutral)

    def decode(self, msg: can.Message, now: float) -> Decoded:
        if msg.is_error_frame or msg.is_remote_frame or not msg.is_extended_id:
            return Decoded("malformed", reason="not an extended data frame")
        command, controller = msg.arbitration_id >> 8, msg.arbitration_id & 0xFF
        data = bytes(msg.data)
        if command in COMMAND_IDS.values() and len(data) in (4, 6):
            # VESC frames name no sender: a command for a controller is someone else's
            return Decoded("command", reason=f"VESC command {command} for controller "
                                             f"{controller} from another node on this bus",
                           extra={"source": controller})
        if command not in (STATUS_1, STATUS_4, STATUS_5):
            return Decoded("unknown", reason=f"VESC packet {command}")
        if len(data) < 8:
            return Decoded("malformed", reason=f"VESC status {command}: {len(data)} bytes, "
                                               "expected 8")
        st = EscStatus(esc_id=controller, source=controller)
        if command == STATUS_1:
            erpm, cur, duty = struct.unpack_from(">ihh", data)
            pairs = self._pole_pairs.get(controller)
            st.rpm = erpm / pairs if pairs else math.nan
            st.current, st.duty = cur / 10.0, duty / 1000.0
            st.tachometer = math.nan
        elif command == STATUS_4:
            t_fet, _t_motor, _i_in, _pos = struct.unpack_from(">hhhh", data)
            st.temperature = t_fet / 10.0 + ZERO_CELSIUS
        else:
            tacho, v_in = struct.unpack_from(">ih", data)
            st.tachometer, st.voltage = float(tacho), v_in / 10.0
        return Decoded("status", status=st, extra={"packet": command})
