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


def _crc_function(dialect):
    """crc(data, extra) -> the X.25 CRC pymavlink's ``dialect.x25crc(data)`` then
    ``.accumulate(extra)`` gives: its C function (fastcrc's mcrf4xx) called directly where
    pymavlink uses it, else through pymavlink's class."""
    fast = getattr(dialect, "mcrf4xx", None)
    if fast is not None and dialect.x25crc is getattr(dialect, "_x25crc_fast", None):
        return lambda data, extra: fast(extra, fast(data, 0xFFFF))

    def slow(data, extra):
        crc = dialect.x25crc(data)
        crc.accumulate(extra)
        return crc.crc
    return slow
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
        self._crc = _crc_function(dialect)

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
        return frame + _CRC.pack(self._crc(frame[1:], self._extra))


class FrameDecoder:
    """``FrameDecoder(mav, dialect, "HIL_ACTUATOR_CONTROLS").decode(data)``: the message when
    ``data`` is exactly one unsigned MAVLink 2 frame of that type with a good CRC and ``mav``
    holds no partial frame; else None, and the caller parses with pymavlink (which also
    counts and reports what is wrong).  PX4 answers every lockstep frame with one such frame;
    pymavlink's byte-by-byte parser took ~10 us of it.  The message is pymavlink's own class,
    built from the same fields as its decoder gives (arrays as lists)."""

    def __init__(self, mav, dialect, name: str):
        cls = dialect.mavlink_map[getattr(dialect, f"MAVLINK_MSG_ID_{name}")]
        self.mav, self.dialect, self.cls = mav, dialect, cls
        self.msg_id, self._extra = cls.id, bytes([cls.crc_extra])
        self._size = cls.unpacker.size
        self._fields = list(zip(cls.ordered_fieldnames, cls.array_lengths))
        self._crc = _crc_function(dialect)

    def decode(self, data: bytes):
        fields = self.fields(data)
        return None if fields is None else self.cls(**fields)

    def fields(self, data: bytes):
        """:meth:`decode`'s fields {name: value} (arrays as lists), without the message
        object (the PX4 link's per-frame path reads three of them); None as decode."""
        plen = len(data) - 12
        if (plen < 1 or plen > self._size or data[0] != MAVLINK2_MAGIC or data[1] != plen
                or data[2] != 0 or (data[7] | data[8] << 8 | data[9] << 16) != self.msg_id
                or self.mav.buf_len()):
            return None
        if self._crc(data[1:10 + plen], self._extra) != data[-2] | data[-1] << 8:
            return None
        # MAVLink 2 strips trailing zero bytes: put them back before unpacking
        values = self.cls.unpacker.unpack(data[10:10 + plen] + bytes(self._size - plen))
        fields, i = {}, 0
        for name, n in self._fields:
            if n:
                fields[name], i = list(values[i:i + n]), i + n
            else:
                fields[name], i = values[i], i + 1
        return fields
