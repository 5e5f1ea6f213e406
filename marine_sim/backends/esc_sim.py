"""A simulated CAN ESC peer for tests and demos (no hardware).

On a python-can bus it decodes the commands a :class:`~marine_sim.backends.can_sink.CanSink`
sends (DroneCAN RawCommand with the ``dronecan`` DSDL, or the VESC SET_* layout), spins a
first-order motor model per ESC (rpm -> target with time constant ``time_constant``; target =
command fraction x ``max_rpm``; released after ``command_timeout`` without commands, as a VESC
does) and broadcasts Status frames at ``status_rate`` whether or not it is commanded, like
real ESCs. The current is a crude |fraction|^2 x ``max_current`` (demo telemetry, not a motor
model). Set ``replying = False`` to simulate a dead link; ``steps`` counts the status periods
it has gone through (two more after the change and its last Status is on the bus), and
``last_status`` is when its last Status went out [monotonic s].

``python -m marine_sim.backends.esc_sim HARDWARE.yaml [--interface I --channel C]`` runs one
for every thruster of a hardware file until Ctrl-C.
"""
from __future__ import annotations

import argparse
import math
import threading
import time
from dataclasses import dataclass

import can

from marine_sim.backends import dronecan_codec as dc
from marine_sim.backends import vesc_codec as vc
from marine_sim.backends.can_codec import EscStatus


@dataclass
class SimEsc:
    esc_id: int
    fraction: float = 0.0          # commanded, of full scale (signed)
    rpm: float = 0.0               # mechanical
    last_command: float = -math.inf
    tacho: float = 0.0


class EscSim:
    """Simulated DroneCAN or VESC ESCs on ``bus`` (see the module docstring)."""

    def __init__(self, bus: can.BusABC, protocol: str, esc_ids, *, node_id: int = 20,
                 pole_pairs: int = 7, max_rpm: float = 3900.0, time_constant: float = 0.1,
                 status_rate: float = 50.0, supply_voltage: float = 16.0,
                 max_current: float = 20.0, command_timeout: float = 0.5):
        self.bus, self.protocol = bus, protocol
        self.escs = {int(e): SimEsc(int(e)) for e in esc_ids}
        self.node_id, self.pole_pairs, self.max_rpm = node_id, pole_pairs, max_rpm
        self.time_constant, self.period = time_constant, 1.0 / status_rate
        self.supply_voltage, self.max_current = supply_voltage, max_current
        self.command_timeout = command_timeout
        self.replying = True
        self.steps = 0                 # status periods gone through, replying or not
        self.last_status = -math.inf
        self.commands = 0              # command transfers decoded
        self.rejected = 0              # frames that looked like commands but did not decode
        self.last_values: dict[int, int] = {}   # esc id -> last raw wire value received
        self._reassembler = dc.Reassembler()
        self._tid = 0
        self._started = time.monotonic()
        self._next_node_status = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    def start(self) -> "EscSim":
        self._thread = threading.Thread(target=self._run, name="esc-sim", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def rpm(self, esc_id: int) -> float:
        with self._lock:
            return self.escs[esc_id].rpm

    # ------------------------------------------------------------------ loop
    def _run(self) -> None:
        next_tick = time.monotonic()
        last = next_tick
        while not self._stop.is_set():
            timeout = max(0.0, next_tick - time.monotonic())
            try:
                msg = self.bus.recv(timeout=timeout)
            except can.CanError:
                msg = None
                self._stop.wait(0.01)
            if msg is not None:
                self._handle(msg, time.monotonic())
            now = time.monotonic()
            if now >= next_tick:
                self._step(now - last, now)
                self.steps += 1
                last, next_tick = now, next_tick + self.period
                if next_tick < now:
                    next_tick = now + self.period

    def _handle(self, msg: can.Message, now: float) -> None:
        try:
            if self.protocol == "dronecan":
                self._handle_dronecan(msg, now)
            else:
                self._handle_vesc(msg, now)
        except Exception:  # noqa: BLE001 -- a test peer must not die on garbage either
            self.rejected += 1

    def _handle_dronecan(self, msg, now) -> None:
        if not msg.is_extended_id or not msg.data or msg.arbitration_id & 0x80:
            return
        if (msg.arbitration_id >> 8) & 0xFFFF != dc.RAW_COMMAND.default_dtid:
            return
        frames = self._reassembler.feed(msg, now)
        if frames is None:
            return
        if isinstance(frames, str):
            self.rejected += 1
            return
        _source, cmd = dc.decode_raw_command(frames)
        self.commands += 1
        with self._lock:
            for esc_id, esc in self.escs.items():
                if esc_id < len(cmd):
                    self.last_values[esc_id] = cmd[esc_id]
                    esc.fraction = cmd[esc_id] / dc.RAW_FULL_SCALE
                    esc.last_command = now

    def _handle_vesc(self, msg, now) -> None:
        decoded = vc.decode_command(msg)
        if decoded is None:
            return
        command, controller, value = decoded
        esc = self.escs.get(controller)
        if esc is None:
            return
        self.commands += 1
        with self._lock:
            self.last_values[controller] = value
            if command == vc.SET_DUTY:
                esc.fraction = value / vc.DUTY_SCALE
            elif command == vc.SET_RPM:
                esc.fraction = value / self.pole_pairs / self.max_rpm
            else:   # current: a crude torque -> speed map (demo only)
                esc.fraction = math.copysign(math.sqrt(min(1.0, abs(value) / 1000.0
                                                           / self.max_current)), value)
            esc.last_command = now

    def _step(self, dt: float, now: float) -> None:
        alpha = 1.0 - math.exp(-dt / self.time_constant)
        with self._lock:
            for esc in self.escs.values():
                if now - esc.last_command > self.command_timeout:
                    esc.fraction = 0.0
                target = max(-1.0, min(1.0, esc.fraction)) * self.max_rpm
                esc.rpm += alpha * (target - esc.rpm)
                esc.tacho += esc.rpm / 60.0 * dt * self.pole_pairs * 6
            snapshot = [(e.esc_id, e.rpm, e.fraction) for e in self.escs.values()]
        if self.replying:
            self._send_status(snapshot, now)

    def _send_status(self, snapshot, now: float) -> None:
        frames = []
        for esc_id, rpm, fraction in snapshot:
            current = fraction * fraction * self.max_current * math.copysign(1.0, rpm)
            if self.protocol == "dronecan":
                st = EscStatus(esc_id=esc_id, source=self.node_id, rpm=rpm, current=current,
                               voltage=self.supply_voltage, temperature=dc.ZERO_CELSIUS + 30,
                               error_count=0)
                frames += dc.status_messages(st, self.node_id, self._tid)
            else:
                frames += vc.status_messages(esc_id, rpm * self.pole_pairs, current, fraction,
                                             30.0, abs(current) * abs(fraction),
                                             int(self.escs[esc_id].tacho), self.supply_voltage)
        if self.protocol == "dronecan":
            self._tid = (self._tid + 1) & 0x1F
            if now >= self._next_node_status:
                self._next_node_status = now + 1.0
                frames += dc.node_status_messages(self.node_id, int(now - self._started),
                                                  self._tid)
        for msg in frames:
            try:
                self.bus.send(msg, timeout=0.01)
            except can.CanError:
                return
        self.last_status = time.monotonic()


def esc_sim_for_hardware(hw, bus: can.BusABC, **kwargs) -> EscSim:
    """An :class:`EscSim` answering for every thruster of a hardware file."""
    pole_pairs = hw.thrusters[0].pole_pairs
    return EscSim(bus, hw.can.protocol, [ch.index for ch in hw.thrusters],
                  pole_pairs=pole_pairs, **kwargs)


def main(argv=None) -> int:
    from marine_sim.backends.hardware import load_hardware

    p = argparse.ArgumentParser(prog="python -m marine_sim.backends.esc_sim",
                                description="simulated CAN ESCs for a hardware file")
    p.add_argument("hardware")
    p.add_argument("--interface")
    p.add_argument("--channel")
    args = p.parse_args(argv)
    hw = load_hardware(args.hardware)
    bus = can.Bus(interface=args.interface or hw.can.interface,
                  channel=args.channel or hw.can.channel, bitrate=hw.can.bitrate)
    sim = esc_sim_for_hardware(hw, bus).start()
    print(f"simulated {hw.can.protocol} ESCs {sorted(sim.escs)} on "
          f"{args.interface or hw.can.interface}:{args.channel or hw.can.channel}; Ctrl-C stops")
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        sim.stop()
        bus.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
