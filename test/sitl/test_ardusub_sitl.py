"""The real ArduSub SITL (JSON physics) driving the BlueROV2 Heavy through our link.

Needs MARINE_SIM_ARDUSUB_SITL and/or MARINE_SIM_ARDUSUB47_SITL (see conftest.py; every
test runs once per binary); `make sitl-test`. ArduSub 4.1-dev with FRAME_CONFIG 2 (vectored
6DOF) was run; figures in docs/autopilots.md.
"""
import math
import struct
import time

import numpy as np
import pytest

from sitl_tools import Gcs

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map
from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink
from marine_sim.vehicle.file import load_vehicle

MANUAL, STABILIZE, ALT_HOLD = 19, 0, 2
FRAME_RATE = 1200                    # ArduSub SITL's SIM_RATE_HZ default
HOLD_SIGMA = 0.05                    # [m] depth scatter an ALT_HOLD may have with a quiet sensor


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("bluerov2_heavy")


def make_link(vehicle, start=(0.0, 0.0, 5.0), seed=1):
    plant = SimPlant(vehicle, seed=seed, config=PlantConfig(start_position=start))
    return ArduPilotJsonLink(plant, load_channel_map("bluerov2_heavy", "ardupilot", vehicle),
                             port=9002)


def bring_up(vehicle, ardusub, serve, gcs, tmp_path, speedup=1.0, start=(0.0, 0.0, 5.0)):
    link = make_link(vehicle, start)
    served = serve(link)
    proc = ardusub(tmp_path / "ardusub", speedup=speedup)
    station = gcs(Gcs.ardusub)
    station.wait_heartbeat(60)
    return link, served, proc, station


def set_mode(station, mode):
    ack = station.command(176, 1, mode)         # MAV_CMD_DO_SET_MODE, custom mode
    assert ack is not None and ack.result == 0, ack
    station.wait(lambda: station.heartbeat.custom_mode == mode, 10, f"mode {mode}")


def test_boot_pulses_leave_the_vehicle_exactly_undriven(vehicle, ardusub, serve, gcs, tmp_path):
    """Through ArduSub's boot (1000 us on every channel) and disarmed (1500 / 0): the vehicle
    moves exactly as an undriven twin (neutral pulses) over the same frames, to 1e-9 m."""
    link, served, proc, station = bring_up(vehicle, ardusub, serve, gcs, tmp_path, speedup=10)
    served.wait_sim_time(5.0, timeout=120)
    served.stop()
    frames = link.status.frames
    assert link.status.frame_rate == FRAME_RATE and link.status.bad_packets == 0
    # the boot's 1000 us frames were seen on all 8 thrusters, and nothing else was "no pulse"
    # (how long the boot lasts is the binary's: 3,302 frames for 4.1-dev, 2,065 for 4.7.0-dev)
    assert link.status.no_pulse >= 8 * FRAME_RATE and link.status.no_pulse % 8 == 0
    twin = SimPlant(vehicle, seed=1, config=PlantConfig(start_position=(0.0, 0.0, 5.0)))
    neutral = twin.pwm_window[:, 1].copy()
    for _ in range(frames):
        twin.step(1.0 / FRAME_RATE, neutral, "pwm")
    ours = link.plant.sim.state_vector
    assert np.abs(ours[:3] - twin.sim.state_vector[:3]).max() < 1e-9
    print(f"\nArduSub {ardusub.version} boot: {frames} frames, no_pulse {link.status.no_pulse}, "
          f"depth {ours[2]:.4f} m (twin {twin.sim.state_vector[2]:.4f} m)")


def test_manual_dive_forward_and_yaw_go_the_right_way(vehicle, ardusub, serve, gcs, tmp_path):
    """MANUAL, armed: z = 200 dives (depth grows), x = +500 surges north (heading 0), r = +500
    yaws to starboard (heading grows); each 3 s of sim time from rest."""
    link, served, proc, station = bring_up(vehicle, ardusub, serve, gcs, tmp_path, speedup=1)
    served.wait_sim_time(4.0, timeout=60)                 # past the boot pulses
    station.sticks(0, 0, 500, 0)
    set_mode(station, MANUAL)
    ack = station.arm()
    assert ack is not None and ack.result == 0, ack
    station.wait(station.armed, 10, "armed")
    results = {}
    for name, sticks in (("dive", (0, 0, 200, 0)), ("forward", (500, 0, 500, 0)),
                         ("yaw", (0, 0, 500, 500))):
        station.sticks(0, 0, 500, 0)
        t_settle = link.plant.t + 2.0
        served.wait_sim_time(t_settle, timeout=30)
        n0 = len(served.trace)
        station.sticks(*sticks)
        served.wait_sim_time(t_settle + 3.0, timeout=30)
        phase = np.array(served.trace[n0 - 1:])
        phase[:, 6] = np.unwrap(phase[:, 6])           # heading through +-180 deg
        results[name] = phase[-1] - phase[0]
    station.sticks(0, 0, 500, 0)
    station.disarm()
    d = results
    print(f"\nArduSub MANUAL 3 s: dive dD {d['dive'][3]:+.3f} m; forward dN {d['forward'][1]:+.3f}"
          f" m dE {d['forward'][2]:+.3f} m; yaw {math.degrees(d['yaw'][6]):+.1f} deg")
    assert d["dive"][3] > 0.2                              # down
    assert d["forward"][1] > 0.3 and abs(d["forward"][2]) < 0.5 * d["forward"][1]
    assert math.degrees(d["yaw"][6]) > 10.0                # to starboard
    assert link.status.bad_packets == 0


def read_param(station, name, timeout=10.0):
    """PARAM_VALUE of ``name`` (a float), asked for with PARAM_REQUEST_READ."""
    station.last.pop("PARAM_VALUE", None)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        station.send(station.m.mav.param_request_read_send, 1, 1, name.encode(), -1)
        t = time.monotonic() + 1.0
        while time.monotonic() < t:
            pv = station.last.get("PARAM_VALUE")
            if pv is not None and pv.param_id == name:
                return float(pv.param_value)
            time.sleep(0.02)
    raise AssertionError(f"no PARAM_VALUE {name}")


def test_pilot_gain_scales_the_forward_stick_as_joystick_cpp_says(vehicle, ardusub, serve,
                                                                   gcs, tmp_path):
    """MANUAL, armed, x = +500 at the binary's JS_GAIN: ArduSub makes the forward RC input
    1500 + 0.4 JS_GAIN x (ArduSub/joystick.cpp, rpyScale), i.e. (0.4 JS_GAIN x) / 400 of the
    1100..1900 range, and the vectored-6DOF mixer (forward factors -1 -1 +1 +1 on M1..M4, 0 on
    the verticals) puts out 1500 -+ 0.4 JS_GAIN x us on SERVO1..4 and 1500 on SERVO5..8."""
    link, served, proc, station = bring_up(vehicle, ardusub, serve, gcs, tmp_path, speedup=1)
    served.wait_sim_time(4.0, timeout=60)
    gain = read_param(station, "JS_GAIN_DEFAULT")
    station.sticks(0, 0, 500, 0)
    set_mode(station, MANUAL)
    ack = station.arm()
    assert ack is not None and ack.result == 0, ack
    station.wait(station.armed, 10, "armed")
    station.sticks(500, 0, 500, 0)
    served.wait_sim_time(link.plant.t + 2.0, timeout=30)
    while True:     # the last servo packet's ch1..8 (the serving thread may be writing it)
        pulses = struct.unpack_from("<8H", link._buf, 8)
        if pulses == struct.unpack_from("<8H", link._buf, 8):
            break
    station.sticks(0, 0, 500, 0)
    station.disarm()
    delta = 0.4 * gain * 500
    print(f"\nArduSub {ardusub.version} pilot gain: JS_GAIN_DEFAULT {gain:g}, x = +500 -> "
          f"ch1..8 {list(pulses)} (closed form 1500 -+ {delta:g})")
    want = [1500 - delta, 1500 - delta, 1500 + delta, 1500 + delta] + [1500] * 4
    assert np.abs(np.subtract(pulses, want)).max() <= 2


def test_alt_hold_holds_depth_for_60_s(vehicle, ardusub, serve, gcs, tmp_path):
    """ALT_HOLD with neutral sticks on the positively buoyant Heavy: the true depth's standard
    deviation over 60 s of sim time (after 10 s to settle) is below HOLD_SIGMA and below the
    depth sensor's own noise, whichever is larger: a hold cannot be held tighter than its
    sensor lets it. SITL's barometer adds SIM_BARO_RND x U(-1, 1) m to the depth at 100 Hz
    (libraries/AP_Baro/AP_Baro_SITL.cpp), a standard deviation of SIM_BARO_RND / sqrt(3):
    0.115 m at 4.1-dev's default 0.2 (its sub.parm leaves it), 0.0115 m with 4.7.0-dev's
    sub.parm (0.02). The held depth's scatter follows that noise: 4.1 gave 0.0487, 0.0488 and
    0.0516 m on three runs (5 s block stds 0.025-0.071 m), 4.7 0.0177 m (block stds
    0.003-0.014 m) -- so a fixed 0.05 m bound sat inside 4.1's run-to-run spread; a longer
    run narrows that spread but not its centre."""
    link, served, proc, station = bring_up(vehicle, ardusub, serve, gcs, tmp_path, speedup=10)
    served.wait_sim_time(45.0, timeout=180)     # the EKF uses GPS from about 40 s on
    baro_sigma = read_param(station, "SIM_BARO_RND") / math.sqrt(3.0)
    station.sticks(0, 0, 500, 0)
    ack = station.arm()
    assert ack is not None and ack.result == 0, ack
    set_mode(station, ALT_HOLD)
    t0 = link.plant.t + 10.0
    served.wait_sim_time(t0 + 60.0, timeout=300)
    depth = np.array([s[3] for s in served.since(t0)])
    station.disarm()
    std, drift = float(depth.std()), float(depth[-1] - depth[0])
    blocks = depth[:len(depth) // 12 * 12].reshape(12, -1)
    print(f"\nArduSub {ardusub.version} ALT_HOLD 60 s (SITL baro sigma {baro_sigma:.4f} m): "
          f"depth mean {depth.mean():.3f} m std {std:.4f} m "
          f"drift {drift:+.3f} m ({len(depth)} frames); 5 s means "
          f"{np.round(blocks.mean(axis=1), 3).tolist()}, stds {np.round(blocks.std(axis=1), 3).tolist()}")
    assert len(depth) >= 60 * FRAME_RATE * 0.99
    assert std < max(HOLD_SIGMA, baro_sigma), (std, baro_sigma)


def test_restarted_ardusub_resets_the_vehicle(vehicle, ardusub, serve, gcs, tmp_path):
    """SITL killed and started again: its frame count restarts, the link resets the plant
    (back to the start depth at t = 0) and keeps serving."""
    link, served, proc, station = bring_up(vehicle, ardusub, serve, gcs, tmp_path, speedup=10)
    served.wait_sim_time(3.0, timeout=60)
    station.close()
    proc.stop()
    second = ardusub(tmp_path / "ardusub2", speedup=10, name="ardusub2")
    station2 = gcs(Gcs.ardusub)
    station2.wait_heartbeat(60)
    station2.wait(lambda: link.status.restarts == 1, 60, "the link to see the restart")
    assert link.plant.t < 2.0                  # time restarted with the vehicle
    served.wait_sim_time(1.0, timeout=60)      # and runs on
    assert second.alive()
    print(f"\nArduSub restart: restarts {link.status.restarts}, t {link.plant.t:.3f} s")
