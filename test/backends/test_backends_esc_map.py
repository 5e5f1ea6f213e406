"""One ESC map, the vehicle file's, for the simulated hull and every wire that carries pulses.

Closed forms: an ESC with window 1000-2000 us, neutral 1500 us and no deadband outputs
u = (pulse - 1500) / 500; at 1950 us that is 0.9, and the pulse of u = 0.9 is 1950 us (a wire
with the old fixed 1500 +- 400 law computed 1.125 and sent 1900 us). The MAVLink sink's pulses
are checked where they arrive, at a pymavlink ArduSub peer on 127.0.0.1.
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from peers.mavlink_peer import ArduSubPeer  # noqa: E402

from marine_sim.actuators import inverse  # noqa: E402
from marine_sim.backends.hardware import (HardwareConfig, MavlinkLink, ThrusterChannel,  # noqa: E402
                                          parse_hardware)
from marine_sim.backends.mavlink_sink import MavlinkSink  # noqa: E402
from marine_sim.backends.shaping import wire_fractions  # noqa: E402
from marine_sim.errors import HardwareFileError  # noqa: E402
from marine_sim.runtime.setpoints import setpoints_for_commands  # noqa: E402
from marine_sim.vehicle.file import config_dir, load_vehicle  # noqa: E402

WIDE = "pwm_min: 1000, pwm_max: 2000, neutral: 1500"


@pytest.fixture(scope="module")
def wide_vehicle(tmp_path_factory):
    """The BlueROV2 Heavy file with its ESCs' window widened to 1000-2000 us."""
    text = (config_dir() / "bluerov2_heavy.yaml").read_text()
    assert text.count("pwm_min: 1100, pwm_max: 1900, neutral: 1500") == 1   # the one anchor
    path = tmp_path_factory.mktemp("esc") / "bluerov2_wide.yaml"
    path.write_text(text.replace("pwm_min: 1100, pwm_max: 1900, neutral: 1500", WIDE))
    return load_vehicle(str(path))


def test_the_hull_and_the_wire_read_1950_us_alike(wide_vehicle):
    act = wide_vehicle.actuators
    esc = act.thrusters[0].esc
    assert (esc.pwm_min, esc.neutral, esc.pwm_max) == (1000.0, 1500.0, 2000.0)
    assert inverse.esc_unit(act, 0, 1950.0) == pytest.approx(0.9, abs=1e-15)    # the hull
    assert esc.unit(1950.0) == pytest.approx(0.9, abs=1e-15) and esc.pulse(0.9) == 1950.0
    sp = setpoints_for_commands(act, [1950.0] * 8, "pwm")
    assert sp.unit == pytest.approx([0.9] * 8, abs=1e-9)
    assert sp.pwm == pytest.approx([1950.0] * 8, abs=1e-6)
    chans = [ThrusterChannel("t1", 1, command="pwm"),
             ThrusterChannel("t2", 2, command="pwm", reversed=True)]
    f = wire_fractions(sp, chans, [0, 1])
    assert f == pytest.approx([0.9, -0.9], abs=1e-9)
    assert [esc.pulse(x) for x in f] == pytest.approx([1950.0, 1050.0], abs=1e-6)


def test_the_mavlink_wire_sends_the_vehicles_pulse(wide_vehicle):
    """rc_override through the sink to a peer: 1950 us asked, 1950 us on the wire (not 1900),
    the reversed thruster mirrored in the ESC's own half range (1050 us), neutral 1500 us."""
    peer = ArduSubPeer().start()
    act = wide_vehicle.actuators
    chans = tuple(ThrusterChannel(f"t{k}", k, command="pwm", reversed=k == 2)
                  for k in range(1, 9))
    hw = HardwareConfig("rig.yaml", "bluerov2_heavy", "mavlink", 50.0, 0.3, 0.6, chans,
                        mavlink=MavlinkLink(f"udpout:127.0.0.1:{peer.port}",
                                            output="rc_override", heartbeat_rate=5.0))
    sink = MavlinkSink(hw, wide_vehicle)
    sink.open()
    try:
        end = time.monotonic() + 5.0
        while sink.health()["link"] != "up" and time.monotonic() < end:
            time.sleep(0.01)
        sink.arm(True)
        assert sink.armed
        sp = setpoints_for_commands(act, [1950.0, 1950.0] + [1500.0] * 6, "pwm")
        t0 = time.monotonic()
        for _ in range(10):
            sink.write(sp, 0.0)
            time.sleep(0.02)
        got = [[m.chan1_raw, m.chan2_raw, m.chan3_raw]
               for _t, m in peer.messages("RC_CHANNELS_OVERRIDE", t0)]
        assert got and got[-1] == [1950, 1050, 1500], got[-3:]
        assert act.thrusters[0].esc.unit(got[-1][0]) == pytest.approx(0.9, abs=1e-12)
    finally:
        sink.close()
        peer.stop()


def rig(thruster):
    raw = {"vehicle": "bluerov2_heavy", "backend": "mavlink",
           "mavlink": {"connection": "udpout:127.0.0.1:1"}, "thrusters": [thruster]}
    return parse_hardware(raw, "rig.yaml")


def test_a_hardware_window_that_contradicts_the_vehicle_is_refused_naming_both():
    with pytest.raises(HardwareFileError) as err:
        rig({"name": "t3", "servo": 3, "command": "pwm", "pwm_min": 1000, "pwm_max": 2000})
    text = str(err.value)
    assert text.startswith("rig.yaml: thrusters[0].pwm_min: pwm_min 1000 us contradicts")
    assert "bluerov2_heavy.yaml" in text and "thruster t3" in text
    assert "1100-1900 us, neutral 1500 us" in text


def test_a_hardware_window_that_agrees_is_taken_and_only_for_pwm():
    hw = rig({"name": "t3", "servo": 3, "command": "pwm", "pwm_min": 1100, "neutral": 1500,
              "pwm_max": 1900})
    assert hw.thrusters[0].name == "t3"
    with pytest.raises(HardwareFileError, match="applies to command pwm only"):
        rig({"name": "t3", "servo": 3, "command": "raw", "neutral": 1500})


def test_the_shipped_ardusub_files_state_the_vehicles_window():
    from marine_sim.backends.hardware import load_hardware

    for name in ("bluerov2_heavy_ardusub", "bluerov2_heavy_ardusub_manual"):
        load_hardware(name)                      # would raise on a contradiction
    text = (config_dir() / "hardware" / "bluerov2_heavy_ardusub.yaml").read_text()
    assert text.count("pwm_min: 1100, neutral: 1500, pwm_max: 1900") == 8


def test_the_t200_fit_reads_its_data_through_the_same_map():
    from marine_sim.actuators import t200

    assert [t200.DATA_ESC.unit(p) for p in (1100, 1300, 1500, 1700, 1900)] == \
        pytest.approx([-1.0, -0.5, 0.0, 0.5, 1.0])
    assert np.isfinite(t200.model_speed_current((0.0127, 0.47, 9e-5, 9e-5, 1.0, 1e-6), 16.0,
                                                [1300, 1700])[0]).all()


def test_the_dronecan_wire_carries_the_same_esc_output(wide_vehicle):
    """RawCommand of 1950 us through the 1000-2000 us map: round(0.9 x 8191) = 7372 at the
    simulated ESCs on python-can's virtual bus (the old law's 1.125 clipped to 8191)."""
    import uuid

    import can

    from marine_sim.backends import make_sink
    from marine_sim.backends.esc_sim import esc_sim_for_hardware

    channel = f"escmap-{uuid.uuid4().hex}"
    hw = parse_hardware({"vehicle": str(wide_vehicle.source), "backend": "can",
                         "can": {"interface": "virtual", "channel": channel},
                         "thrusters": [{"name": f"t{i + 1}", "index": i} for i in range(8)]},
                        "rig.yaml")
    sim = esc_sim_for_hardware(hw, can.Bus(interface="virtual", channel=channel)).start()
    sink = make_sink(hw, wide_vehicle)
    sink.open(strict=True)
    try:
        end = time.monotonic() + 5.0
        while sink.health()["link"] != "up" and time.monotonic() < end:
            time.sleep(0.01)
        sink.arm(True)
        sp = setpoints_for_commands(wide_vehicle.actuators, [1950.0] + [1500.0] * 7, "pwm")
        end = time.monotonic() + 5.0
        while sim.last_values.get(0) != 7372 and time.monotonic() < end:
            sink.write(sp, 0.0)
            time.sleep(0.02)
        assert sim.last_values.get(0) == 7372 == round(0.9 * 8191)
        assert all(sim.last_values.get(i) == 0 for i in range(1, 8))
    finally:
        sink.close()
        sim.stop()
