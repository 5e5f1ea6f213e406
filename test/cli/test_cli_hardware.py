"""Across processes without root or kernel modules: python-can's ``slcan`` interface on two
pseudo-terminals joined by a byte bridge (an slcan adapter is a serial line speaking ASCII
frames; the bridge plays the CAN wire). ``marine-sim thruster-test`` runs as a subprocess on
one pty, DroneCAN ESCs that speak like real ones (test/peers/dronecan_esc_peer.py) in this
process on the other; a signal must leave neutral last, a pulled adapter a plain failure."""
from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import time

import can
import pytest

pytest.importorskip("serial")       # python-can's slcan interface needs pyserial
pytest.importorskip("dronecan")

from marine_sim.runtime.setpoints import setpoints_for_commands  # noqa: E402
from marine_sim.backends.esc_sim import esc_sim_for_hardware  # noqa: E402
from peers.dronecan_esc_peer import FULL_SCALE, DroneCanEscPeer  # noqa: E402
from marine_sim.backends.hardware import load_hardware  # noqa: E402
from marine_sim.errors import MarineSimError  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402
from support.slcan_pty import SLCAN_STATUS_RATE, PtyWire  # noqa: E402
from support.timing import slack, wait_until  # noqa: E402


def start_thruster_test(wire, duration=30):
    cmd = [sys.executable, "-m", "marine_sim.cli.hardware", "thruster-test",
           "bluerov2_heavy_dronecan", "--thruster", "t2", "--thrust", "10", "--duration",
           str(duration), "--arm", "--interface", "slcan", "--channel", wire.paths[0]]
    # one pipe: an unread stderr pipe could fill and stop the process
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@contextlib.contextmanager
def spinning_thruster_test():
    """thruster-test on one end of a fresh slcan pty wire, every ESC of the rig on the other,
    read until the ESC reports t2 turning: (wire, peer, proc, lines) with ``lines`` what the
    CLI printed so far; the process killed, the peer and the wire closed on the way out."""
    wire = PtyWire()
    peer = DroneCanEscPeer(wire.paths[1], range(8), status_rate=SLCAN_STATUS_RATE).start()
    proc = start_thruster_test(wire)
    lines = []
    try:
        assert wait_spinning(proc, lines), "".join(lines)
        yield wire, peer, proc, lines
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        peer.stop()
        wire.close()


def wait_spinning(proc, lines, timeout=20.0):
    """Read the CLI's telemetry until the ESC reports the thruster turning (``timeout`` on
    a quiet machine: the start-up imports stretch with the load)."""
    end = time.monotonic() + slack(timeout)
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if line.startswith("t ") and "link up (driving)" in line:
            if float(line.split("measured")[1].split()[0]) > 1.0:
                return True
    return False


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_thruster_test_subprocess_over_slcan_pty(stop_signal):
    """thruster-test on one end of an slcan wire, DroneCAN ESCs that speak like real ones on
    the other: the command arrives as the backward chain gives it; a signal leaves neutral
    last and exits 128 + the signal (130 / 143, as a shell expects; it was 0)."""
    hw = load_hardware("bluerov2_heavy_dronecan")
    act = load_vehicle(hw.vehicle).actuators
    with spinning_thruster_test() as (_wire, peer, proc, lines):
        sp = setpoints_for_commands(act, [0, 10, 0, 0, 0, 0, 0, 0], "thrust")
        _t, source, cmd = peer.commands_since(0.0, hw.can.node_id)[-1]
        duty = sp.voltage[1] / act.thrusters[1].esc.supply_voltage
        assert cmd[1] == round(duty * FULL_SCALE) and set(cmd[:1] + cmd[2:8]) == {0}
        proc.send_signal(stop_signal)
        out, _ = proc.communicate(timeout=slack(10.0))
        lines.append(out)
        assert proc.returncode == 128 + stop_signal, "".join(lines)
        assert "stopped: neutral sent (5 of 5 closing frames went out)" in out
        assert f"stopped by {signal.Signals(stop_signal).name}" in out
        # the process is gone, so nothing can follow what the ESC got last
        assert wait_until(lambda: peer.commands[-1][2][1] == 0, 5.0), peer.commands[-1]


def test_thruster_test_with_its_adapter_unplugged_fails_saying_what_went_out():
    """The pty of thruster-test's adapter closed after it drove for a while: it logged the
    EIO and "link lost", printed "stopped: neutral sent" and exited 0. Now it stops driving
    at once, exits 1, and says what went out (how long it drove) and what did not (none of
    the closing neutral frames: the ESC holds its last command until its own timeout)."""
    with spinning_thruster_test() as (wire, _peer, proc, lines):
        wire.unplug(0)
        t_unplug = time.monotonic()
        out, _ = proc.communicate(timeout=slack(30.0))
        lines.append(out)
        text = "".join(lines)
        assert proc.returncode == 1, text
        # the EIO on the adapter's read or write, whichever came first, and it stopped
        assert "link lost (read error" in text or "link lost (write error" in text, text
        assert ": stopping" in text, text
        assert "stopped: neutral NOT sent (0 of 5 closing frames went out)" in out, text
        assert "thruster-test FAILED: the link was lost 1 time(s) while driving" in out, text
        assert "none of the 5 closing neutral frames could be written: the ESC" in out, text
        assert time.monotonic() - t_unplug < slack(10.0)       # it stopped by itself


def test_thruster_test_refuses_without_arm(capsys):
    import argparse

    from marine_sim.cli.hardware import register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["thruster-test", "bluerov2_heavy_dronecan", "--thruster", "t1",
                              "--thrust", "5"])
    assert args.func(args) == 2
    assert "--arm" in capsys.readouterr().err


def test_thruster_test_refuses_a_mixer_output():
    """manual_control goes through ArduSub's mixer, which would spin several thrusters."""
    import argparse

    from marine_sim.cli.hardware import register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["thruster-test", "bluerov2_heavy_ardusub_manual", "--thruster",
                              "t1", "--thrust", "5", "--arm"])
    with pytest.raises(MarineSimError, match="manual_control goes through the autopilot's mixer"):
        args.func(args)


def test_hardware_check_lists_escs_and_sends_nothing(capsys):
    import argparse
    import uuid

    from marine_sim.cli.hardware import register

    hw = load_hardware("bluerov2_heavy_dronecan")
    channel = f"check-{uuid.uuid4().hex}"
    sim_bus = can.Bus(interface="virtual", channel=channel)
    spy = can.Bus(interface="virtual", channel=channel)
    sim = esc_sim_for_hardware(hw, sim_bus).start()
    try:
        parser = argparse.ArgumentParser()
        register(parser.add_subparsers(dest="command"))
        args = parser.parse_args(["hardware-check", "bluerov2_heavy_dronecan", "--listen",
                                  f"{slack(1.2):.2f}", "--interface", "virtual", "--channel",
                                  channel])
        assert args.func(args) == 0
        out = capsys.readouterr().out
        for i in range(8):
            assert f"esc {i} (t{i + 1})" in out
        assert "node 20:" in out and "missing: none" in out
        sim.stop()
        sent = []
        while (m := spy.recv(timeout=0.05)) is not None:
            sent.append(m)
        assert sent and all(m.arbitration_id & 0x7F == 20 for m in sent)   # only the ESCs'
    finally:
        sim.stop()
        sim_bus.shutdown()
        spy.shutdown()


def test_thruster_test_says_when_it_clips(capsys):
    """`--rpm 3000` on the VESC bench file (max_magnitude 0.5 of duty): it printed "cmd 50
    rev/s" and sent about 1966 rpm without a word; now it says which limit clipped."""
    from marine_sim.cli.hardware import clipping, one_thruster_setpoints

    hw = load_hardware("vesc_bench")
    act = load_vehicle(hw.vehicle).actuators
    sp = one_thruster_setpoints(act, 0, "rpm", 3000.0)
    lines = clipping(hw, act, 0, "rpm", 3000.0, sp)
    assert any("t1.max_magnitude 0.5 limits the wire to 0.5 of full scale" in s for s in lines)
    sp = one_thruster_setpoints(act, 0, "rpm", 9000.0)            # beyond the T200 itself
    assert any("asked 9000 rpm, the thruster's limits give" in s
               for s in clipping(hw, act, 0, "rpm", 9000.0, sp))
    sp = one_thruster_setpoints(act, 0, "rpm", 300.0)             # well inside both
    assert clipping(hw, act, 0, "rpm", 300.0, sp) == []


def test_hardware_check_withholds_implausible_values_and_flags_our_node_id(capsys):
    """Over slcan, ESCs reporting 99 A / 99 V / 99999 rpm / 500 K (it printed them as truth)
    and a NodeStatus from our own node id: each value is flagged IMPLAUSIBLE and withheld,
    the node id is named, and the check exits 1."""
    import argparse

    from marine_sim.cli.hardware import register

    wire = PtyWire()
    peer = DroneCanEscPeer(wire.paths[1], range(8), status_rate=SLCAN_STATUS_RATE)
    peer.reported = dict(current=99.0, voltage=99.0, rpm=99999, temperature=500.0)
    peer.extra_node_ids = [100]
    peer.start()
    try:
        parser = argparse.ArgumentParser()
        register(parser.add_subparsers(dest="command"))
        args = parser.parse_args(["hardware-check", "bluerov2_heavy_dronecan", "--listen",
                                  "2.5", "--interface", "slcan", "--channel", wire.paths[0]])
        assert args.func(args) == 1
        out = capsys.readouterr().out
        esc = [line for line in out.splitlines() if line.startswith("esc 0 (t1)")]
        assert esc, out
        for field, value in (("rpm", "99999"), ("current", "99"), ("voltage", "99"),
                             ("temperature", "500")):
            assert f"{field} {value} IMPLAUSIBLE for t1, withheld" in esc[0], esc[0]
            assert f", {field} {value}," not in esc[0] and f"; {field} {value}," not in esc[0]
        assert "WARNING: NodeStatus from node 100: another node on this bus uses our node " \
            "id 100" in out, out
    finally:
        peer.stop()
        wire.close()
