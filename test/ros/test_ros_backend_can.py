"""The real `simulator` node (subprocess) drives simulated DroneCAN ESCs in this process over
slcan on a pty pair: disarmed until the `arm` service, thrusters/cmd reaches the wire through
the backward chain, the measured speed comes back into /diagnostics, a stale command and
SIGINT leave neutral on the wire."""
from __future__ import annotations

import signal
import time

import can
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("serial")
pytest.importorskip("dronecan")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

from marine_sim.runtime.setpoints import setpoints_for_commands  # noqa: E402
from marine_sim.backends.esc_sim import esc_sim_for_hardware  # noqa: E402
from marine_sim.backends.hardware import load_hardware  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402
from support.slcan_pty import SLCAN_STATUS_RATE, PtyWire  # noqa: E402
from support.ros_tools import TIME_FACTOR, SimProcess, wait_for  # noqa: E402
from support.timing import slack  # noqa: E402

SHIPPED = load_hardware("bluerov2_heavy_dronecan")


def rig_file(tmp_path, channel):
    """The shipped BlueROV2 Heavy DroneCAN file, on our pty instead of /dev/ttyACM0."""
    with open(SHIPPED.source) as f:
        text = f.read().replace("channel: /dev/ttyACM0", f"channel: {channel}")
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_node_drives_dronecan_escs_over_slcan(ros, tmp_path, stop_signal):
    wire = PtyWire()
    bus = can.Bus(interface="slcan", channel=wire.paths[1], bitrate=SHIPPED.can.bitrate)
    esc = esc_sim_for_hardware(SHIPPED, bus, status_rate=SLCAN_STATUS_RATE).start()
    p = SimProcess("vehicle:=bluerov2_heavy", "backend:=can", "command_mode:=thrust",
                   f"hardware:={rig_file(tmp_path, wire.paths[0])}", "command_timeout:=0.5",
                   "diagnostics_rate:=5.0", "real_time_factor:=1.0")
    diag = ros.subscribe(DiagnosticArray, "/diagnostics", best_effort=False)
    pub = ros.publisher(Float64MultiArray, "thrusters/cmd")
    act = load_vehicle("bluerov2_heavy").actuators
    cmd = [10.0, 0, 0, 0, 0, 0, 0, 0]
    try:
        wait_for(lambda: len(diag) >= 2 or not p.alive(), 60, what="diagnostics")
        assert p.alive(), p.output()
        wait_for(lambda: pub.get_subscription_count() > 0, 10, what="command subscription")
        wait_for(lambda: esc.commands > 20, 10, what="RawCommand frames on the bus")
        for _ in range(10):                         # disarmed: commands do not reach the wire
            pub.publish(Float64MultiArray(data=cmd))
            time.sleep(0.05)
        assert all(v == 0 for v in esc.last_values.values()), esc.last_values
        r = ros.call(SetBool, "arm", SetBool.Request(data=True))
        assert r.success and "ARMED" in r.message, r.message
        want = round(setpoints_for_commands(act, cmd, "thrust").unit[0] * 8191)

        def diag_values():
            return {kv.key: kv.value for kv in diag.last().status[0].values}

        def until(cond, timeout, what, publish=True):
            """Wait for cond, publishing cmd at 20 Hz (a controller) unless publish is False;
            the last /diagnostics in the message if it times out."""
            timeout = slack(timeout)
            end = time.monotonic() + timeout
            while not cond() and time.monotonic() < end:
                if publish:
                    pub.publish(Float64MultiArray(data=cmd))
                time.sleep(0.05)
            assert cond(), f"timed out after {timeout} s waiting for {what}; last " \
                f"/diagnostics: {diag_values()}"

        until(lambda: esc.last_values.get(0) == want, 10, "the armed command on the wire")
        assert want > 0 and all(esc.last_values[i] == 0 for i in range(1, 8))
        until(lambda: float(diag_values()["measured_speed_t1"]) > 1.0
              and float(diag_values()["measured_voltage_t1"]) == pytest.approx(16.0)
              and float(diag_values()["measured_current_t1"]) > 0.0, 10,
              "the ESC's speed, voltage and current back in the node")
        # stale: no command for the 0.5 s timeout (+ one output period) -> neutral on the wire
        until(lambda: esc.last_values[0] == 0, 2.0, "neutral after the command timeout",
              publish=False)
        until(lambda: esc.last_values[0] == want, 5, "driving again")
        p.proc.send_signal(stop_signal)
        p.proc.wait(10 * TIME_FACTOR)                   # on this signal alone, before stop()'s own SIGINT
        assert p.stop() == 0, p.output()
        # the node is gone, so nothing can follow what the ESC holds last: wait for it
        wait_for(lambda: esc.last_values[0] == 0, 5, what="neutral last on the wire")
    finally:
        ros.unsubscribe_all()
        p.stop()
        esc.stop()
        bus.shutdown()
        wire.close()
