"""PX4 simulator_mavlink HIL link against a pymavlink peer that behaves like PX4 (test/peers/px4_peer.py).

Closed forms: HIL_SENSOR pressure grows by rho g / 100 hPa per metre of depth; specific force
-g on body z at rest; one sensor period per answered frame; no GPS below the surface.
"""
import math
import time

import numpy as np
import pytest

from peers.px4_peer import Px4Peer  # noqa: E402
from support.timing import slack  # noqa: E402

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map  # noqa: E402
from marine_sim.core.kinematics import rotation_matrix  # noqa: E402
from marine_sim.sensors import GnssModel, earth_field_ned, ned_to_geodetic  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402

RHO, G = 1025.0, 9.81


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("bluerov2_heavy")


@pytest.fixture
def serving(vehicle, px4_serving):
    def make(start=(0.0, 0.0, 0.5), sensors=None, **kw):
        plant = SimPlant(vehicle, seed=5, config=PlantConfig(start_position=start,
                                                             sensors=sensors))
        return px4_serving(plant, load_channel_map("bluerov2_heavy", "px4", vehicle), **kw)
    return make


def test_boot_frames_unanswered_then_strict_lockstep(serving):
    link = serving(boot_wait=0.002)
    peer = Px4Peer(link.address, boot_frames=50)
    times = [peer.frame().time_usec for _ in range(300)]
    assert times[0] == 4000
    assert np.all(np.diff(times) == 4000)            # one sensor period per frame, boot too
    assert link.status.unanswered == 50
    assert link.status.answered >= 249 and link.status.stale_answers == 0
    peer.close()


def test_hil_sensor_units_and_pressure_per_metre(serving, vehicle):
    link = serving(start=(0.0, 0.0, 5.0), pressure="water")
    peer = Px4Peer(link.address, boot_frames=0, driven=8)
    sensors = []
    for _ in range(250):       # dive: vertical thrusters, signs of the >= 1.14 CA airframe
        sensors.append(peer.frame(outputs=[0, 0, 0, 0, -0.5, 0.5, 0.5, -0.5]))
    first = sensors[0]                  # before any step: at rest, level
    assert [first.xacc, first.yacc, first.zacc] == pytest.approx([0, 0, -G], abs=0.3)
    assert all(s.fields_updated == 0x1BFF and s.id == 0 for s in sensors)
    # level, heading north: the body reads the vehicle file's Earth field (NED), in gauss
    mag = vehicle.sensor_config.values["magnetometer"]
    field = earth_field_ned(mag["intensity"], mag["inclination"], mag["declination"])
    assert [first.xmag, first.ymag, first.zmag] == pytest.approx(1e4 * field,
                                                                 abs=1e4 * 5 * mag["noise"])
    dp = (sensors[-1].abs_pressure - sensors[0].abs_pressure)
    dz = link.plant.state.position[2] - 5.0
    assert dz > 0.3                                 # it dived
    assert dp / dz == pytest.approx(RHO * G / 100.0, rel=0.05)   # ~100.5 hPa per metre
    assert sensors[0].abs_pressure == pytest.approx((101325 + RHO * G * 5.0) / 100, abs=1.0)
    peer.close()


def test_sensor_settings_over_the_file_reach_the_autopilot(serving, vehicle):
    """What the ROS node passes as sensor parameters (here: another origin and a field with a
    90 deg declination and no inclination) is what PX4 reads, not the vehicle file's."""
    link = serving(sensors={"gnss": {"origin_latitude": -33.5, "origin_longitude": 151.25},
                            "magnetometer": {"intensity": 50e-6, "inclination": 0.0,
                                             "declination": math.pi / 2, "noise": 0.0}})
    assert (link.origin.lat_deg, link.origin.lon_deg) == (-33.5, 151.25)
    peer = Px4Peer(link.address, boot_frames=0, driven=8)
    s = peer.frame()                       # level, heading north: the field points east
    assert [s.xmag, s.ymag, s.zmag] == pytest.approx([0.0, 0.5, 0.0], abs=1e-9)   # gauss
    peer.close()


def test_odometry_for_px4s_vision_input_when_configured(serving):
    """odometry_rate 50 Hz at 250 Hz frames: ODOMETRY every 5th frame, the true pose in
    LOCAL_NED and the body velocity in BODY_FRD, covariance unknown; none when not set."""
    from pymavlink.dialects.v20 import common as mav

    link = serving(start=(1.0, -2.0, 3.0), odometry_rate=50.0)
    peer = Px4Peer(link.address, boot_frames=0, driven=8)
    for _ in range(50):
        peer.frame(outputs=[0.3, 0.3, 0.3, 0.3, 0, 0, 0, 0])         # some surge
    odo = [m for m in peer.other if m.get_type() == "ODOMETRY"]
    # the link sends frame 51 (an odometry frame) as soon as it applied our 50th answer: under
    # load it may already have when we look
    assert len(odo) == 10 and link.status.odometry_sent in (10, 11)
    assert [m.time_usec for m in odo] == [4000 * (5 * k + 1) for k in range(10)]
    first = odo[0]
    assert (first.frame_id, first.child_frame_id) == (mav.MAV_FRAME_LOCAL_NED,
                                                      mav.MAV_FRAME_BODY_FRD)
    assert (first.x, first.y, first.z) == pytest.approx((1.0, -2.0, 3.0), abs=1e-6)
    assert list(first.q) == pytest.approx([1.0, 0.0, 0.0, 0.0], abs=1e-6)
    assert math.isnan(first.pose_covariance[0]) and math.isnan(first.velocity_covariance[0])
    assert first.estimator_type == mav.MAV_ESTIMATOR_TYPE_VISION
    assert abs(odo[-1].vx) > 1e-3 and odo[-1].x != first.x            # it moved, and says so
    peer.close()
    plain = serving()
    peer = Px4Peer(plain.address, boot_frames=0, driven=8)
    for _ in range(20):
        peer.frame()
    assert not [m for m in peer.other if m.get_type() == "ODOMETRY"]
    peer.close()


def test_gps_only_at_the_surface(serving, vehicle):
    """HIL_GPS comes from the vehicle file's GNSS receiver: nothing while its antenna (on a
    0.40 m mast) is under water, fixes at its rate once the buoyant BlueROV2 has surfaced, at
    the antenna's position about the file's origin, with eph/epv = its noise in cm."""
    link = serving(start=(0.0, 0.0, 0.8))                      # rises to the surface
    plant = link.plant
    gnss = vehicle.sensor_config.values["gnss"]
    assert link.origin.lat_deg == gnss["origin_latitude"]
    noiseless = GnssModel(plant.gnss.mount, plant.gnss.origin, horizontal_noise=0.0,
                          vertical_noise=0.0, velocity_noise=0.0, dt=plant.gnss_period,
                          rng=np.random.default_rng(0))
    peer = Px4Peer(link.address, boot_frames=0, driven=8)
    for _ in range(250):
        peer.frame()
    antenna = vehicle.sensor_config.mount("gnss").position

    def antenna_ned():
        pos, _vel, quat, _rates = plant.kinematics()
        return np.asarray(pos) + rotation_matrix(np.asarray(quat)) @ antenna
    assert antenna_ned()[2] > 0.0
    assert not [m for m in peer.other if m.get_type() == "HIL_GPS"]   # antenna under water
    for _ in range(250 * 12):
        peer.frame()
    assert antenna_ned()[2] < 0.0
    gps = [m for m in peer.other if m.get_type() == "HIL_GPS"]
    assert gps and gps[-1].fix_type == 3
    assert (gps[-1].eph, gps[-1].epv) == (round(100 * gnss["horizontal_noise"]),
                                          round(100 * gnss["vertical_noise"]))
    plant.gnss = noiseless                                     # now exact: the antenna itself
    truth = {}                       # time_usec -> the antenna's position when it was sampled
    for _ in range(link.gps_every + 1):
        sensor = peer.next_sensor()  # the link now waits for our answer: its plant is frozen
        truth[sensor.time_usec] = antenna_ned()
        peer.answer(sensor)
    peer.frame()                     # the last fix arrives behind its sensor frame
    gps = [m for m in peer.other if m.get_type() == "HIL_GPS"]
    stamps = [m.time_usec for m in gps]                        # one fix per 1 / rate
    assert set(np.diff(stamps)) == {round(1e6 / gnss["rate"])}
    assert gps[-1].time_usec in truth
    lat, lon, alt = ned_to_geodetic(link.origin, truth[gps[-1].time_usec])
    assert (gps[-1].lat, gps[-1].lon) == (round(lat * 1e7), round(lon * 1e7))
    assert gps[-1].alt == round(alt * 1000) and 0 < gps[-1].alt < 400   # mm above water
    assert [m for m in peer.other if m.get_type() == "HIL_STATE_QUATERNION"]
    peer.close()


def test_disarmed_outputs_do_not_drive_and_reconnect_resets(serving):
    link = serving(start=(0.0, 0.0, 2.0))
    peer = Px4Peer(link.address, boot_frames=0, driven=8)
    for _ in range(250):
        peer.frame(outputs=[0, 0, 0, 0, -0.9, -0.9, 0.9, 0.9], armed=False)
    assert link.plant.state.position[2] == pytest.approx(2.0, abs=0.1)   # slow buoyant rise
    for _ in range(250):        # dive (>= 1.14 CA signs: t5, t8 -1; t6, t7 +1)
        peer.frame(outputs=[0, 0, 0, 0, -0.9, 0.9, 0.9, -0.9])
    assert link.plant.state.position[2] > 2.3
    peer.close()
    peer = Px4Peer(link.address, boot_frames=0, driven=8)      # PX4 restarted
    s = peer.frame()
    assert s.time_usec == 4000 and link.status.restarts == 1
    peer.close()


def test_garbage_bytes_do_not_crash_or_step(serving):
    link = serving()
    peer = Px4Peer(link.address, boot_frames=0, driven=8)
    peer.frame()
    s = peer.next_sensor()                    # the link stepped and now waits for an answer
    frames = link.status.frames
    rng = np.random.default_rng(3)
    for _ in range(100):    # 10,000 garbage frames of 1..64 bytes, MAVLink magic included
        chunk = b"".join(b"\xfd" + bytes(rng.integers(0, 256, rng.integers(1, 64), dtype=np.uint8))
                         for _ in range(100))
        peer.sock.sendall(chunk)
    end = time.monotonic() + 10.0
    while link.status.bad_packets == 0 and time.monotonic() < end:
        time.sleep(0.01)
    assert link.status.bad_packets > 0
    time.sleep(0.5)                            # (the frame count is checked exactly below)
    assert link.status.frames == frames        # garbage never answers a frame
    # the link parses ~330 kB of garbage in Python first: a loaded machine takes longer
    peer.sock.settimeout(slack(5.0))
    # a corrupt stream resynchronises once a garbage frame's claimed length has passed
    # (MAVLink 2 frames are at most 280 bytes)
    peer.sock.sendall(bytes(2000))
    peer.answer(s)
    assert peer.next_sensor().time_usec == s.time_usec + 4000   # the link still runs
    peer.close()



def isa_altitude(p_hpa):
    """Standard-atmosphere altitude [m] of a pressure, as PX4's VehicleAirData computes it."""
    return 288.15 / 0.0065 * (1.0 - (p_hpa * 100.0 / 101325.0) ** (1.0 / 5.25588))


def test_air_equivalent_pressure_reads_as_minus_depth_in_px4s_atmosphere(serving):
    """Default px4 pressure: the ISA altitude of abs_pressure is -depth of the port (within
    its noise), about 0.12 hPa per metre (rho_air g) instead of water's 100 hPa; pressure_alt
    agrees; the water choice reads hundreds of metres high, as PX4 saw it."""
    link = serving(start=(0.0, 0.0, 5.0))
    peer = Px4Peer(link.address, boot_frames=0, driven=8)
    sensors = [peer.frame(outputs=[0, 0, 0, 0, -0.5, 0.5, 0.5, -0.5]) for _ in range(250)]
    port_z = link.plant.depth_meter.mount.position[2]
    s0, s1 = sensors[0], sensors[-1]
    assert isa_altitude(s0.abs_pressure) == pytest.approx(-(5.0 + port_z), abs=0.05)
    assert s0.pressure_alt == pytest.approx(isa_altitude(s0.abs_pressure), abs=0.01)
    dz = isa_altitude(s0.abs_pressure) - isa_altitude(s1.abs_pressure)
    assert dz > 0.3                                              # dived, and PX4 sees it
    assert (s0.abs_pressure - s1.abs_pressure) / dz == pytest.approx(-1.2 * 9.81 / 100, rel=0.05)
    peer.close()
    water = serving(start=(0.0, 0.0, 1.0), pressure="water")
    peer = Px4Peer(water.address, boot_frames=0, driven=8)
    assert isa_altitude(peer.frame().abs_pressure) < -700.0    # 1 m of water: ~ -800 m in air
    peer.close()
