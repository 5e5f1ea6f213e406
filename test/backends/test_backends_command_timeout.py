"""The runner's command timeout on a hardware wire: neutral within one output period of the
deadline, at any real-time factor.

A Runner drives a real DroneCAN sink on python-can's virtual bus with the simulated ESCs
(``esc_sim``); one thruster command is given once. The wire must carry neutral
``command_timeout`` wall seconds after the command arrived, plus at most one output period
(1 / command_rate) and a scheduling allowance, also when the runner is far behind real time:
at real-time factor 0.1 its sink updates come every 200 ms of wall time, so a timeout applied
only at those updates would be up to 200 ms late.
"""
from __future__ import annotations

import threading
import time
import uuid

import can
import pytest

from support.timing import slack, wait_until  # noqa: E402

from marine_sim.backends import make_sink  # noqa: E402
from marine_sim.backends.esc_sim import esc_sim_for_hardware  # noqa: E402
from marine_sim.backends.hardware import parse_hardware  # noqa: E402
from marine_sim.runtime.runner import Runner, RunnerConfig  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402

RATE = 50.0           # [Hz] the sink's output rate: one period is 20 ms
TIMEOUT = 0.3         # [s] the runner's command_timeout


def wait_for(cond, timeout):
    return wait_until(cond, timeout, step=0.0005)     # a fine step: the delay is measured


@pytest.mark.parametrize("rtf", [0.84, 0.1])
def test_neutral_on_the_wire_one_period_after_the_command_timeout(rtf):
    channel = f"timeout-{uuid.uuid4().hex}"
    hw = parse_hardware({"vehicle": "bluerov2_heavy", "backend": "can", "command_rate": RATE,
                         # stale_timeout far above the command timeout: a runner stalled by
                         # a loaded machine must not end the test early by the stale rule
                         "stale_timeout": 2.0, "link_timeout": 0.5,
                         "can": {"interface": "virtual", "channel": channel},
                         "thrusters": [{"name": f"t{i + 1}", "index": i} for i in range(8)]},
                        "<test rig>")
    vehicle = load_vehicle(hw.vehicle_path)
    sim = esc_sim_for_hardware(hw, can.Bus(interface="virtual", channel=channel)).start()
    sink = make_sink(hw, vehicle)
    sink.open(strict=True)
    # physics 100 Hz, the sink updated every 2 steps: 20 ms of sim time, 20 ms / rtf of wall
    runner = Runner(vehicle, RunnerConfig(rate=100.0, integration_step=0.01,
                                          command_timeout=TIMEOUT, real_time_factor=rtf,
                                          events={"sink": 2}), sink)
    thread = threading.Thread(target=runner.run, daemon=True)
    try:
        assert wait_for(lambda: sink.health()["link"] == "up", slack(2.0))
        sink.arm(True)
        assert sink.armed
        thread.start()
        assert wait_for(lambda: runner.k > 10, slack(5.0))          # running, sink updated
        assert runner.submit_thrusters([10.0] * 8) is None
        arrived = float(runner.inputs.thrusters.wall.max())     # the intake's wall stamp
        values = lambda: [sim.last_values.get(i, 0) for i in range(8)]  # noqa: E731
        assert wait_for(lambda: all(v != 0 for v in values()), TIMEOUT), values()   # driven
        assert wait_for(lambda: all(v == 0 for v in values()), TIMEOUT + slack(1.0))
        neutral_at = time.monotonic()
        delay = neutral_at - arrived
        print(f"\nrtf {rtf}: neutral on the wire {1e3 * delay:.1f} ms after the command "
              f"(timeout {1e3 * TIMEOUT:.0f} ms, period {1e3 / RATE:.0f} ms)")
        assert delay <= TIMEOUT + 1.0 / RATE + slack(0.01)
        if rtf <= 0.5:
            # the hull's own (sim-time) timeout is 3 s of wall time away: only the wall
            # deadline the setpoints carry can have stopped the thrusters, and not before it
            assert delay >= TIMEOUT
            assert int(sink.health().get("command_timeouts", "0")) == 8
        # (at 0.84 a runner catching up after a stall may run sim time faster than the wall
        # clock for a moment, so the hull's timeout may come first: earlier is safe)
    finally:
        runner.stop()
        thread.join(timeout=5.0)
        sink.close()
        sim.stop()
