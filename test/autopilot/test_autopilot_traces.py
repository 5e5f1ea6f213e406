"""The real ArduSub 4.1-dev servo packets (test/data/traces/ardusub_boot_arm_manual.jsonl.gz,
described in test/data/traces/README.md) replayed into the JSON link: the boot's
3,302 frames of 1000 us and the disarmed 1500 / 0 leave the BlueROV2 Heavy exactly undriven
(the trajectory of a twin stepped with neutral pulses); the recorded dive (ch5-8 1620 us)
then dives it and the recorded forward stick (1400 1400 1600 1600) surges it north.
(The PX4 trace is replayed in test_autopilot_px4_outputs.py.)"""
import gzip
import json
import socket
import struct
import threading
from pathlib import Path

import numpy as np
import pytest

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map
from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink
from marine_sim.vehicle.file import load_vehicle

TRACE = Path(__file__).resolve().parents[1] / "data" / "traces" / "ardusub_boot_arm_manual.jsonl.gz"
START = (0.0, 0.0, 3.0)


def servo_packets():
    with gzip.open(TRACE, "rt") as f:
        return [r for r in map(json.loads, f) if "pwm" in r]


@pytest.fixture(scope="module")
def replayed():
    """Replay every recorded packet; per packet: (pwm, the vehicle's N, E, D after it)."""
    vehicle = load_vehicle("bluerov2_heavy")
    plant = SimPlant(vehicle, seed=2, config=PlantConfig(start_position=START))
    link = ArduPilotJsonLink(plant, load_channel_map("bluerov2_heavy", "ardupilot", vehicle),
                             port=0)
    stop = threading.Event()
    th = threading.Thread(target=link.serve, kwargs=dict(should_stop=stop.is_set), daemon=True)
    th.start()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(5.0)
    out = []
    try:
        for rec in servo_packets():
            sock.sendto(struct.pack("<HHI16H", rec["magic"], rec["frame_rate"],
                                    rec["frame_count"], *rec["pwm"]), link.address)
            reply = json.loads(sock.recv(4096).decode())
            out.append((rec["pwm"], reply["position"]))
    finally:
        stop.set()
        th.join(3)
        link.close()
        sock.close()
    return vehicle, link, out


def test_boot_and_disarmed_pulses_leave_it_exactly_undriven(replayed):
    vehicle, link, out = replayed
    boot = [k for k, (pwm, _) in enumerate(out) if set(pwm[:8]) == {1000}]
    assert len(boot) == 3302 and boot == list(range(3302))
    armed_moves = next(k for k, (pwm, _) in enumerate(out) if max(pwm[:8]) > 1500)
    twin = SimPlant(vehicle, seed=2, config=PlantConfig(start_position=START))
    neutral = twin.pwm_window[:, 1].copy()
    for k in range(armed_moves):                       # same frames, neutral pulses
        twin.step(1.0 / 1200, neutral, "pwm")
        if k in (3301, armed_moves - 1):
            # to the reply's 9 significant digits: one driven frame moves it far more
            assert np.abs(np.subtract(out[k][1], twin.sim.state_vector[:3])).max() < 1e-7
    assert link.status.no_pulse >= 8 * 3302 and link.status.bad_packets == 0


def test_recorded_dive_and_forward_sticks_move_it_that_way(replayed):
    _vehicle, _link, out = replayed

    def phase(first_pwm):
        ks = [k for k, (pwm, _) in enumerate(out) if pwm[:8] == first_pwm]
        return np.subtract(out[ks[-1]][1], out[ks[0]][1])
    dive = phase([1500] * 4 + [1620] * 4)
    forward = phase([1400, 1400, 1600, 1600] + [1500] * 4)
    # after packet 4000 the trace keeps every 10th packet: each 3 s phase is 0.3 s of frames
    assert dive[2] > 0.005 and np.abs(dive[:2]).max() < 0.2 * dive[2]            # down
    assert forward[0] > 0.005 and abs(forward[1]) < 0.2 * forward[0]             # north
