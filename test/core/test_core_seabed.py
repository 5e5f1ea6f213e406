"""The seabed plane and its pure contact projection, alone and after Simulator steps."""
import math

import numpy as np
import pytest

from marine_sim.core.kinematics import euler_to_quaternion, quaternion_to_euler, rotation_matrix
from marine_sim.core.seabed import Seabed, seabed_contact
from marine_sim.core.simulator import Simulator
from marine_sim.vehicle.file import load_vehicle

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def test_plane_geometry():
    sb = Seabed(20.0, slope_north=0.1, slope_east=-0.05)
    assert sb.depth_at(10.0, 20.0) == pytest.approx(20.0 + 1.0 - 1.0)
    n = sb.normal
    assert np.linalg.norm(n) == pytest.approx(1.0) and n[2] < 0     # points up into the water
    assert sb.height_above([0, 0, 15.0]) == pytest.approx(5.0 / math.sqrt(1 + 0.01 + 0.0025))
    assert sb.height_above([0, 0, 21.0]) < 0
    flat = Seabed(20.0)
    assert flat.ray_range([0, 0, 5.0], [0, 0, 1.0]) == pytest.approx(15.0)
    assert flat.ray_range([0, 0, 5.0], [math.sin(0.5), 0, math.cos(0.5)]) == \
        pytest.approx(15.0 / math.cos(0.5))
    assert flat.ray_range([0, 0, 5.0], [0, 0, -1.0]) == math.inf      # looking up
    assert flat.ray_range([0, 0, 5.0], [1.0, 0, 0]) == math.inf       # parallel
    none = Seabed()
    assert not none.present and none.depth_at(0, 0) == math.inf
    assert none.ray_range([0, 0, 5], [0, 0, 1]) == math.inf


@pytest.mark.parametrize("kwargs", [dict(depth=float("nan")), dict(depth=-math.inf),
                                    dict(depth=5.0, friction=-1.0),
                                    dict(depth=5.0, slope_north=math.inf)])
def test_invalid_seabed_is_a_clear_error(kwargs):
    with pytest.raises(ValueError, match="seabed"):
        Seabed(**kwargs)


def test_no_contact_above_the_seabed_or_without_one():
    nu = np.array([0.3, 0.1, 0.2, 0.0, 0.0, 0.1])
    for sb, z in ((Seabed(10.0), 9.0), (Seabed(), 1e6)):
        p, v, hit = seabed_contact([1, 2, z], LEVEL, nu, sb, clearance=0.5, dt=0.1)
        assert not hit and np.array_equal(p, [1, 2, z]) and np.array_equal(v, nu)


def test_contact_projects_removes_the_normal_velocity_and_applies_friction():
    sb = Seabed(10.0, friction=2.0)
    nu = np.array([0.4, -0.2, 0.5, 0.01, 0.02, 0.03])
    p, v, hit = seabed_contact([1, 2, 9.9], LEVEL, nu, sb, clearance=0.25, dt=0.1)
    assert hit and p[2] == pytest.approx(9.75) and p[:2] == pytest.approx([1, 2])
    decay = math.exp(-2.0 * 0.1)
    assert v[:3] == pytest.approx([0.4 * decay, -0.2 * decay, 0.0])
    assert np.array_equal(v[3:], nu[3:])                # rotation left to the dynamics
    # moving away from the seabed keeps its normal component
    _, v, hit = seabed_contact([0, 0, 9.8], LEVEL, [0, 0, -0.3, 0, 0, 0], sb, 0.25, 0.1)
    assert hit and v[2] == pytest.approx(-0.3)


def test_contact_on_a_slope_with_a_rotated_body():
    sb = Seabed(10.0, slope_north=0.2, friction=0.0)
    q = euler_to_quaternion(0.3, -0.2, 1.1)
    rot = rotation_matrix(q)
    v_ned = np.array([0.5, 0.2, 0.8])
    nu = np.concatenate([rot.T @ v_ned, np.zeros(3)])
    p, v, hit = seabed_contact([5, 0, 11.5], q, nu, sb, clearance=0.3, dt=0.05)
    assert hit and sb.height_above(p) == pytest.approx(0.3)
    n = sb.normal
    out = rot @ v[:3]
    assert out @ n == pytest.approx(0.0, abs=1e-12)          # no velocity into the plane
    assert out == pytest.approx(v_ned - (v_ned @ n) * n)      # tangential kept (friction 0)


def test_bluerov2_driven_into_the_seabed_stops_there_with_a_finite_state():
    sim = Simulator(load_vehicle("bluerov2_heavy"), integration_step=2e-3)
    seabed, clearance, dt = Seabed(depth=4.0, friction=1.0), 0.127, 0.05
    wrench = [5.0, 0.0, 60.0, 0.0, 0.0, 0.0]      # forward and hard down [N]
    st = sim.reset(position=(0, 0, 3.0))
    contacts = 0
    for _ in range(200):                           # 10 s
        sim.set_body_wrench(wrench)
        st = sim.step(dt)
        p, nu, hit = seabed_contact(st.position, st.quaternion, st.nu, seabed, clearance, dt)
        if hit:
            contacts += 1
            st = sim.reset(position=p, euler=quaternion_to_euler(st.quaternion), nu=nu)
        assert np.all(np.isfinite(st.position)) and np.all(np.isfinite(st.nu))
        assert st.position[2] <= seabed.depth - clearance + 1e-9
    assert contacts > 100
    assert st.position[2] == pytest.approx(seabed.depth - clearance, abs=1e-9)
    assert (rotation_matrix(st.quaternion) @ st.nu[:3])[2] == pytest.approx(0.0, abs=1e-9)
