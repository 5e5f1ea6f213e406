"""The real PX4 SITL (v1.11-dev, HippoCampus fork, airframe 1021_uuv_hippocampus) flying the
HippoCampus through our HIL link with the shipped uuv_x map.

Needs MARINE_SIM_PX4_SITL (+ MARINE_SIM_PX4_ROOT, see conftest.py); `make sitl-test`.
The link is paced to 2x real time so that the GCS's wall-clock stick stream keeps up.
"""
import struct
import time

import numpy as np
import pytest

from sitl_tools import Gcs, local_position_errors, px4_bring_up, restart_px4

from marine_sim.core.dynamics import X_NU
from marine_sim.vehicle.file import load_vehicle

START = (0.0, 0.0, 3.0)
MAV_PARAM_TYPE_INT32 = 6


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("hippocampus")


def bring_up(vehicle, px4, serve, gcs, workdir, odometry_rate=0.0, rtf=2.0):
    # PX4 v1.11 MANUAL: z 0 = no thrust
    return px4_bring_up(vehicle, "hippocampus", px4, serve, gcs, workdir, START, (0, 0, 0, 0),
                        90, odometry_rate, rtf)


def arm_manual(station, link):
    ack = station.command(176, 1, 1)                # MAV_CMD_DO_SET_MODE: main mode MANUAL
    assert ack is not None and ack.result == 0, ack
    ack = station.arm()
    assert ack is not None and ack.result == 0, (ack, station.texts[-5:])
    station.wait(lambda: link.status.armed, 20, "PX4's outputs armed (mode 129)")


def test_armed_with_neutral_sticks_nothing_moves(vehicle, px4, serve, gcs, tmp_path):
    """Boot, arm, 5 s of neutral sticks: PX4's fill values (index 4 = -1, 5..15 = -3) and its
    -1.2 first armed frames drive nothing; the neutrally buoyant HippoCampus stays put."""
    link, served, proc, station = bring_up(vehicle, px4, serve, gcs, tmp_path / "px4")
    served.wait_sim_time(8.0, timeout=60)
    arm_manual(station, link)
    t_arm = link.plant.t
    served.wait_sim_time(t_arm + 5.0, timeout=30)
    x = link.plant.sim.state_vector
    moved = float(np.abs(x[:3] - START).max())
    st = link.status
    print(f"\nPX4 armed neutral 5 s: moved {moved:.4f} m; unanswered {st.unanswered}, "
          f"out_of_range {st.out_of_range}, fill {st.fill_values}, refused {st.refused_frames}, "
          f"bad {st.bad_packets}, stale {st.stale_answers}, mismatch {st.mismatch!r}")
    station.disarm()
    assert not st.mismatch and st.bad_packets == 0
    assert moved < 0.02
    assert np.abs(x[X_NU]).max() < 0.02


def test_forward_stick_moves_it_forward(vehicle, px4, serve, gcs, tmp_path):
    """MANUAL thrust z = 500 (0.2 on all four uuv_x outputs): the HippoCampus surges forward
    (north, heading 0) at the closed-form speed u = 4 k (0.2 n_max)^2 / X_u (4 s = 8 time
    constants) and PX4's outputs are driven, not refused."""
    link, served, proc, station = bring_up(vehicle, px4, serve, gcs, tmp_path / "px4")
    served.wait_sim_time(8.0, timeout=60)
    arm_manual(station, link)
    served.wait_sim_time(link.plant.t + 1.0, timeout=30)
    n0 = link.plant.sim.state_vector[0]
    station.sticks(0, 0, 500, 0)
    served.wait_sim_time(link.plant.t + 4.0, timeout=30)
    x = link.plant.sim.state_vector
    u, dn = float(x[X_NU][0]), float(x[0] - n0)
    station.sticks(0, 0, 0, 0)
    station.disarm()
    print(f"\nPX4 thrust 0.5 for 4 s: u {u:.3f} m/s, north {dn:+.3f} m, depth {x[2]:.3f} m")
    assert not link.status.mismatch
    k, n_max, x_u = 4.41e-5, 175.0, 5.39                 # config/hippocampus.yaml
    assert u == pytest.approx(4 * k * (0.2 * n_max) ** 2 / x_u, rel=0.05) and dn > 0.1


def _param_set_int(station, name, value):
    as_float = struct.unpack("<f", struct.pack("<i", int(value)))[0]
    station.send(station.m.mav.param_set_send, 1, 1, name.encode(), as_float,
                 MAV_PARAM_TYPE_INT32)


def _param_set_float(station, name, value):
    station.send(station.m.mav.param_set_send, 1, 1, name.encode(), float(value), 9)


def test_ekf2_local_position_from_the_odometry_stream(vehicle, px4, serve, gcs, tmp_path):
    """v1.11 fuses the ODOMETRY stream once told to (EKF2_AID_MASK 24, EKF2_HGT_MODE 3,
    EKF2_EV_DELAY 0; set over MAVLink, then PX4 restarted in the same working directory):
    LOCAL_POSITION_NED then tracks the true position within 0.1 m while the vehicle surges
    forward (full MANUAL thrust) from 3 m depth (baro or dead reckoning would not know the 3 m
    or the distance run)."""
    workdir = tmp_path / "px4"
    link, served, proc, station = bring_up(vehicle, px4, serve, gcs, workdir,
                                           odometry_rate=50.0)
    served.wait_sim_time(3.0, timeout=60)
    _param_set_int(station, "EKF2_AID_MASK", 24)
    _param_set_int(station, "EKF2_HGT_MODE", 3)
    _param_set_float(station, "EKF2_EV_DELAY", 0.0)
    time.sleep(1.0)                                   # PX4 saves parameters on change
    station.close()
    proc.stop()
    proc = px4(workdir, name="px4b")
    station = gcs(Gcs.px4)
    station.wait_heartbeat(90)
    station.wait(lambda: link.status.restarts == 1, 60, "PX4 to reconnect")
    served.wait_sim_time(10.0, timeout=90)
    arm_manual(station, link)
    station.sticks(0, 0, 1000, 0)
    served.wait_sim_time(link.plant.t + 8.0, timeout=60)
    errors = local_position_errors(station, link)
    assert errors, f"no LOCAL_POSITION_NED from PX4; texts {station.texts[-8:]}"
    err = np.array(errors)
    print(f"\nPX4 EKF2 with ODOMETRY: {len(err)} LOCAL_POSITION_NED, |error| median "
          f"{np.median(err, axis=0).round(4).tolist()} m, max {err.max():.4f} m")
    x = link.plant.sim.state_vector
    station.sticks(0, 0, 0, 0)
    station.disarm()
    print(f"  vehicle at N {x[0]:.3f} m, D {x[2]:.3f} m")
    assert err.max() < 0.1 and x[0] > 0.5


def test_restarted_px4_reconnects_and_resets(vehicle, px4, serve, gcs, tmp_path):
    """PX4 killed and started again: a new TCP connection, the vehicle reset (sim time back
    to 0), 50 unanswered boot frames again, lockstep again."""
    link, served, proc, station = bring_up(vehicle, px4, serve, gcs, tmp_path / "px4", rtf=0)
    served.wait_sim_time(3.0, timeout=60)
    answered = restart_px4(link, served, proc, station, px4, tmp_path / "px4b", timeout=60)
    st = link.status
    print(f"\nPX4 restart: restarts {st.restarts}, answered {answered} -> {st.answered}, "
          f"unanswered {st.unanswered}, t {link.plant.t:.3f} s")
    assert link.plant.t < 3.0 and st.answered > answered and st.stale_answers == 0


def test_a_map_for_another_airframe_is_refused_and_never_dives(px4, serve, gcs, tmp_path):
    """The issue's accident on the real binary: the BlueROV2 map (>= 1.14, t5..t8 on indices
    4..7) against this v1.11 HippoCampus PX4, armed with neutral sticks. Its fills (index 4 =
    -1, 5..7 = -3) drive nothing; after 1 s armed the link refuses the map; the buoyant Heavy
    rises slowly as it would undriven, it does not dive (it went to 104 m before)."""
    link, served, _proc, station = px4_bring_up(load_vehicle("bluerov2_heavy"),
                                                "bluerov2_heavy", px4, serve, gcs,
                                                tmp_path / "px4", START, (0, 0, 0, 0), 90)
    served.wait_sim_time(8.0, timeout=60)
    arm_manual(station, link)
    t_arm = link.plant.t
    served.wait_sim_time(t_arm + 5.0, timeout=30)
    depth = [s[3] for s in served.since(t_arm)]
    st = link.status
    station.disarm()
    print(f"\nPX4 v1.11 with the BlueROV2 map: refused {st.refused_frames} frames, fills "
          f"{st.fill_values}, out of range {st.out_of_range}, depth {START[2]:.2f} -> "
          f"{depth[-1]:.3f} m (max {max(depth):.3f}); {st.mismatch[:90]}...")
    assert "does not drive" in st.mismatch and st.refused_frames > 0
    assert max(depth) <= START[2] + 0.01


def test_offboard_attitude_yaw_step_settles_within_5_deg(vehicle, px4, serve, gcs, tmp_path):
    """OFFBOARD SET_ATTITUDE_TARGET (attitude only, thrust 0) at PX4's own heading, then a
    +30 deg yaw step: after 10 s of sim time the true heading has turned 30 deg within 5 deg
    (PX4's heading is magnetic: the step is measured relative to where it held before)."""
    import math
    from pymavlink.dialects.v20 import common as mav
    link, served, proc, station = bring_up(vehicle, px4, serve, gcs, tmp_path / "px4")
    served.wait_sim_time(8.0, timeout=60)
    station.wait(lambda: "ATTITUDE" in station.last, 20, "ATTITUDE from PX4")
    yaw_px4 = station.last["ATTITUDE"].yaw
    target = {"yaw": yaw_px4}

    def setpoint(m):
        y = target["yaw"]
        q = [math.cos(y / 2), 0.0, 0.0, math.sin(y / 2)]
        m.set_attitude_target_send(0, 1, 1, mav.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                                   | mav.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                                   | mav.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
                                   q, 0, 0, 0, 0.0)
    station.stream = setpoint
    arm_manual(station, link)
    served.wait_sim_time(link.plant.t + 1.0, timeout=30)
    ack = station.command(176, 1, 6)                 # main mode OFFBOARD
    assert ack is not None and ack.result == 0, (ack, station.texts[-5:])
    served.wait_sim_time(link.plant.t + 3.0, timeout=30)
    n0 = len(served.trace)
    target["yaw"] = yaw_px4 + math.radians(30.0)
    served.wait_sim_time(link.plant.t + 10.0, timeout=60)
    yaw = np.degrees(np.unwrap(np.array([s[6] for s in served.trace[n0 - 1:]])))
    turned, overshoot = yaw[-1] - yaw[0], yaw.max() - yaw[0] - 30.0
    station.stream = None
    station.disarm()
    print(f"\nPX4 OFFBOARD yaw step +30 deg: turned {turned:.1f} deg after 10 s, overshoot "
          f"{max(overshoot, 0):.1f} deg, roll/pitch at end {np.degrees(served.trace[-1][4]):.1f}"
          f"/{np.degrees(served.trace[-1][5]):.1f} deg")
    assert abs(turned - 30.0) < 5.0
