"""CAN output sink: the protocol adapter that puts DroneCAN or VESC frames on a python-can bus.

The safety rules (arm gate, stale / link-loss / exception neutral, shaping, back-off, report
checks, health keys) are :class:`~marine_sim.backends.sink_core.GuardedSink`'s; this module
only opens and closes the bus, turns wire fractions into the codec's integer counts and
frames, and decodes what the ESCs send (``handle_frame``: malformed and unknown frames are
counted, never raised). The link is up while every configured ESC has reported within
``link_timeout``.

Over slcan the bus is :class:`TolerantSlcanBus`: python-can's slcan parser raises on a
malformed line (a bad hex digit, a short line) and, on a byte that is not ASCII, keeps the
line in its buffer so that every later line fails too; here a bad line is counted
(``rx_malformed``) and costs only itself, and good frames around it keep coming.
"""
from __future__ import annotations

import math
import time

import can
import numpy as np

from marine_sim.backends.sink_core import GuardedSink

# [s] per frame. pyserial (slcan) counts a write's timeout from its start, so a 10 ms timeout
# fired on a loaded machine whenever the output thread was preempted mid-write, dropping the
# link for a write that had succeeded; a frame really stuck for 0.1 s is still a write error.
SEND_TIMEOUT = 0.1


def make_codec(hw):
    """The codec for ``hw.can.protocol`` over the file's channels."""
    if hw.can.protocol == "dronecan":
        from marine_sim.backends.dronecan_codec import DroneCanCodec
        return DroneCanCodec(hw.thrusters, hw.can.node_id)
    from marine_sim.backends.vesc_codec import VescCodec
    return VescCodec(hw.thrusters)


def open_bus(link, reopen: bool = False):
    """A python-can bus for ``link`` (a CanLink); slcan through :class:`TolerantSlcanBus`.
    On a reopen, slcan skips its 2 s settling wait after opening the serial port (the adapter
    was just open and needs none), so the wire is not silent for 2 s after a write error."""
    kwargs = {"sleep_after_open": 0.0} if reopen and link.interface == "slcan" else {}
    if link.interface == "slcan":
        return tolerant_slcan_bus()(channel=link.channel, bitrate=link.bitrate, **kwargs)
    return can.Bus(interface=link.interface, channel=link.channel, bitrate=link.bitrate,
                   **kwargs)


_TOLERANT_SLCAN = None


def tolerant_slcan_bus():
    """The class :class:`TolerantSlcanBus` (built on first use: python-can's slcan module
    needs pyserial, which only slcan users install)."""
    global _TOLERANT_SLCAN
    if _TOLERANT_SLCAN is not None:
        return _TOLERANT_SLCAN
    import serial
    from can.exceptions import error_check
    from can.interfaces.slcan import slcanBus

    class TolerantSlcanBus(slcanBus):
        """python-can's slcan bus where a malformed line is counted (``bad_lines``, the last
        one's error in ``last_bad``) and skipped instead of raised; serial I/O errors (an
        adapter unplugged) still raise."""

        def __init__(self, *args, **kwargs):
            self.bad_lines, self.last_bad = 0, ""
            super().__init__(*args, **kwargs)

        def _read(self, timeout):
            """The next line (with its terminator) or None after ``timeout`` s: what the
            port holds is read at once (python-can reads a byte per call, which on a loaded
            machine fell behind 500 frames/s), a line that is not ASCII is counted and
            skipped (python-can raised on it, and on every later line: it decodes before it
            clears its buffer)."""
            deadline = serial.Timeout(timeout)
            port, buf = self.serialPortOrig, self._buffer
            with error_check("Could not read from serial device"):
                while True:
                    ends = [i for i in (buf.find(self._OK), buf.find(self._ERROR)) if i >= 0]
                    if ends:
                        end = min(ends)
                        line = bytes(buf[:end + 1])
                        del buf[:end + 1]
                        try:
                            return line.decode("ascii")
                        except UnicodeDecodeError as exc:
                            self._bad(exc)
                            continue
                    chunk = port.read(max(1, port.in_waiting))
                    if chunk:
                        buf += chunk
                    elif deadline.expired():
                        return None

        def _recv_internal(self, timeout):
            try:
                return super()._recv_internal(timeout)
            except (ValueError, IndexError) as exc:     # int(), fromhex(), a short line
                self._bad(exc)
                return None, False

        def _bad(self, exc) -> None:
            self.bad_lines += 1
            self.last_bad = f"{type(exc).__name__}: {exc}"

    _TOLERANT_SLCAN = TolerantSlcanBus
    return TolerantSlcanBus


def report_values(status, ch) -> dict:
    """An ESC status as report fields for thruster channel ``ch``: speed [rev/s] with the
    channel's ``reversed`` undone, current [A], voltage [V], temperature [K] (NaN = not in
    this frame), checked by :func:`~marine_sim.runtime.sink.plausible_report`."""
    sign = -1.0 if ch.reversed else 1.0
    speed = sign * status.rpm / 60.0 if math.isfinite(status.rpm) else math.nan
    return {"speed": speed, "current": status.current, "voltage": status.voltage,
            "temperature": status.temperature}


class CanSink(GuardedSink):
    """Drive the thrusters of ``vehicle`` listed in the hardware file ``hw`` over CAN."""

    name = "can"
    read_error_loses_link = True    # bad lines and frames are counted, so a raise is the bus

    def __init__(self, hw, vehicle, codec=None):
        super().__init__(hw, vehicle, hw.thrusters)
        self.link = hw.can
        self.codec = codec or make_codec(hw)
        self.protocol = self.codec.protocol
        self._by_esc = {ch.index: k for k, ch in enumerate(self.channels)}
        self._counts_per_unit = np.array([self.codec.counts_per_unit(k)
                                 for k in range(len(self.channels))])
        # the codec's integer counts last sent, per channel (fraction x counts_per_unit)
        self.counts = np.zeros(len(self.channels), dtype=np.int64)
        self._bus = None
        self._bad_lines = 0          # the bus's malformed-line count already counted

    # ------------------------------------------------------------------ adapter hooks
    def _open_link(self, reopen: bool) -> None:
        self._bus = open_bus(self.link, reopen)
        self._bad_lines = 0

    def _close_link(self) -> None:
        bus, self._bus = self._bus, None
        if bus is not None:
            bus.shutdown()

    def _frames(self, fractions, now: float) -> list:
        if fractions is None:
            self.counts[:] = 0
            return list(self.codec.neutral())      # pre-encoded by the codec, not via encode()
        counts = np.rint(fractions * self._counts_per_unit).astype(np.int64)
        frames = list(self.codec.encode(counts.tolist()))
        self.counts = counts
        return frames

    def _periodic(self, now: float) -> list:
        return list(self.codec.periodic(now, self.link_state == "up"))

    def _transmit(self, frames) -> None:
        bus = self._bus
        if bus is None:
            raise can.CanOperationError("bus closed")
        for msg in frames:
            bus.send(msg, timeout=SEND_TIMEOUT)
            self.counters["tx_frames"] += 1

    def _receive(self, timeout: float) -> None:
        bus = self._bus
        if bus is None:
            time.sleep(timeout)
            return
        try:
            msg = bus.recv(timeout=timeout)
        finally:
            bad = getattr(bus, "bad_lines", 0)
            if bad != self._bad_lines and bus is self._bus:
                # lines the interface could not parse: each one a frame, malformed (like a
                # malformed frame, not an error: it costs only itself)
                self.counters["rx_frames"] += bad - self._bad_lines
                self.counters["rx_malformed"] += bad - self._bad_lines
                self._bad_lines = bad
        if msg is not None:
            self.handle_frame(msg, time.monotonic())

    # ------------------------------------------------------------------ decoding
    def handle_frame(self, msg: can.Message, now: float) -> None:
        """Decode one received frame into the report; counts what it was."""
        self.counters["rx_frames"] += 1
        if msg.dlc != len(msg.data) and not msg.is_remote_frame:
            self.counters["rx_malformed"] += 1      # an slcan line whose DLC lies
            return
        try:
            d = self.codec.decode(msg, now)
        except Exception as exc:  # noqa: BLE001 -- codecs should not raise; count if one does
            self.counters["rx_malformed"] += 1
            self.last_error = f"decode: {exc}"
            return
        self.counters[f"rx_{d.kind}"] += 1
        if d.kind == "conflict":
            self._conflict("our id", d.reason)
            return
        if d.kind == "command":
            # one ERROR for foreign controllers however many (garbage names any source)
            if self.protocol != "vesc" or d.extra.get("source") in self._by_esc:
                self._conflict("command", d.reason)
            return
        if d.kind != "status":
            return
        k = self._by_esc.get(d.status.esc_id)
        if k is None:
            self.counters["rx_unconfigured"] += 1
            return
        st, ch = d.status, self.channels[k]
        self._merge(self.slots[k], now, errors=st.error_count, **report_values(st, ch))
