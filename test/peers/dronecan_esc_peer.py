"""DroneCAN ESCs on an slcan adapter, as a bench of real ones answers (test helper).

Written from the DroneCAN specification (uavcan.equipment.esc.RawCommand / Status,
uavcan.protocol.NodeStatus, the v0 transfer layer) with the PyPI ``dronecan`` package's DSDL
and transport (``Transfer.to_frames`` / ``from_frames``) over python-can's own ``slcan``
interface; it shares no code with marine_sim. Like an ESC node it:

* decodes every RawCommand transfer with dronecan (any source node) and keeps each with its
  arrival time (``commands``: (monotonic s, source node, cmd list));
* broadcasts one esc.Status per ESC at ``status_rate`` whether commanded or not (rpm =
  cmd / 8191 x ``max_rpm``, released ``command_timeout`` after the last command, as ESC
  firmware does), and NodeStatus at 1 Hz from ``node_id`` (and from every id in
  ``extra_node_ids``: a second node, or one claiming someone else's id);
* ``reported``: field overrides for every Status it sends (a broken sensor: 99 A ...);
* ``replying = False``: silent (a dead bus or ESC power off);
* ``write_raw(lines)``: bytes straight onto its serial line, between its own frames (garbage:
  bad slcan lines, lying DLCs, bytes that are not ASCII), counted in ``raw_lines``.

``frames_sent`` counts the CAN frames it put on the wire (what a receiver must account for),
``slots`` the status periods it has gone through (replying or not: two more after a change of
``replying`` or ``reported`` and every Status sent before the change is on the wire), and
``last_send`` is when its last frame went out [monotonic s].
"""
from __future__ import annotations

import math
import threading
import time

import can
import dronecan
from dronecan import transport

RAW_COMMAND = dronecan.uavcan.equipment.esc.RawCommand
STATUS = dronecan.uavcan.equipment.esc.Status
NODE_STATUS = dronecan.uavcan.protocol.NodeStatus
# RawCommand.cmd is int14 and ESCs read +-8191 as full scale (the DSDL's comment)
FULL_SCALE = RAW_COMMAND.fields[0].type.value_type.value_range[1]
STATUS_PRIORITY, NODE_STATUS_PRIORITY = 16, 24


def to_messages(payload, source: int, tid: int, priority: int) -> list[can.Message]:
    tr = transport.Transfer(transfer_id=tid & 0x1F, source_node_id=source, payload=payload,
                            transfer_priority=priority)
    return [can.Message(arbitration_id=f.message_id, data=bytes(f.bytes), is_extended_id=True)
            for f in tr.to_frames()]


class DroneCanEscPeer:
    """ESC nodes answering on the slcan adapter at ``channel`` (see the module docstring)."""

    def __init__(self, channel: str, esc_indices, *, node_id: int = 20,
                 status_rate: float = 20.0, max_rpm: float = 3900.0,
                 command_timeout: float = 0.5, bitrate: int = 1_000_000):
        self.bus = can.Bus(interface="slcan", channel=channel, bitrate=bitrate,
                           sleep_after_open=0.0)
        self.escs = {int(i): 0.0 for i in esc_indices}     # index -> commanded fraction
        self.node_id, self.extra_node_ids = node_id, []
        self.period, self.max_rpm = 1.0 / status_rate, max_rpm
        self.command_timeout = command_timeout
        self.replying = True
        self.reported: dict = {}
        self.commands: list = []
        self.frames_sent = 0
        self.slots = 0
        self.last_send = -math.inf
        self.raw_lines = 0
        self.errors: list = []
        self._last_command = -math.inf
        self._pending: dict = {}
        self._tid = 0
        self._lock = threading.Lock()                 # one writer on the serial line
        self._stop = threading.Event()
        self._started = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="dronecan-esc-peer",
                                        daemon=True)

    def start(self) -> "DroneCanEscPeer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        try:
            self.bus.shutdown()
        except Exception:  # noqa: BLE001 -- the wire may be gone: its "close" cannot go out
            self.bus.serialPortOrig.close()

    def commands_since(self, t0: float, source: int | None = None) -> list:
        with self._lock:
            return [c for c in self.commands if c[0] >= t0
                    and (source is None or c[1] == source)]

    def write_raw(self, lines) -> None:
        """Each of ``lines`` (bytes, with its terminator) straight onto the serial line."""
        with self._lock:
            for line in lines:
                self.bus.serialPortOrig.write(line)
                self.raw_lines += 1
            self.bus.serialPortOrig.flush()

    # ------------------------------------------------------------------ loop
    def _run(self) -> None:
        next_status, next_node = time.monotonic(), time.monotonic()
        while not self._stop.is_set():
            try:
                msg = self.bus.recv(timeout=max(0.0, next_status - time.monotonic()))
            except Exception as exc:  # noqa: BLE001 -- adapter gone: note it, keep trying
                self.errors.append(repr(exc))
                self._stop.wait(0.05)
                continue
            now = time.monotonic()
            if msg is not None:
                self._take(msg, now)
            if now >= next_status:
                next_status = max(next_status + self.period, now)
                if self.replying:
                    frames = self._status_frames(now)
                    if now >= next_node:
                        next_node = now + 1.0
                        for node in [self.node_id, *self.extra_node_ids]:
                            frames += to_messages(NODE_STATUS(
                                uptime_sec=int(now - self._started), health=0, mode=0),
                                node, self._tid, NODE_STATUS_PRIORITY)
                    self._send(frames)
                self.slots += 1

    def _take(self, msg: can.Message, now: float) -> None:
        cid = msg.arbitration_id
        if not msg.is_extended_id or not msg.data or cid & 0x80 \
                or (cid >> 8) & 0xFFFF != RAW_COMMAND.default_dtid:
            return
        tail, key = msg.data[-1], (cid, msg.data[-1] & 0x1F)
        if tail & 0x80:
            self._pending[key] = []
        if key not in self._pending:
            return
        self._pending[key].append(transport.Frame(cid, bytes(msg.data)))
        if not tail & 0x40:
            return
        frames = self._pending.pop(key)
        tr = transport.Transfer()
        try:
            tr.from_frames(frames)
        except Exception:  # noqa: BLE001 -- a broken transfer: an ESC ignores it
            return
        cmd = [int(v) for v in tr.payload.cmd]
        with self._lock:
            self.commands.append((now, int(tr.source_node_id), cmd))
        self._last_command = now
        for i in self.escs:
            self.escs[i] = cmd[i] / FULL_SCALE if i < len(cmd) else 0.0

    def _status_frames(self, now: float) -> list:
        frames = []
        live = now - self._last_command <= self.command_timeout
        for i, fraction in self.escs.items():
            rpm = fraction * self.max_rpm if live else 0.0
            values = dict(error_count=0, voltage=16.0, current=abs(fraction) * 10.0,
                          temperature=303.15, rpm=int(round(rpm)), power_rating_pct=0,
                          esc_index=i)
            values.update(self.reported)
            frames += to_messages(STATUS(**values), self.node_id, self._tid, STATUS_PRIORITY)
        self._tid = (self._tid + 1) & 0x1F
        return frames

    def _send(self, frames) -> None:
        with self._lock:
            for m in frames:
                try:
                    # a timeout: a wire nobody reads (unplugged) must not hang the peer
                    self.bus.send(m, timeout=0.2)
                    self.frames_sent += 1
                    self.last_send = time.monotonic()
                except Exception as exc:  # noqa: BLE001 -- adapter gone
                    self.errors.append(repr(exc))
                    return
