"""The CAN sink on one end of an slcan wire (two pty pairs and a bridge, support.slcan_pty)
and DroneCAN ESCs that speak like real ones on the other (peers.dronecan_esc_peer), with the
garbage a bench puts on a serial CAN line; shared by the fault tests and
bench/bench_backend_faults.py."""
from __future__ import annotations

import dataclasses
import threading
import time

import can
from dronecan import transport

from marine_sim.runtime.setpoints import setpoints_for_commands
from marine_sim.backends import make_sink
from marine_sim.backends.hardware import load_hardware
from marine_sim.vehicle.file import load_vehicle
from peers.dronecan_esc_peer import FULL_SCALE, STATUS, DroneCanEscPeer
from support.slcan_pty import SLCAN_STATUS_RATE, PtyWire
from support import timing
from support.timing import slack, time_factor_now

THRUSTS = [-20.0, -10.0, -4.0, 2.0, 4.0, 10.0, 15.0, 20.0]


def wait_until(cond, timeout, what=""):
    """:func:`support.timing.wait_until`, failing the test naming ``what``."""
    assert timing.wait_until(cond, timeout), f"timed out waiting for {what}"


def expected_cmd(act, hw, sp):
    """RawCommand per ESC index from the physics, not from the sink's scale: the ESC's duty
    is the motor voltage over its supply, and the DSDL's int14 range gives full scale."""
    out = {}
    for ch in hw.thrusters:
        i = act.thruster_names.index(ch.name)
        supply = act.thrusters[i].esc.supply_voltage
        sign = -1 if ch.reversed else 1
        out[ch.index] = round(sign * sp.voltage[i] / supply * FULL_SCALE)
    return out


class SlcanRig:
    """The CAN sink on one end of an slcan pty wire, the ESC peer on the other; a writer
    thread feeds the sink fresh setpoints at its command rate while ``driving``."""

    def __init__(self, node_id=100, **hw_changes):
        from marine_sim.backends import can_sink

        self.wire = PtyWire()
        f = time_factor_now()
        # a write stuck this long is a write error: the bridge process of a loaded machine
        # may not run for as long, so it stretches with the load like the timeouts
        self._send_timeout = can_sink.SEND_TIMEOUT
        can_sink.SEND_TIMEOUT = self._send_timeout * f
        hw = load_hardware("bluerov2_heavy_dronecan")
        self.hw = dataclasses.replace(
            hw, can=dataclasses.replace(hw.can, channel=self.wire.paths[0], node_id=node_id),
            link_timeout=0.5 * f, stale_timeout=0.25 * f, **hw_changes)
        self.vehicle = load_vehicle(self.hw.vehicle_path)
        self.act = self.vehicle.actuators
        self.sink = make_sink(self.hw, self.vehicle)
        self.sink.open(strict=True)         # first: the peer's frames all reach an open port
        self.peer = DroneCanEscPeer(self.wire.paths[1], [ch.index for ch in self.hw.thrusters],
                                    status_rate=SLCAN_STATUS_RATE).start()
        self.sp = setpoints_for_commands(self.act, THRUSTS, "thrust")
        self.want = expected_cmd(self.act, self.hw, self.sp)
        self.driving = threading.Event()
        self._stop = threading.Event()
        self._writer = threading.Thread(target=self._write, daemon=True)
        self._writer.start()

    def _write(self):
        while not self._stop.is_set():
            if self.driving.is_set():
                self.sink.write(self.sp, 0.0)
            self._stop.wait(1.0 / self.hw.command_rate)

    def up(self, timeout=None):
        wait_until(lambda: self.sink.health()["link"] == "up",
                   timeout or 5.0 * time_factor_now(), "link up")

    def arm_and_drive(self):
        self.up()
        self.sink.arm(True)
        self.driving.set()
        wait_until(lambda: self.driven(self.peer.commands_since(0.0, self.hw.can.node_id)[-1:]),
                   2.0 * time_factor_now(), "the setpoints at the ESCs")

    def driven(self, commands) -> bool:
        return bool(commands) and all(self.values(c) == self.want for c in commands)

    def values(self, command):
        return {i: command[2][i] for i in self.want}

    def ours(self, t0):
        return self.peer.commands_since(t0, self.hw.can.node_id)

    def silence(self) -> float:
        """The ESCs fall silent; returns once every Status they sent before is on the wire,
        with when the last of it went out [monotonic s]."""
        slots = self.peer.slots
        self.peer.replying = False
        wait_until(lambda: self.peer.slots >= slots + 2, slack(2.0), "the ESCs silent")
        return self.peer.last_send

    def next_commands(self, n, timeout=None):
        """The next ``n`` of our RawCommands to reach the ESCs from now (waiting for them:
        the wire of a loaded machine may not have carried one yet)."""
        t0 = time.monotonic()
        wait_until(lambda: len(self.ours(t0)) >= n, timeout or slack(2.0),
                   f"{n} commands at the ESCs")
        return self.ours(t0)[:n]

    def close(self):
        from marine_sim.backends import can_sink

        self._stop.set()
        self._writer.join(timeout=2.0)
        self.sink.close()
        self.peer.stop()
        self.wire.close()
        can_sink.SEND_TIMEOUT = self._send_timeout


def slcan_line(msg: can.Message) -> bytes:
    return f"T{msg.arbitration_id:08X}{len(msg.data)}{bytes(msg.data).hex().upper()}\r".encode()


def garbage(rng, n):
    """(slcan lines, how many frames are malformed by construction): lines python-can's
    parser refuses (bad hex, cut short, bytes that are not ASCII), frames whose DLC lies, and
    esc.Status transfers from node 21 with a broken CRC or toggle bit (three frames each, one
    malformed transfer)."""
    status = STATUS(error_count=0, voltage=16.0, current=1.0, temperature=300.0, rpm=100,
                    power_rating_pct=0, esc_index=0)
    lines, malformed = [], 0
    ascii_junk = bytes(b for b in range(0x80, 0x100))
    while len(lines) < n:
        kind = rng.randrange(6)
        malformed += 1                                  # one per line, one per transfer
        if kind == 0:                                   # not hex
            lines.append(b"T" + bytes(rng.choice(b"GHXZ") for _ in range(8)) + b"8" +
                         b"00" * 8 + b"\r")
        elif kind == 1:                                 # cut short
            lines.append(b"T" + f"{rng.getrandbits(29):08X}"[:rng.randrange(1, 9)].encode()
                         + b"\r")
        elif kind == 2:                                 # not ASCII at all
            lines.append(bytes(rng.choice(ascii_junk) for _ in range(rng.randint(1, 20)))
                         + b"\r")
        elif kind == 3:                                 # DLC 8, four bytes of data
            lines.append(f"T{rng.getrandbits(29):08X}8{rng.randbytes(4).hex()}\r".encode())
        else:                                           # a Status with a broken CRC / toggle
            tr = transport.Transfer(transfer_id=rng.randrange(32), source_node_id=21,
                                    payload=status, transfer_priority=16)
            parts = tr.to_frames()
            frames = [bytearray(f.bytes) for f in parts]
            if kind == 4:
                frames[0][rng.randrange(2)] ^= 1 << rng.randrange(8)
            else:
                frames[1][-1] ^= 0x20
            lines += [slcan_line(can.Message(arbitration_id=parts[0].message_id,
                                             data=bytes(f), is_extended_id=True))
                      for f in frames]
    return lines, malformed
