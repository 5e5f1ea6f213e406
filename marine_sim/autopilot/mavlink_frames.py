"""MAVLink 2 frames of one message type, packed without building a pymavlink message object.

The PX4 HIL link sends two to four messages every 4 ms frame; pymavlink's
``mav.<name>_encode(...).pack(mav)`` builds a message object, a header object and three
bytearrays per message, about 5 us each.  :class:`FramePacker` packs the same bytes from the
message class's own description (its field order, struct format, CRC extra): payload in wire
order, trailing zero bytes stripped (MAVLink 2), header with the connection's sequence number
and ids, X.25 CRC over header + payload + CRC extra.  A connection that signs its messages goes
through pymavlink (signing appends a timestamp and a hash).
"""
from __future__ import annotations

import struct

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
MAVLINK2_MAGIC = 253


class FramePacker:
    """``FramePacker(mav, dialect, "HIL_SENSOR").pack(*args)``: the bytes of
    ``mav.hil_sensor_encode(*args).pack(mav)`` (arguments in the encode function's order)."""

    def __init__(self, mav, dialect, name: str):
        cls = dialect.mavlink_map[getattr(dialect, f"MAVLINK_MSG_ID_{name}")]
        self.mav, self.dialect, self.name = mav, dialect, name.lower()
        self.msg_id, self._extra = cls.id, bytes([cls.crc_extra])
        self._struct = cls.unpacker
        # (argument index, array length or 0) in wire order
        self._plan = [(cls.fieldnames.index(f), n)
                      for f, n in zip(cls.ordered_fieldnames, cls.array_lengths)]
        self._scalar = all(n == 0 for _, n in self._plan)
        self._order = [i for i, _ in self._plan]

    def pack(self, *args) -> bytes:
        mav = self.mav
        if mav.signing.sign_outgoing:
            return getattr(mav, f"{self.name}_encode")(*args).pack(mav)
        if self._scalar:
            values = [args[i] for i in self._order]
        else:
            values = []
            for i, n in self._plan:
                if n:
                    a = args[i]
                    values.extend(a[k] for k in range(n))
                else:
                    values.append(args[i])
        payload = self._struct.pack(*values)
        plen = len(payload)
        while plen > 1 and payload[plen - 1] == 0:
            plen -= 1
        msg_id = self.msg_id
        frame = _HEADER.pack(MAVLINK2_MAGIC, plen, 0, 0, mav.seq, mav.srcSystem,
                             mav.srcComponent, msg_id & 0xFFFF, msg_id >> 16) + payload[:plen]
        crc = self.dialect.x25crc(frame[1:])
        crc.accumulate(self._extra)
        return frame + _CRC.pack(crc.crc)
