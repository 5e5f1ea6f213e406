"""Known-answer tests of the one NED/FRD <-> ENU/FLU conversion module (marine_sim.frames).

A vehicle that dives, rolls, pitches and yaws by known amounts: the expected ENU/FLU numbers are
derived by hand from the axis definitions (REP-103: ENU x east, y north, z up; FLU x forward,
y left, z up), not from the module's matrices.
"""
import math

import numpy as np
import pytest

from marine_sim import frames
from marine_sim.core.kinematics import quaternion_to_euler, euler_to_quaternion, rotation_matrix
from marine_sim.sensors.imu import specific_force_body

G = 9.81


def test_constant_rotations_are_proper_involutions():
    for m in (frames.T_ENU_NED, frames.T_FRD_FLU):
        assert np.isclose(np.linalg.det(m), 1.0)
        assert np.allclose(m @ m, np.eye(3))
    assert np.allclose(rotation_matrix(frames.Q_ENU_NED), frames.T_ENU_NED)
    assert np.allclose(rotation_matrix(frames.Q_FRD_FLU), frames.T_FRD_FLU)
    # the ENU->NED pitfall: a pure roll by pi is NOT the ENU/NED swap
    assert not np.allclose(frames.T_ENU_NED, np.diag([1.0, -1.0, -1.0]))


def test_position_of_a_vehicle_2m_deep_north_east():
    # 3 m north, 4 m east, 2 m down -> ENU (east 4, north 3, up -2)
    assert np.allclose(frames.ned_to_enu([3.0, 4.0, 2.0]), [4.0, 3.0, -2.0])
    assert np.allclose(frames.enu_to_ned(frames.ned_to_enu([3.0, 4.0, 2.0])), [3.0, 4.0, 2.0])


@pytest.mark.parametrize("psi, enu_heading_axis", [
    (0.0, (0.0, 1.0, 0.0)),                # facing north
    (math.pi / 2, (1.0, 0.0, 0.0)),        # facing east
    (math.pi, (0.0, -1.0, 0.0)),           # facing south
    (-math.pi / 2, (-1.0, 0.0, 0.0)),      # facing west
])
def test_yaw_known_headings(psi, enu_heading_axis):
    q_enu = frames.quat_ned_frd_to_enu_flu(euler_to_quaternion(0.0, 0.0, psi))
    R = rotation_matrix(q_enu)
    assert np.allclose(R[:, 0], enu_heading_axis, atol=1e-12)      # forward axis
    assert np.allclose(R[:, 2], (0.0, 0.0, 1.0), atol=1e-12)       # body up stays up
    # ENU yaw is measured from east, counter-clockwise: pi/2 - psi
    yaw_enu = quaternion_to_euler(q_enu)[2]
    assert math.isclose(math.remainder(yaw_enu - (math.pi / 2 - psi), 2 * math.pi), 0.0,
                        abs_tol=1e-12)


def test_roll_starboard_down_is_positive_ros_roll():
    phi = math.radians(30)
    q_enu = frames.quat_ned_frd_to_enu_flu(euler_to_quaternion(phi, 0.0, 0.0))
    R = rotation_matrix(q_enu)
    left_axis = R[:, 1]                     # FLU y in ENU
    assert math.isclose(left_axis[2], math.sin(phi), abs_tol=1e-12)  # left side goes up
    assert math.isclose(quaternion_to_euler(q_enu)[0], phi, abs_tol=1e-12)


def test_pitch_bow_up_is_negative_ros_pitch():
    theta = math.radians(20)                # Fossen: positive pitch = bow up
    q_enu = frames.quat_ned_frd_to_enu_flu(euler_to_quaternion(0.0, theta, 0.0))
    R = rotation_matrix(q_enu)
    assert math.isclose(R[2, 0], math.sin(theta), abs_tol=1e-12)     # nose up in ENU
    assert math.isclose(quaternion_to_euler(q_enu)[1], -theta, abs_tol=1e-12)


@pytest.mark.parametrize("rpy", [(0.3, -0.2, 1.1), (-1.0, 0.7, -2.5), (0.05, 1.2, 3.0)])
def test_combined_attitude_matches_hand_rule_and_round_trips(rpy):
    phi, theta, psi = rpy
    q_ned = euler_to_quaternion(phi, theta, psi)
    q_enu = frames.quat_ned_frd_to_enu_flu(q_ned)
    expected = euler_to_quaternion(phi, -theta, math.pi / 2 - psi)
    assert np.allclose(rotation_matrix(q_enu), rotation_matrix(expected), atol=1e-12)
    back = frames.quat_enu_flu_to_ned_frd(q_enu)
    assert np.allclose(rotation_matrix(back), rotation_matrix(q_ned), atol=1e-12)
    assert back[0] >= 0 and q_enu[0] >= 0
    assert math.isclose(np.linalg.norm(q_enu), 1.0)


def test_twist_of_a_diving_turning_vehicle():
    # surging 1 m/s, drifting 0.5 m/s to starboard, sinking 0.2 m/s; p, q, r known
    nu = np.array([1.0, 0.5, 0.2, 0.1, -0.05, 0.3])
    v_flu = frames.frd_to_flu(nu[:3])
    w_flu = frames.frd_to_flu(nu[3:])
    assert np.allclose(v_flu, [1.0, -0.5, -0.2])   # starboard = -left, sinking = -up
    assert np.allclose(w_flu, [0.1, 0.05, -0.3])   # yaw to starboard = negative ROS yaw rate
    # the world-frame velocity is the same physical vector either way
    q_ned = euler_to_quaternion(0.2, -0.1, 0.8)
    v_ned_world = rotation_matrix(q_ned) @ nu[:3]
    v_enu_world = rotation_matrix(frames.quat_ned_frd_to_enu_flu(q_ned)) @ v_flu
    assert np.allclose(v_enu_world, frames.ned_to_enu(v_ned_world))
    w_ned_world = rotation_matrix(q_ned) @ nu[3:]
    w_enu_world = rotation_matrix(frames.quat_ned_frd_to_enu_flu(q_ned)) @ w_flu
    assert np.allclose(w_enu_world, frames.ned_to_enu(w_ned_world))


def test_imu_vectors_at_rest_level_and_rolled():
    z = np.zeros(6)
    f_level = specific_force_body([1, 0, 0, 0], z, z, np.zeros(3), G)
    assert np.allclose(f_level, [0, 0, -G])                           # FRD: -g on down axis
    assert np.allclose(frames.frd_to_flu(f_level), [0, 0, +G])        # REP-145: +g on z up
    q = euler_to_quaternion(math.pi / 2, 0.0, 0.0)                    # rolled starboard down 90 deg
    f_rolled = frames.frd_to_flu(specific_force_body(q, z, z, np.zeros(3), G))
    assert np.allclose(f_rolled, [0, +G, 0], atol=1e-12)              # left axis points up


def test_frame_sets_and_wrench_frames():
    enu, ned = frames.frame_set("enu"), frames.frame_set("ned", prefix="uris/")
    assert (enu.world, enu.body) == ("odom", "base_link")
    assert (ned.world, ned.body) == ("uris/odom_ned", "uris/base_link_frd")
    assert np.allclose(enu.world_vec_out([1, 2, 3]), [2, 1, -3])
    assert np.allclose(ned.world_vec_out([1, 2, 3]), [1, 2, 3])
    up = enu.wrench_in([0, 0, 10], [1, 2, 3], "")
    assert np.allclose(up, [0, 0, -10, 1, -2, -3])                    # 10 N up = Z -10 N
    assert np.allclose(enu.wrench_in([0, 0, 10], [0, 0, 0], "base_link_frd"), [0, 0, 10, 0, 0, 0])
    assert np.allclose(ned.wrench_in([1, 2, 3], [4, 5, 6], ""), [1, 2, 3, 4, 5, 6])
    assert np.allclose(ned.wrench_in([1, 2, 3], [4, 5, 6], "uris/base_link"), [1, -2, -3, 4, -5, -6])
    with pytest.raises(ValueError, match="unsupported wrench frame_id"):
        enu.wrench_in([0, 0, 0], [0, 0, 0], "odom")
    with pytest.raises(ValueError, match="frame_convention"):
        frames.frame_set("nwu")
    w = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    assert np.allclose(frames.wrench_flu_to_frd(frames.wrench_frd_to_flu(w)), w)


def test_frame_prefix_auto_is_the_namespace():
    from marine_sim.frames import frame_prefix_for

    assert frame_prefix_for("auto", "/") == ""
    assert frame_prefix_for("auto", "/uris") == "uris/"
    assert frame_prefix_for("auto", "/fleet/uris/") == "fleet/uris/"
    assert frame_prefix_for("", "/uris") == ""                 # explicitly none
    assert frame_prefix_for("rov1/", "/uris") == "rov1/"


def test_quat_ned_frd_to_enu_flu_is_bit_for_bit_the_two_hamilton_products():
    """The written-out conversion gives the very bits of Q_ENU_NED (x) q (x) Q_FRD_FLU by
    quaternion_multiply, canonical (what the node published before it was written out)."""
    from marine_sim.core.kinematics import canonical_quaternion, quaternion_multiply
    from marine_sim.frames import Q_ENU_NED, Q_FRD_FLU, quat_ned_frd_to_enu_flu

    rng = np.random.default_rng(3)
    qs = list(rng.normal(size=(2000, 4))) + [np.array([1.0, 0, 0, 0]), np.array([0, 0, 0, 1.0]),
                                             np.array([-1.0, 0, 0, 0]), [0.5, -0.5, 0.5, -0.5]]
    for q in qs:
        ref = canonical_quaternion(quaternion_multiply(
            quaternion_multiply(Q_ENU_NED, np.asarray(q, dtype=float)), Q_FRD_FLU))
        assert quat_ned_frd_to_enu_flu(q).tobytes() == ref.tobytes(), q


def test_canonical_quaternion_divides_by_exactly_np_linalg_norm():
    from marine_sim.core.kinematics import canonical_quaternion

    rng = np.random.default_rng(4)
    block = rng.normal(size=(500, 8)) * rng.uniform(0.1, 10, size=(500, 1))
    for row in block:
        for q in (row[:4], row[::2], list(row[4:])):       # contiguous, strided, a list
            a = np.asarray(q, dtype=float)
            ref = a / np.linalg.norm(a)
            ref = -ref if ref[0] < 0 else ref
            assert canonical_quaternion(q).tobytes() == ref.tobytes()
