"""Deterministic CDR bytes: zero the alignment padding that rclpy's serializer leaves as
uninitialised memory (after strings and sequences), so two identical runs record identical
bytes. The layout walk follows the message object (its field types from rosidl's
``get_fields_and_field_types``), XCDR1 with the 4-byte encapsulation header.

The same walk also finds where each primitive field lies: :class:`CdrTemplate` keeps one
message's bytes and rewrites only the fields that change (``struct.pack_into``), which is how
the node's fast path (:mod:`marine_sim.ros.serialise`) publishes its per-tick topics without
building and converting a message object for each one (rclpy publishes ``bytes`` as they
are)."""
from __future__ import annotations

import re
import struct
from functools import partial

_SIZE = {"boolean": 1, "octet": 1, "char": 1, "uint8": 1, "int8": 1, "byte": 1, "bool": 1,
         "int16": 2, "uint16": 2, "int32": 4, "uint32": 4, "float": 4, "float32": 4,
         "int64": 8, "uint64": 8, "double": 8, "float64": 8}
_CODE = {"boolean": "?", "bool": "?", "octet": "B", "char": "B", "uint8": "B", "byte": "B",
         "int8": "b", "int16": "h", "uint16": "H", "int32": "i", "uint32": "I", "float": "f",
         "float32": "f", "int64": "q", "uint64": "Q", "double": "d", "float64": "d"}
_ARRAY = re.compile(r"^(.*)\[(\d+)\]$")
_SEQUENCE = re.compile(r"^sequence<([^,>]+)(?:,\s*\d+)?>$")
_HEADER = 4


class _Walker:
    """Walks a message's CDR layout; zeroes the padding; with ``fields`` (a dict) records
    ``path -> (offset, struct code, count)`` of every primitive field and primitive array, in
    layout order (``header.stamp.sec``, ``pose.covariance``, ``transforms.0.header.stamp.sec``)."""

    def __init__(self, buf: bytearray, fields: dict | None = None):
        self.buf, self.pos, self.fields = buf, _HEADER, fields

    def align(self, n: int) -> None:
        new = _HEADER + -(-(self.pos - _HEADER) // n) * n
        if new > self.pos:
            self.buf[self.pos:new] = bytes(new - self.pos)
        self.pos = new

    def _leaf(self, path: str, elem: str, count: int) -> None:
        if self.fields is not None and count:
            self.fields[path] = (self.pos, _CODE[elem], count)
        self.pos += _SIZE[elem] * count

    def value(self, ftype: str, v, path: str = "") -> None:
        m = _ARRAY.match(ftype) or _SEQUENCE.match(ftype)
        if m:
            if ftype.startswith("sequence"):
                self.align(4)
                self.pos += 4
            elem = m.group(1)
            if elem in _SIZE:             # primitives: one alignment, then contiguous
                if len(v):
                    self.align(_SIZE[elem])
                    self._leaf(path, elem, len(v))
                return
            for i, x in enumerate(v):
                self.value(elem, x, f"{path}.{i}")
            return
        base = ftype.split("<=")[0]
        if base in _SIZE:
            self.align(_SIZE[base])
            self._leaf(path, base, 1)
        elif base in ("string", "wstring"):
            self.align(4)
            self.pos += 4 + len(v.encode() if isinstance(v, str) else v) + 1
        else:                                     # a nested message
            self.message(v, path)

    def message(self, msg, path: str = "") -> None:
        for name, ftype in msg.get_fields_and_field_types().items():
            self.value(ftype, getattr(msg, name), f"{path}.{name}" if path else name)

    def message_and_tail(self, msg) -> None:
        """The whole message, then the bytes the serializer leaves after it (a JointState
        with two positions: 8 bytes of uninitialised memory after the last field) zeroed."""
        self.message(msg)
        self.buf[self.pos:] = bytes(len(self.buf) - self.pos)


def zero_padding(data: bytes, msg) -> bytes:
    """``data`` (rclpy's CDR of ``msg``) with every alignment gap set to zero."""
    buf = bytearray(data)
    _Walker(buf).message_and_tail(msg)
    return bytes(buf)


class CdrTemplate:
    """The zero-padded CDR bytes of ``msg`` (rclpy's serializer), whose primitive fields can
    be rewritten in place: ``set_stamp = tpl.setter("header.stamp")``, ``set_stamp(sec, ns)``,
    ``tpl.data()`` -> bytes.  The layout is that of ``msg``: strings and sequence lengths are
    fixed when the template is made (a setter given the wrong number of values raises
    struct.error)."""

    def __init__(self, msg):
        from rclpy.serialization import serialize_message

        self.msg_type = type(msg)
        self.buf = bytearray(serialize_message(msg))
        if self.buf[:2] != b"\x00\x01":
            raise ValueError(f"expected little-endian CDR, got header {bytes(self.buf[:4])!r}")
        self.fields: dict = {}
        _Walker(self.buf, self.fields).message_and_tail(msg)

    def leaves(self, path: str) -> list:
        """The recorded fields at or under ``path``, in layout order."""
        found = [k for k in self.fields if k == path or k.startswith(path + ".")]
        if not found:
            raise KeyError(f"{self.msg_type.__name__} has no primitive field at {path!r}")
        return found

    def setter(self, *paths: str):
        """A function of the values of the fields under ``paths`` (in that order, an array
        giving one value per element) that writes them into the template; contiguous fields
        are written by one ``pack_into``."""
        runs: list = []                        # [offset, format, end, n values]
        for key in (k for p in paths for k in self.leaves(p)):
            off, code, count = self.fields[key]
            end = off + struct.calcsize("<" + code) * count
            if runs and runs[-1][2] == off:
                runs[-1][1] += f"{count}{code}"
                runs[-1][2], runs[-1][3] = end, runs[-1][3] + count
            else:
                runs.append([off, f"{count}{code}", end, count])
        packs = [(partial(struct.Struct("<" + fmt).pack_into, self.buf, off), n)
                 for off, fmt, _, n in runs]
        if len(packs) == 1:
            return packs[0][0]

        def write(*values):
            i = 0
            for pack, n in packs:
                pack(*values[i:i + n])
                i += n
        return write

    def data(self) -> bytes:
        return bytes(self.buf)
