"""DroneCAN (UAVCAN v0) ESC codec: ``uavcan.equipment.esc.RawCommand`` out, ``...esc.Status``
and ``uavcan.protocol.NodeStatus`` in, our own NodeStatus heartbeat at 1 Hz.

Serialisation and transfer framing (tail byte, toggle, transfer CRC seeded with the data type
signature) come from the PyPI ``dronecan`` package's DSDL and ``dronecan.transport.Transfer``
(to_frames / from_frames). Its node and driver layer is not used (dronecan 1.0.27: its
python-can driver calls ``flush_tx_buffer``, which python-can's virtual bus does not
implement, and the node would own threads and the bus); the sink does the I/O with python-can.
Multi-frame reassembly is ours too (``dronecan.transport.TransferManager`` deletes from a dict
while iterating it when expiring transfers): bounded in transfers and frames, expired after
``REASSEMBLY_TIMEOUT``.
"""
from __future__ import annotations

import binascii
import math
import time

import can
import dronecan
from dronecan import transport

from marine_sim.backends.can_codec import CanCodec, Decoded, EscStatus, NodeSeen

RAW_COMMAND = dronecan.uavcan.equipment.esc.RawCommand
STATUS = dronecan.uavcan.equipment.esc.Status
NODE_STATUS = dronecan.uavcan.protocol.NodeStatus
RAW_FULL_SCALE = 8191              # int14; autopilots send -8191..8191
RAW_COMMAND_PRIORITY = 7           # ArduPilot: libcanard HIGH (8) - 1 (docs/sources.md)
NODE_STATUS_PRIORITY = 24          # libcanard LOW
STATUS_PAYLOAD_BYTES = 14          # 110 bits of Status, padded
REASSEMBLY_TIMEOUT = 0.5           # [s]
MAX_PENDING_TRANSFERS = 64
MAX_TRANSFER_FRAMES = 8            # a Status is 3 frames on classic CAN
HEARTBEAT_PERIOD = 1.0             # [s]
ZERO_CELSIUS = 273.15


def frames_to_messages(frames) -> list[can.Message]:
    return [can.Message(arbitration_id=f.message_id, data=bytes(f.bytes), is_extended_id=True)
            for f in frames]


def encode_message(payload, source_node: int, transfer_id: int,
                   priority: int) -> list[can.Message]:
    """One DroneCAN message transfer as classic-CAN frames (dronecan DSDL + framing)."""
    tr = transport.Transfer(transfer_id=transfer_id & 0x1F, source_node_id=source_node,
                            payload=payload, transfer_priority=priority)
    return frames_to_messages(tr.to_frames())


def raw_command_payload(cmd) -> bytes:
    """RawCommand's DSDL serialisation of ``cmd`` (ints in -8191..8191), the bytes dronecan
    packs: ``int14[<=20] cmd`` is the last field, so the tail array optimisation drops its
    length; each int14 in two's complement through dronecan's own bit-order helper, padded to
    whole bytes (tested against dronecan's Transfer)."""
    bits = "".join(transport.le_from_be_bits(format(v & 0x3FFF, "014b"), 14) for v in cmd)
    return bytes(transport.bytes_from_bits(bits))     # bytes_from_bits pads to a whole byte


def pack_primitive_fields(dtype, **values) -> bytes:
    """The DSDL serialisation of a message type whose fields are all primitives (esc.Status,
    NodeStatus) as dronecan's value objects pack it: each value through dronecan's ``cast``
    (its cast mode: saturation), two's complement or float16 (``f16_from_f32``), its bit-order
    helper, padded to whole bytes (tested against dronecan)."""
    bits = []
    for f in dtype.fields:
        t, v = f.type, transport.cast(values[f.name], f.type)
        if t.kind == _BOOLEAN:
            raw = 1 if v else 0
        elif t.kind == _FLOAT:
            raw = transport.f16_from_f32(v)
        else:
            raw = v + (1 << t.bitlen) if v < 0 else v
        bits.append(transport.le_from_be_bits(format(raw, f"0{t.bitlen}b"), t.bitlen))
    return bytes(transport.bytes_from_bits("".join(bits)))


def transfer_frames(arbitration_id: int, payload: bytes, transfer_id: int,
                    data_type_crc: int) -> list[can.Message]:
    """Classic-CAN frames of one message transfer, as ``dronecan.transport.Transfer.to_frames``
    builds them: the transfer CRC (CRC-16-CCITT seeded with the data type's, which is what
    binascii.crc_hqx computes) ahead of a payload longer than 7 bytes, 7 bytes a frame, each with
    its tail byte (start, end, toggle, transfer id)."""
    if len(payload) > 7:
        crc = binascii.crc_hqx(payload, data_type_crc)
        payload = bytes((crc & 0xFF, crc >> 8)) + payload
    tid, out, toggle = transfer_id & 0x1F, [], 0
    for start in range(0, max(len(payload), 1), 7):
        chunk = payload[start:start + 7]
        tail = ((0x80 if start == 0 else 0) | (0x40 if start + 7 >= len(payload) else 0)
                | toggle | tid)
        out.append(can.Message(arbitration_id=arbitration_id, data=chunk + bytes((tail,)),
                               is_extended_id=True))
        toggle ^= 0x20
    return out


def decode_transfer(messages) -> object:
    """Payload object of a complete transfer (raises dronecan TransferError or ValueError...)."""
    frames = [transport.Frame(m.arbitration_id, m.data) for m in messages]
    tr = transport.Transfer()
    tr.from_frames(frames)
    return tr


class DroneCanCodec(CanCodec):
    """RawCommand with ``cmd[index] = wire value`` (array up to the highest configured index,
    gaps at 0), transfer id incremented per transfer."""

    protocol = "dronecan"

    def __init__(self, channels, node_id: int = 100):
        super().__init__(channels, node_id)
        self.length = max(ch.index for ch in self.channels) + 1
        self._tid_command = 0
        self._tid_heartbeat = 0
        self._next_heartbeat = -math.inf
        self._started = time.monotonic()
        self._reassembler = Reassembler()
        # neutral for every transfer id, built once: a receiver drops a repeated transfer id
        zero = RAW_COMMAND(cmd=[0] * self.length)
        self._neutral = [encode_message(zero, node_id, tid, RAW_COMMAND_PRIORITY)
                         for tid in range(32)]
        self._command_id = self._neutral[0][0].arbitration_id   # priority, type id, node id

    def counts_per_unit(self, k: int) -> float:
        return float(RAW_FULL_SCALE)

    def encode(self, wire) -> list[can.Message]:
        cmd = [0] * self.length
        for ch, value in zip(self.channels, wire):
            cmd[ch.index] = int(max(-RAW_FULL_SCALE, min(RAW_FULL_SCALE, value)))
        # the bytes encode_message(RAW_COMMAND(cmd=cmd), ...) gives, without building dronecan's
        # value objects (180 -> ~30 us here: the output thread's latency on every write)
        out = transfer_frames(self._command_id, raw_command_payload(cmd), self._tid_command,
                              RAW_COMMAND.base_crc)
        self._tid_command = (self._tid_command + 1) & 0x1F
        return out

    def neutral(self) -> list[can.Message]:
        out = self._neutral[self._tid_command]
        self._tid_command = (self._tid_command + 1) & 0x1F
        return out

    def periodic(self, now: float, healthy: bool) -> list[can.Message]:
        if now < self._next_heartbeat:
            return []
        self._next_heartbeat = now + HEARTBEAT_PERIOD
        status = NODE_STATUS(uptime_sec=int(now - self._started), health=0 if healthy else 1,
                             mode=0, sub_mode=0, vendor_specific_status_code=0)
        out = encode_message(status, self.node_id, self._tid_heartbeat, NODE_STATUS_PRIORITY)
        self._tid_heartbeat = (self._tid_heartbeat + 1) & 0x1F
        return out

    def decode(self, msg: can.Message, now: float) -> Decoded:
        if msg.is_error_frame or msg.is_remote_frame or not msg.is_extended_id:
            return Decoded("malformed", reason="not an extended data frame")
        data = bytes(msg.data)
        if not data:
            return Decoded("malformed", reason="no tail byte")
        can_id = msg.arbitration_id
        if can_id & 0x80:
            return Decoded("unknown", reason="service frame")
        source, dtid = can_id & 0x7F, (can_id >> 8) & 0xFFFF
        if source == 0:
            return Decoded("unknown", reason="anonymous frame")
        if dtid in (RAW_COMMAND.default_dtid, NODE_STATUS.default_dtid) and data[-1] & 0x80:
            what = "RawCommand" if dtid == RAW_COMMAND.default_dtid else "NodeStatus"
            if source == self.node_id:      # a bus never hands a node its own frames back
                return Decoded("conflict", reason=f"{what} from node {source}: another node "
                                                  f"on this bus uses our node id {source}",
                               extra={"source": source})
            if dtid == RAW_COMMAND.default_dtid:
                return Decoded("command", reason=f"RawCommand from node {source}: another "
                                                 "node commands the ESCs on this bus",
                               extra={"source": source})
        if dtid == STATUS.default_dtid:
            return self._status_frame(msg, data, now)
        if dtid == NODE_STATUS.default_dtid:
            return self._node_frame(msg, data)
        return Decoded("unknown", reason=f"data type {dtid}")

    def _node_frame(self, msg, data) -> Decoded:
        if data[-1] & 0xC0 != 0xC0 or len(data) != 8:
            return Decoded("malformed", reason="NodeStatus is one 8-byte frame")
        try:
            p = decode_transfer([msg]).payload
        except Exception as exc:  # any content: never crash on the bus
            return Decoded("malformed", reason=f"NodeStatus: {exc}")
        return Decoded("node", node=NodeSeen(msg.arbitration_id & 0x7F, int(p.uptime_sec),
                                             int(p.health), int(p.mode)))

    def _status_frame(self, msg, data, now) -> Decoded:
        result = self._reassembler.feed(msg, now)
        if isinstance(result, str):
            return Decoded("malformed", reason=result)
        if result is None:
            return Decoded("partial")
        return self._decode_status(result)

    def _decode_status(self, frames) -> Decoded:
        size = sum(len(m.data) - 1 for m in frames) - (2 if len(frames) > 1 else 0)
        if size != STATUS_PAYLOAD_BYTES:
            return Decoded("malformed", reason=f"Status payload {size} bytes, "
                                               f"expected {STATUS_PAYLOAD_BYTES}")
        try:
            p = decode_status_frames(frames)
            status = EscStatus(esc_id=int(p["esc_index"]),
                               source=frames[0].arbitration_id & 0x7F, rpm=float(p["rpm"]),
                               current=float(p["current"]), voltage=float(p["voltage"]),
                               temperature=float(p["temperature"]),
                               error_count=float(p["error_count"]))
        except Exception as exc:  # CRC, toggle, tail: TransferError & co.
            return Decoded("malformed", reason=f"Status: {exc}")
        return Decoded("status", status=status)


# Status's fields in DSDL order: (name, bits, kind), read from dronecan's own type definition
_STATUS_LAYOUT = tuple((f.name, f.type.bitlen, f.type.kind) for f in STATUS.fields)
_SIGNED, _FLOAT, _BOOLEAN = (dronecan.dsdl.PrimitiveType.KIND_SIGNED_INT,
                             dronecan.dsdl.PrimitiveType.KIND_FLOAT,
                             dronecan.dsdl.PrimitiveType.KIND_BOOLEAN)
if any(kind == _FLOAT and bits != 16 for _n, bits, kind in _STATUS_LAYOUT):
    raise ImportError("esc.Status with a float wider than float16: decode_status_frames "
                      "reads float16 only")


def check_tails(frames) -> None:
    """The tail-byte rules of ``dronecan.transport.Transfer.from_frames`` (one transfer id,
    start on the first frame only, end on the last only, toggle from 0, alternating); raises
    dronecan's TransferError with its wording."""
    tid, toggle, last = frames[0].data[-1] & 0x1F, 0, len(frames) - 1
    for i, m in enumerate(frames):
        tail = m.data[-1]
        if tail & 0x1F != tid:
            raise transport.TransferError(f"Transfer ID {tail & 0x1F} incorrect, expected {tid}")
        if i == 0 and not tail & 0x80:
            raise transport.TransferError("Start of transmission not set on frame 0")
        if i > 0 and tail & 0x80:
            raise transport.TransferError(f"Start of transmission set unexpectedly on frame {i}")
        if i == last and not tail & 0x40:
            raise transport.TransferError("End of transmission not set on last frame")
        if i < last and tail & 0x40:
            raise transport.TransferError(f"End of transmission set unexpectedly on frame {i}")
        if tail & 0x20 != toggle:
            raise transport.TransferError(f"Toggle bit value {tail & 0x20} incorrect on frame {i}")
        toggle ^= 0x20


def decode_status_frames(frames) -> dict:
    """{field: value} of a multi-frame ``esc.Status`` transfer, as dronecan's from_frames and
    DSDL unpacking give it (tested field for field, and on the same frames they refuse): tails
    checked, the transfer CRC (binascii.crc_hqx = dronecan's CRC-16-CCITT) over the payload,
    then each field through dronecan's own bit-order helper, without dronecan's value objects
    (151 -> ~30 us a Status, on the sink's receive thread for every ESC report)."""
    check_tails(frames)
    data = b"".join(bytes(m.data[:-1]) for m in frames)
    crc, payload = data[0] | (data[1] << 8), data[2:]
    if binascii.crc_hqx(payload, STATUS.base_crc) != crc:
        raise transport.TransferError(f"CRC mismatch for payload {payload!r}")
    bits, pos, out = transport.bits_from_bytes(payload), 0, {}
    for name, bitlen, kind in _STATUS_LAYOUT:
        if len(bits) - pos < bitlen:
            raise ValueError(f"Not enough bits; need {bitlen} but got {len(bits) - pos}")
        raw = int(transport.be_from_le_bits(bits[pos:pos + bitlen], bitlen), 2)
        pos += bitlen
        if kind == _SIGNED and raw >= 1 << (bitlen - 1):
            raw -= 1 << bitlen
        out[name] = transport.f32_from_f16(raw) if kind == _FLOAT else raw
    return out


class Reassembler:
    """Collects the frames of multi-frame transfers keyed by (CAN id, transfer id); bounded."""

    def __init__(self):
        self._pending: dict[tuple, tuple[float, list]] = {}

    def feed(self, msg: can.Message, now: float):
        """The frames of a transfer completed by ``msg``, None while incomplete, or a string
        saying why the frame was rejected (the tail and CRC are checked when decoding)."""
        self._expire(now)
        data = msg.data
        tail = data[-1]
        key = (msg.arbitration_id, tail & 0x1F)
        if tail & 0x80:                        # start of transfer: (re)start it
            if len(self._pending) >= MAX_PENDING_TRANSFERS:
                oldest = min(self._pending, key=lambda k: self._pending[k][0])
                del self._pending[oldest]
            self._pending[key] = (now, [])
        elif key not in self._pending:
            return "continuation without a start frame"
        frames = self._pending[key][1]
        frames.append(msg)
        if tail & 0x40:
            del self._pending[key]
            return frames
        if len(frames) >= MAX_TRANSFER_FRAMES:
            del self._pending[key]
            return "transfer too long"
        return None

    def _expire(self, now: float) -> None:
        old = [k for k, (t0, _f) in self._pending.items() if now - t0 > REASSEMBLY_TIMEOUT]
        for k in old:
            del self._pending[k]


def decode_raw_command(frames) -> tuple[int, list[int]]:
    """(source node, cmd list) of a complete RawCommand transfer (raises on bad CRC/tail).
    A message frame of RawCommand's type id is decoded here as dronecan decodes it (tail
    rules, CRC of a multi-frame transfer, int14s to the end of the payload: the tail array
    optimisation; tested against it), anything else by dronecan itself."""
    cid = frames[0].arbitration_id
    if not (cid & 0x80 or cid & 0x7F == 0 or (cid >> 8) & 0xFFFF != RAW_COMMAND.default_dtid):
        check_tails(frames)
        data = b"".join(bytes(m.data[:-1]) for m in frames)
        if len(frames) > 1:
            crc, data = data[0] | (data[1] << 8), data[2:]
            if binascii.crc_hqx(data, RAW_COMMAND.base_crc) != crc:
                raise transport.TransferError(f"CRC mismatch for payload {data!r}")
        bits, cmd = transport.bits_from_bytes(data), []
        for pos in range(0, len(bits) - 7, 14):
            if len(bits) - pos < 14:
                raise ValueError(f"Not enough bits; need 14 but got {len(bits) - pos}")
            raw = int(transport.be_from_le_bits(bits[pos:pos + 14], 14), 2)
            cmd.append(raw - (1 << 14) if raw >= 1 << 13 else raw)
        return cid & 0x7F, cmd
    tr = decode_transfer(frames)
    if tr.data_type_id != RAW_COMMAND.default_dtid:
        raise ValueError(f"data type {tr.data_type_id} is not RawCommand")
    return int(tr.source_node_id), [int(v) for v in tr.payload.cmd]


def status_messages(status: EscStatus, source_node: int, transfer_id: int,
                    power_pct: int = 0) -> list[can.Message]:
    """Frames of one ``uavcan.equipment.esc.Status`` (used by the simulated ESC): what
    ``encode_message(STATUS(...), ...)`` gives, packed without dronecan's value objects."""
    payload = pack_primitive_fields(
        STATUS, error_count=int(status.error_count) if math.isfinite(status.error_count) else 0,
        voltage=_finite(status.voltage), current=_finite(status.current),
        temperature=_finite(status.temperature, ZERO_CELSIUS + 25.0),
        rpm=int(round(_finite(status.rpm))), power_rating_pct=int(power_pct),
        esc_index=int(status.esc_id))
    can_id = ((RAW_COMMAND_PRIORITY + 1) << 24) | (STATUS.default_dtid << 8) | source_node
    return transfer_frames(can_id, payload, transfer_id, STATUS.base_crc)


def node_status_messages(node_id: int, uptime: int, transfer_id: int) -> list[can.Message]:
    p = NODE_STATUS(uptime_sec=int(uptime), health=0, mode=0, sub_mode=0,
                    vendor_specific_status_code=0)
    return encode_message(p, node_id, transfer_id, NODE_STATUS_PRIORITY)


def _finite(x: float, default: float = 0.0) -> float:
    return float(x) if math.isfinite(x) else default
