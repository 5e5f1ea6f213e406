"""The real PX4 SITL of the control-allocation line (>= 1.14 airframe files; built from
UoA-DTRG/PX4-Autopilot c7a09d8ac6, `git describe` v1.13.0-alpha1-6821, main of 2024-07)
flying the BlueROV2 Heavy, airframe 1022_gazebo-classic_uuv_bluerov2_heavy, with the shipped
config/autopilot/bluerov2_heavy.yaml, over simulator_mavlink (HIL_SENSOR /
HIL_ACTUATOR_CONTROLS, PX4 the TCP client of 4560).

Needs MARINE_SIM_PX4_SITL_NEW (+ MARINE_SIM_PX4_ROOT_NEW, see conftest.py); `make sitl-test`.
The link is paced to 2x real time so that the GCS's wall-clock stick stream keeps up.
MANUAL in this PX4 (uuv_att_control): torque = (roll, -pitch, yaw) sticks, thrust x =
throttle ((z / 1000) * 2 - 1: z = 500 is neutral); thrust y and z are not passed on, so there
is no heave in MANUAL, and the UUV apps start no position controller (no depth hold).
Set MARINE_SIM_SITL_TRACE_OUT=<file.jsonl.gz> to keep the MANUAL run's answers as a trace.

Run on 2026-12-22 (figures in docs/autopilots.md).
"""
import gzip
import json
import math
import os
import time

import numpy as np
import pytest

from sitl_tools import local_position_errors, px4_bring_up, restart_px4

from marine_sim.autopilot import PlantConfig, SimPlant
from marine_sim.vehicle.file import load_vehicle

START = (0.0, 0.0, 3.0)
NEUTRAL = (0, 0, 500, 0)          # MANUAL_CONTROL x, y, z, r: z 500 = throttle 0


@pytest.fixture(scope="module")
def heavy():
    return load_vehicle("bluerov2_heavy")


class Recorder:
    """Every HIL_ACTUATOR_CONTROLS the link applies, in order, with the stick phase."""

    def __init__(self, link):
        self.frames, self.phase, self.t0 = [], "boot", time.time()
        apply = link._apply_controls

        def recording(controls, mode):
            self.frames.append((time.time(), link.plant.t, self.phase, list(controls),
                                int(mode)))
            apply(controls, mode)
        link._apply_controls = recording

    def during(self, phase):
        return [(c, m) for _w, _t, p, c, m in self.frames if p == phase]

    def write(self, path):
        with gzip.open(path, "wt") as f:
            for w, t, p, c, m in self.frames:
                f.write(json.dumps({"t_wall": round(w, 6), "t_sim": round(t, 6), "phase": p,
                                    "dir": "px4>sim", "msg": {
                                        "mavpackettype": "HIL_ACTUATOR_CONTROLS",
                                        "controls": [float(v) for v in c], "mode": m}},
                                   separators=(",", ":")) + "\n")


def bring_up(heavy, px4_ca, serve, gcs, workdir, odometry_rate=0.0, rtf=2.0, record=False):
    recorders = []

    def recording(link):
        if record:
            recorders.append(Recorder(link))
    link, served, proc, station = px4_bring_up(heavy, "bluerov2_heavy", px4_ca, serve, gcs,
                                               workdir, START, NEUTRAL, 120, odometry_rate, rtf,
                                               before_serve=recording)
    return link, served, proc, station, (recorders[0] if recorders else None)


def arm_manual(station, link):
    """Arm with neutral sticks, then MANUAL. This PX4 runs its arming checks on every MAVLink
    arm command, forced or not (Commander::arm), and in MANUAL it wants the throttle below
    -0.8 ("Arming denied: high throttle"), i.e. the UUV's surge stick at full astern. So arm
    in ALTCTL (main mode 2: a climb-rate mode only wants the throttle not above centre), then
    switch to MANUAL."""
    ack = station.command(176, 1, 2)                # MAV_CMD_DO_SET_MODE: main mode ALTCTL
    assert ack is not None and ack.result == 0, (ack, station.texts[-5:])
    ack = station.arm()
    assert ack is not None and ack.result == 0, (ack, station.texts[-5:])
    station.wait(lambda: link.status.armed, 20, "PX4's outputs armed (mode 129)")
    ack = station.command(176, 1, 1)                # main mode MANUAL
    assert ack is not None and ack.result == 0, (ack, station.texts[-5:])


def test_heavy_manual_neutral_surge_and_yaw_follow_the_ca_geometry(heavy, px4_ca, serve, gcs,
                                                                   tmp_path):
    """Boot, arm in MANUAL with neutral sticks: all eight outputs exactly 0 (nothing is
    driven; the buoyant Heavy moves as an undriven twin). Throttle +0.5 (z = 750): the CA of
    airframe 1022 (rotor axes (1,-1,0), (1,1,0), (1,1,0), (1,-1,0), verticals along z)
    allocates a pure surge: outputs 0..3 equal and positive, 4..7 zero; through the map the
    Heavy surges north. Yaw r = +500: nose to starboard, the horizontal outputs antisymmetric
    (0 and 3 against 1 and 2, the CA's yaw moments), and the verticals still 0."""
    link, served, proc, station, rec = bring_up(heavy, px4_ca, serve, gcs, tmp_path / "px4",
                                                record=True)
    served.wait_sim_time(8.0, timeout=120)
    rec.phase = "arming"
    arm_manual(station, link)
    rec.phase = "neutral"
    served.wait_sim_time(link.plant.t + 3.0, timeout=60)
    neutral_end = served.trace[-1]              # (t, N, E, D, ...) after one frame
    results = {}
    for name, sticks in (("surge", (0, 0, 750, 0)), ("yaw", (0, 0, 500, 500))):
        rec.phase = "settle_" + name
        station.sticks(*NEUTRAL)
        served.wait_sim_time(link.plant.t + 1.0, timeout=60)
        n0 = len(served.trace)
        rec.phase = name
        station.sticks(*sticks)
        served.wait_sim_time(link.plant.t + 3.0, timeout=60)
        phase = np.array(served.trace[n0 - 1:])
        phase[:, 6] = np.unwrap(phase[:, 6])
        results[name] = phase[-1] - phase[0]
    rec.phase = "disarm"
    station.sticks(*NEUTRAL)
    station.disarm()
    served.wait_sim_time(link.plant.t + 1.0, timeout=60)
    st = link.status
    out = os.environ.get("MARINE_SIM_SITL_TRACE_OUT")
    if out:
        rec.write(out)

    neutral = np.array([c[:8] for c, m in rec.during("neutral") if m & 128])
    surge = np.array([c[:8] for c, m in rec.during("surge") if m & 128][-100:])
    yaw = np.array([c[:8] for c, m in rec.during("yaw") if m & 128][-100:])
    before = np.array([f[3][:8] for f in rec.frames if f[1] <= neutral_end[0] + 1e-9])
    rest = np.array([f[3][8:] for f in rec.frames])
    twin = SimPlant(heavy, seed=4, config=PlantConfig(start_position=START))
    for _ in range(round(neutral_end[0] / link.dt)):
        twin.step(link.dt, [0.0] * twin.n_thrusters, "normalized")
    off_twin = float(np.abs(np.subtract(neutral_end[1:4], twin.sim.state_vector[:3])).max())
    print(f"\nPX4 CA Heavy: armed neutral {len(neutral)} frames, |outputs| max "
          f"{np.abs(neutral).max():.4f}; off the undriven twin {off_twin:.2e} m"
          f"\n  surge outputs {np.round(surge[-1], 4).tolist()}  dN {results['surge'][1]:+.3f} m "
          f"dE {results['surge'][2]:+.3f} m dD {results['surge'][3]:+.3f} m"
          f"\n  yaw outputs {np.round(yaw[-1], 4).tolist()}  heading "
          f"{math.degrees(results['yaw'][6]):+.1f} deg"
          f"\n  status: out_of_range {st.out_of_range} fill {st.fill_values} refused "
          f"{st.refused_frames} unmapped {st.unmapped_moving} mismatch {st.mismatch!r}")
    assert not st.mismatch and st.refused_frames == 0 and st.bad_packets == 0
    assert len(neutral) > 500 and np.abs(before).max() == 0.0
    assert off_twin < 1e-6
    assert np.all(rest == 0.0)                              # outputs 9..16: no function
    assert np.all(surge[:, :4] > 0.05) and np.ptp(surge[:, :4], axis=1).max() < 1e-3
    vert = surge[:, 4:8]      # CA_ROTOR4..7 axes z -1, +1, +1, -1; 4, 5 forward of 6, 7
    assert np.abs(-vert[:, 0] + vert[:, 1] + vert[:, 2] - vert[:, 3]).max() < 0.01  # no heave
    assert np.all(-vert[:, 0] + vert[:, 1] > 0.05)   # front pair pushes down: nose-down moment
    assert results["surge"][1] > 0.03 and abs(results["surge"][2]) < 0.3 * results["surge"][1]
    assert np.abs(yaw[:, 4:]).max() < 1e-3
    assert np.all(yaw[:, 0] < 0) and np.all(yaw[:, 2] < 0)     # yaw moment of rotors 0, 2
    assert np.all(yaw[:, 1] > 0) and np.all(yaw[:, 3] > 0)     # (px Fy - py Fx) is -0.8
    assert np.abs(yaw[:, 4:8]).max() < 1e-3
    assert math.degrees(results["yaw"][6]) > 10.0


def test_ekf2_fuses_the_odometry_stream_on_its_defaults(heavy, px4_ca, serve, gcs, tmp_path):
    """No parameter changed: this version's EKF2 defaults (EKF2_EV_CTRL 15, EKF2_EV_DELAY 0)
    fuse ODOMETRY (50 Hz, our true pose): with no GPS under water, LOCAL_POSITION_NED tracks
    the true north / east within 0.1 m while the Heavy surges from 3 m depth. Its height
    reference stays baro (EKF2_HGT_REF 1 = GPS, absent, so baro): the local z origin is where
    PX4 booted, so z reads depth - 3 m (the start depth, within 0.1 m), not the vision z."""
    link, served, proc, station, _ = bring_up(heavy, px4_ca, serve, gcs, tmp_path / "px4",
                                              odometry_rate=50.0)
    served.wait_sim_time(15.0, timeout=120)
    arm_manual(station, link)
    station.sticks(0, 0, 1000, 0)
    served.wait_sim_time(link.plant.t + 6.0, timeout=60)
    errors = local_position_errors(station, link)
    x = link.plant.sim.state_vector
    station.sticks(*NEUTRAL)
    station.disarm()
    assert errors, f"no LOCAL_POSITION_NED from PX4; texts {station.texts[-8:]}"
    err = np.array(errors)
    print(f"\nPX4 CA EKF2 with ODOMETRY on defaults: {len(err)} LOCAL_POSITION_NED, |error| "
          f"median {np.median(err, axis=0).round(4).tolist()} m, max {err.max():.4f} m; "
          f"vehicle N {x[0]:.3f} m D {x[2]:.3f} m; gps sent {link.status.gps_sent}")
    assert link.status.gps_sent == 0                       # under water: no fix
    assert err[:, :2].max() < 0.1 and x[0] > 0.1
    assert np.abs(err[:, 2] - START[2]).max() < 0.1


def test_restarted_px4_reconnects_and_resets(heavy, px4_ca, serve, gcs, tmp_path):
    """PX4 killed and started again: a new TCP connection, the vehicle reset (sim time back
    to 0), lockstep again, and the map still fits (no mismatch) after the new boot."""
    link, served, proc, station, _ = bring_up(heavy, px4_ca, serve, gcs, tmp_path / "px4",
                                              rtf=0)
    served.wait_sim_time(3.0, timeout=120)
    answered = restart_px4(link, served, proc, station, px4_ca, tmp_path / "px4b", timeout=90)
    st = link.status
    print(f"\nPX4 CA restart: restarts {st.restarts}, answered {answered} -> {st.answered}, "
          f"unanswered {st.unanswered}, t {link.plant.t:.3f} s")
    assert link.plant.t < 3.0 and st.answered > answered and st.stale_answers == 0
    assert not st.mismatch
