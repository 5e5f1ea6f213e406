"""Garbage on the bus: >= 10,000 frames per protocol into a running CAN sink (real receive
thread, virtual bus) while a simulated ESC keeps the link up. Nothing may crash, every frame
is counted, the ones malformed by construction are counted as malformed, and the commands on
the wire stay exactly what the setpoints ask (neutral while disarmed)."""
from __future__ import annotations

import dataclasses
import random
import struct
import threading
import time

import can
import pytest

pytest.importorskip("dronecan")
from dronecan import transport  # noqa: E402

import dronecan  # noqa: E402
from marine_sim.runtime.setpoints import setpoints_for_commands  # noqa: E402
from test_backends_can import Rig, dronecan_hw, expected_wire, vesc_hw  # noqa: E402

N_FRAMES = 10_000
STATUS_DTID, RAW_DTID, NODE_DTID = 1034, 1030, 341
GARBAGE_NODES = [n for n in range(1, 100) if n != 20]


def ext(can_id, data):
    return can.Message(arbitration_id=can_id & 0x1FFFFFFF, data=bytes(data), is_extended_id=True)


def random_frame(rng):
    return ext(rng.getrandbits(29), rng.randbytes(rng.randint(0, 8)))


def dronecan_garbage(rng, n):
    """(frames, how many are malformed by construction; a continuation without a start is
    not counted: it may join a truncated transfer with the same id and transfer id)."""
    frames, malformed = [], 0
    status = dronecan.uavcan.equipment.esc.Status(error_count=1, voltage=16, current=1,
                                                  temperature=300, rpm=1000, esc_index=0)
    while len(frames) < n:
        # any node but ours (100) and the simulated ESCs' (20): garbage sharing a source with a
        # real multi-frame transfer would make the count depend on how the two interleave
        node = rng.choice(GARBAGE_NODES)
        sid = (16 << 24) | (STATUS_DTID << 8) | node
        kind = rng.randrange(8)
        if kind == 0:                                   # anything at all
            frames.append(random_frame(rng))
        elif kind == 1:                                 # Status id, empty payload
            frames.append(ext(sid, b""))
            malformed += 1
        elif kind == 2:                                 # standard 11-bit id
            frames.append(can.Message(arbitration_id=rng.getrandbits(11),
                                      data=rng.randbytes(8), is_extended_id=False))
            malformed += 1
        elif kind == 3:                                 # a real Status with a broken CRC
            tr = transport.Transfer(transfer_id=rng.randrange(32), source_node_id=node,
                                    payload=status, transfer_priority=16)
            parts = [bytearray(f.bytes) for f in tr.to_frames()]
            parts[0][rng.randrange(2)] ^= 1 << rng.randrange(8)
            frames += [ext(sid, p) for p in parts]
            malformed += 1
        elif kind == 4:                                 # truncated: start frame only
            frames.append(ext(sid, rng.randbytes(7) + bytes([0x80 | rng.randrange(32)])))
        elif kind == 5:                                 # continuation without a start
            frames.append(ext(sid, rng.randbytes(7) + bytes([0x20 | rng.randrange(32)])))
        elif kind == 6:                                 # toggle bit wrong on frame 2
            tid = rng.randrange(32)
            frames += [ext(sid, rng.randbytes(7) + bytes([0x80 | tid])),
                       ext(sid, rng.randbytes(7) + bytes([0x00 | tid])),
                       ext(sid, rng.randbytes(1) + bytes([0x40 | tid]))]
            malformed += 1
        else:                                           # someone else's RawCommand / junk types
            dtid = rng.choice([RAW_DTID, NODE_DTID, rng.getrandbits(16)])
            frames.append(ext((rng.getrandbits(5) << 24) | (dtid << 8) | node,
                              rng.randbytes(rng.randint(1, 8))))
    return frames[:n], malformed


def vesc_garbage(rng, n, controllers):
    frames, malformed = [], 0
    while len(frames) < n:
        kind = rng.randrange(5)
        controller = rng.choice(controllers + [rng.randrange(256)])
        if kind == 0:
            frames.append(random_frame(rng))
        elif kind == 1:                                 # status too short
            frames.append(ext((rng.choice([9, 16, 27]) << 8) | controller,
                              rng.randbytes(rng.randint(0, 7))))
            malformed += 1
        elif kind == 2:                                 # unknown packet ids
            frames.append(ext((rng.choice([2, 4, 5, 14, 15, 17, 58, 200]) << 8) | controller,
                              rng.randbytes(8)))
        elif kind == 3:                                 # full-length status with random bytes
            frames.append(ext((rng.choice([9, 16, 27]) << 8) | controller,
                              rng.randbytes(8)))
        else:                                           # remote / standard frames
            frames.append(can.Message(arbitration_id=rng.getrandbits(11), is_remote_frame=True,
                                      is_extended_id=False))
            malformed += 1
    return frames[:n], malformed


MARKER = b"end-mark"
# The flood arrives faster than any CAN bus carries frames (about 8,000/s at 1 Mbit/s), so the
# sink's receive thread falls behind it; on a loaded machine the simulated ESC's status frames
# can wait behind the garbage for longer than the shipped link timeout, and the sink then
# (rightly) sees the ESCs as silent and sends neutral. These timeouts are long enough that only
# the frames' content could change what goes on the wire.
FLOOD_TIMEOUTS = {"link_timeout": 2.0, "stale_timeout": 2.0}


def flood(rig, frames, sp):
    """Send the garbage from a third bus on the channel while the runner keeps writing, then a
    marker frame; once the sink's receive thread has handled the marker (the virtual bus
    delivers in order, so every garbage frame has been handled by then) return its health as
    that thread saw it right then: the simulated ESC's status frames keep coming, and a
    snapshot taken from another thread could fall between two counters of one frame."""
    bus = can.Bus(interface="virtual", channel=rig.hw.can.channel)
    seen = threading.Event()
    at_marker = {}
    handle = rig.sink.handle_frame

    def watch(msg, now):
        handle(msg, now)
        if not msg.is_extended_id and bytes(msg.data) == MARKER:
            at_marker.update(rig.sink.health())
            seen.set()

    rig.sink.handle_frame = watch
    try:
        for k, msg in enumerate(frames):
            bus.send(msg)
            if k % 200 == 0:
                rig.sink.write(sp, 0.0)
        bus.send(can.Message(arbitration_id=0x7FF, data=MARKER, is_extended_id=False))
        end = time.monotonic() + 30.0
        while not seen.is_set():
            rig.sink.write(sp, 0.0)
            seen.wait(0.01)
            assert time.monotonic() < end, rig.sink.health()
    finally:
        del rig.sink.handle_frame
        bus.shutdown()
    return at_marker


def check_counts(h, n, malformed):
    # VESC frames carry no CRC: garbage with a controller's id decodes, and what lies outside
    # the thruster's limits is dropped as implausible (the only incident allowed here)
    assert h["alive"] == "true" and (h["last_error"] == "" or "implausible" in h["last_error"]), h
    # another node's RawCommand (garbage of kind 7 includes them) is counted as a command
    kinds = sum(int(v) for k, v in h.items() if k in ("rx_status", "rx_node", "rx_partial",
                                                       "rx_unknown", "rx_malformed",
                                                       "rx_command", "rx_conflict"))
    assert kinds == int(h["rx_frames"]) >= n
    assert int(h["rx_malformed"]) >= malformed
    return h


@pytest.mark.parametrize("protocol", ["dronecan", "vesc"])
def test_garbage_frames_never_reach_the_outputs(protocol, tmp_path):
    rng = random.Random(20261214)
    hw = dronecan_hw() if protocol == "dronecan" else vesc_hw(tmp_path)
    rig = Rig(dataclasses.replace(hw, **FLOOD_TIMEOUTS))
    try:
        frames, malformed = (dronecan_garbage(rng, N_FRAMES) if protocol == "dronecan"
                             else vesc_garbage(rng, N_FRAMES, rig.ids))
        sp = setpoints_for_commands(rig.act, [-20, -10, -4, 0, 4, 10, 15, 20], "thrust")
        rig.wait_link()
        t0 = time.monotonic()
        h = flood(rig, frames, sp)                               # disarmed: neutral only
        disarmed = rig.commands(since=t0)
        assert disarmed and all(v == 0 for _t, c in disarmed for v in rig.wire_of(c))
        check_counts(h, N_FRAMES, malformed)

        rig.sink.arm(True)
        want = expected_wire(rig, sp)
        t_arm = time.monotonic()
        # from the first driven command on (the recorder keeps the bus's order: the neutral
        # ones before it were sent before the arm, however late they were recorded)
        rig.drive_until(sp, lambda: any(rig.wire_of(c) == want
                                        for _t, c in rig.commands(since=t_arm)), 1.0, "driven")
        t1 = next(t for t, c in rig.commands(since=t_arm) if rig.wire_of(c) == want)
        h = flood(rig, frames, sp)                               # armed: exactly the setpoints
        armed = [(t, c) for t, c in rig.commands(since=t_arm) if t >= t1]
        bad = [(round(t - t1, 3), rig.wire_of(c)) for t, c in armed if rig.wire_of(c) != want]
        assert armed and not bad, f"{len(bad)} of {len(armed)}: {bad[:3]}, want {want}; {h}"
        check_counts(h, 2 * N_FRAMES, 2 * malformed)
        assert rig.sink.health()["link"] == "up"
        report = rig.sink.read()
        assert report.speed.shape == (8,)
    finally:
        rig.close()


def test_vesc_status_decode_is_big_endian(tmp_path):
    """A STATUS frame built by hand (ERPM 7000, 12.3 A, duty 0.456) reads back in SI."""
    rig = Rig(vesc_hw(tmp_path))
    try:
        rig.sim.replying = False
        controller = rig.ids[0]
        rig.sink.handle_frame(ext((9 << 8) | controller, struct.pack(">ihh", 7000, 123, 456)),
                              time.monotonic())
        rig.sink.handle_frame(ext((27 << 8) | controller, struct.pack(">ihh", 5, 161, 0)),
                              time.monotonic())
        r = rig.sink.read()
        assert r.speed[0] == pytest.approx(7000 / 7 / 60)     # ERPM / pole pairs -> rev/s
        assert r.current[0] == pytest.approx(12.3)
        assert r.voltage[0] == pytest.approx(16.1)
    finally:
        rig.close()
