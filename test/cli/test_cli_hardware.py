"""Across processes without root or kernel modules: python-can's ``slcan`` interface on two
pseudo-terminals joined by a byte bridge (an slcan adapter is a serial line speaking ASCII
frames; the bridge plays the CAN wire). ``marine-sim thruster-test`` runs as a subprocess on
one pty, the simulated ESC in this process on the other; SIGINT must leave neutral last."""
from __future__ import annotations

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
from marine_sim.backends.hardware import load_hardware  # noqa: E402
from marine_sim.errors import MarineSimError  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402
from support.slcan_pty import SLCAN_STATUS_RATE, PtyWire  # noqa: E402


def wait_until(cond, timeout):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        time.sleep(0.01)
    return cond()


def test_thruster_test_subprocess_over_slcan_pty():
    hw = load_hardware("bluerov2_heavy_dronecan")
    act = load_vehicle(hw.vehicle).actuators
    wire = PtyWire()
    bus = can.Bus(interface="slcan", channel=wire.paths[1], bitrate=hw.can.bitrate)
    sim = esc_sim_for_hardware(hw, bus, status_rate=SLCAN_STATUS_RATE).start()
    cmd = [sys.executable, "-m", "marine_sim.cli.hardware", "thruster-test",
           "bluerov2_heavy_dronecan", "--thruster", "t2", "--thrust", "10", "--duration",
           "30", "--arm", "--interface", "slcan", "--channel", wire.paths[0]]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        spinning = False
        end = time.monotonic() + 20.0
        while time.monotonic() < end:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if line.startswith("t ") and "link up (driving)" in line:
                measured = float(line.split("measured")[1].split()[0])
                if measured > 1.0:
                    spinning = True
                    break
        assert spinning, "".join(lines)
        sp = setpoints_for_commands(act, [0, 10, 0, 0, 0, 0, 0, 0], "thrust")
        assert sim.last_values[1] == round(sp.unit[1] * 8191)        # frames arrived intact
        assert all(sim.last_values[i] == 0 for i in (0, 2, 3, 4, 5, 6, 7))
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=10.0)
        lines.append(out)
        assert proc.returncode == 0, "".join(lines)
        assert "stopped: neutral sent" in out
        # the process is gone, so nothing can follow what the ESC holds last: wait for it
        assert wait_until(lambda: sim.last_values[1] == 0, 5.0), sim.last_values   # neutral
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        sim.stop()
        bus.shutdown()
        wire.close()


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
                                  "1.2", "--interface", "virtual", "--channel", channel])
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
