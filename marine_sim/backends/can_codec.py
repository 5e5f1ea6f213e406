"""The small codec interface a CAN thruster protocol implements, and what it decodes to.

A codec turns one integer wire value per configured channel into python-can frames and turns
received frames into :class:`EscStatus` / :class:`NodeSeen` records. It owns no bus and no
thread; :class:`marine_sim.backends.can_sink.CanSink` does the I/O and the safety logic.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import can


@dataclass
class EscStatus:
    """One ESC's report (NaN = not carried by this frame).

    esc_id: DroneCAN esc_index | VESC controller id; source: the sending node / controller id;
    rpm: mechanical rev/min as the ESC reports it (signed, before our ``reversed`` flip);
    current [A], voltage [V], temperature [K], error_count, duty [-1, 1] (VESC), tachometer
    (VESC, EREV x 6)."""

    esc_id: int
    source: int
    rpm: float = math.nan
    current: float = math.nan
    voltage: float = math.nan
    temperature: float = math.nan
    error_count: float = math.nan
    duty: float = math.nan
    tachometer: float = math.nan


@dataclass
class NodeSeen:
    """A DroneCAN NodeStatus heartbeat: node id, uptime [s], health, mode."""

    node_id: int
    uptime: int
    health: int
    mode: int


@dataclass
class Decoded:
    """What one received frame meant: kind is status | node | partial (a multi-frame transfer
    in progress) | unknown (valid but not ours) | malformed | command (another node commanding
    ESCs on this bus: ``extra["source"]`` its node / the controller id it commands) | conflict
    (a frame claiming our own DroneCAN node id, which we never receive from ourselves);
    ``reason`` says why."""

    kind: str
    status: EscStatus | None = None
    node: NodeSeen | None = None
    reason: str = ""
    extra: dict = field(default_factory=dict)


class CanCodec(ABC):
    """Encode wire values, decode replies (see the module docstring)."""

    protocol = "can"

    def __init__(self, channels, node_id: int = 100):
        self.channels = tuple(channels)
        self.node_id = node_id

    @abstractmethod
    def counts_per_unit(self, k: int) -> float:
        """Wire counts of channel k at fraction 1.0 of its full scale."""

    @abstractmethod
    def encode(self, wire) -> list[can.Message]:
        """Frames carrying integer wire value ``wire[k]`` for channel k."""

    @abstractmethod
    def neutral(self) -> list[can.Message]:
        """Frames that stop every channel (must not depend on :meth:`encode`)."""

    def periodic(self, now: float, healthy: bool) -> list[can.Message]:
        """Frames due at monotonic time ``now`` besides the commands (heartbeats)."""
        return []

    @abstractmethod
    def decode(self, msg: can.Message, now: float) -> Decoded:
        """Decode one received frame; never raises for any frame content."""
