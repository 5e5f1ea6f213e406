"""CAN output sink: the protocol adapter that puts DroneCAN or VESC frames on a python-can bus.

The safety rules (arm gate, stale / link-loss / exception neutral, shaping, back-off, report
checks, health keys) are :class:`~marine_sim.backends.sink_core.GuardedSink`'s; this module
only opens and closes the bus, turns wire fractions into the codec's integer counts and
frames, and decodes what the ESCs send (``handle_frame``: malformed and unknown frames are
counted, never raised). The link is up while every configured ESC has reported within
``link_timeout``.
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
    """A python-can bus for ``link`` (a CanLink). On a reopen, slcan skips its 2 s settling
    wait after opening the serial port (the adapter was just open and needs none), so the wire
    is not silent for 2 s after a write error."""
    kwargs = {"sleep_after_open": 0.0} if reopen and link.interface == "slcan" else {}
    return can.Bus(interface=link.interface, channel=link.channel, bitrate=link.bitrate,
                   **kwargs)


class CanSink(GuardedSink):
    """Drive the thrusters of ``vehicle`` listed in the hardware file ``hw`` over CAN."""

    name = "can"

    def __init__(self, hw, vehicle, codec=None):
        super().__init__(hw, vehicle, hw.thrusters)
        self.link = hw.can
        self.codec = codec or make_codec(hw)
        self.protocol = self.codec.protocol
        self._by_esc = {ch.index: k for k, ch in enumerate(self.channels)}
        self._counts = np.array([self.codec.counts_per_unit(k)
                                 for k in range(len(self.channels))])
        self.wire = np.zeros(len(self.channels), dtype=np.int64)   # last values on the wire
        self._bus = None

    # ------------------------------------------------------------------ adapter hooks
    def _open_link(self, reopen: bool) -> None:
        self._bus = open_bus(self.link, reopen)

    def _close_link(self) -> None:
        bus, self._bus = self._bus, None
        if bus is not None:
            bus.shutdown()

    def _frames(self, fractions, now: float) -> list:
        if fractions is None:
            self.wire[:] = 0
            return list(self.codec.neutral())      # pre-encoded by the codec, not via encode()
        wire = np.rint(fractions * self._counts).astype(np.int64)
        frames = list(self.codec.encode(wire.tolist()))
        self.wire = wire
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
        msg = bus.recv(timeout=timeout)
        if msg is not None:
            self.handle_frame(msg, time.monotonic())

    # ------------------------------------------------------------------ decoding
    def handle_frame(self, msg: can.Message, now: float) -> None:
        """Decode one received frame into the report; counts what it was."""
        self.counters["rx_frames"] += 1
        try:
            d = self.codec.decode(msg, now)
        except Exception as exc:  # noqa: BLE001 -- codecs should not raise; count if one does
            self.counters["rx_malformed"] += 1
            self.last_error = f"decode: {exc}"
            return
        self.counters[f"rx_{d.kind}"] += 1
        if d.kind != "status":
            return
        k = self._by_esc.get(d.status.esc_id)
        if k is None:
            self.counters["rx_unconfigured"] += 1
            return
        st, ch = d.status, self.channels[k]
        sign = -1.0 if ch.reversed else 1.0
        speed = sign * st.rpm / 60.0 if math.isfinite(st.rpm) else math.nan
        self._merge(self.slots[k], now, speed=speed, current=st.current, voltage=st.voltage,
                    temperature=st.temperature, errors=st.error_count)
