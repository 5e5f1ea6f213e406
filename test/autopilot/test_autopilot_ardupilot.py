"""ArduSub SITL JSON link against a peer that speaks and parses like ArduPilot (test/peers/ardupilot_peer.py).

Closed forms used: the floating depth of a vehicle with the free-surface buoyancy fade,
W = B (1/2 + z_cb / height) -> z = height (W/B - 1/2) - r_b,z (level); specific force at rest
f = -g on body z; ArduSub's Vectored_6DOF factors (M5..M8 throttle factor -1, so a pulse
above neutral on them pushes the vehicle down; M1..M4 forward factors -1, -1, +1, +1).
"""
import socket
import struct
import sys

import numpy as np
import pytest

from peers.ardupilot_peer import (ArduPilotPeer, ParseError, RunningLink,  # noqa: E402
                            parse_like_ardupilot)

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map  # noqa: E402
from marine_sim.errors import ChannelMapError  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402

# the plant's water (its config's defaults), not numbers restated here
G, RHO = PlantConfig().gravity, PlantConfig().water_density
NEUTRAL = [1500] * 8


def floating_depth(vehicle) -> float:
    raw = vehicle.raw
    w = raw["rigid_body"]["mass"] * G
    b = RHO * G * raw["hydrostatics"]["displaced_volume"]
    height = raw["hydrostatics"]["height"]
    return height * (w / b - 0.5) - raw["hydrostatics"]["center_of_buoyancy"][2]


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("bluerov2_heavy")


class Running(RunningLink):
    """BlueROV2 Heavy's plant and ArduSub map behind a served link, and a peer."""

    def __init__(self, vehicle, start=(0.0, 0.0, 0.5), channels=16, frame_rate=1200, **kw):
        plant = SimPlant(vehicle, seed=3, config=PlantConfig(start_position=start))
        super().__init__(plant, load_channel_map("bluerov2_heavy", "ardupilot", vehicle),
                         frame_rate=frame_rate, channels=channels, **kw)


@pytest.fixture
def running(vehicle):
    made = []

    def make(**kw):
        made.append(Running(vehicle, **kw))
        return made[-1]
    yield make
    for r in made:
        r.close()


def test_timestamp_steps_one_frame_and_accel_reads_minus_g_at_rest(running, vehicle):
    r = running(start=(0.0, 0.0, floating_depth(vehicle)))
    states = [r.peer.step(NEUTRAL) for _ in range(1200)]
    ts = np.array([s["timestamp"] for s in states])
    assert ts[0] == pytest.approx(1 / 1200, abs=1e-9)
    np.testing.assert_allclose(np.diff(ts), 1 / 1200, atol=2e-9)
    acc = np.array([s["accel_body"] for s in states])
    gyro = np.array([s["gyro"] for s in states])
    np.testing.assert_allclose(acc.mean(axis=0), [0.0, 0.0, -G], atol=0.03)
    assert acc[:, 2].std() > 1e-3          # noise is on
    np.testing.assert_allclose(gyro.mean(axis=0), 0.0, atol=0.01)
    np.testing.assert_allclose(states[-1]["quaternion"], [1, 0, 0, 0], atol=1e-6)
    assert r.link.status.frames == 1200 and r.link.status.frame_rate == 1200


def test_ardusub_boot_outputs_leave_the_vehicle_undriven(running, vehicle):
    z0 = floating_depth(vehicle)
    r = running(start=(0.0, 0.0, z0))
    state = r.peer.boot(900)              # 1000 us on all 16 for 0.75 s, then 1500 / 0
    assert state["position"][2] == pytest.approx(z0, abs=2e-3)
    assert max(abs(state["position"][0]), abs(state["position"][1])) < 1e-3
    assert r.link.status.no_pulse == 8 * 900     # every thruster, every 1000 us frame
    assert r.link.status.bad_packets == 0


def test_neutral_floats_where_buoyancy_puts_it(running, vehicle):
    r = running(frame_rate=400)           # from 0.5 m deep: rises and settles at the surface
    for _ in range(400 * 25):
        state = r.peer.step(NEUTRAL)
    assert state["position"][2] == pytest.approx(floating_depth(vehicle), abs=5e-3)
    assert abs(state["velocity"][2]) < 5e-3


def test_vertical_thrusters_above_neutral_dive_below_neutral_rise(running):
    r = running(start=(0.0, 0.0, 2.0), frame_rate=400)
    for _ in range(400):
        down = r.peer.step([1500] * 4 + [1700] * 4)
    assert down["position"][2] > 2.3 and down["velocity"][2] > 0.1
    r.peer.restart()
    for _ in range(400):
        up = r.peer.step([1500] * 4 + [1300] * 4)
    assert up["position"][2] < 1.7 and up["velocity"][2] < -0.1
    for s in (down, up):
        assert max(abs(s["position"][0]), abs(s["position"][1])) < 0.01


def test_forward_through_the_vectored_frame_goes_north(running):
    # ArduSub forward factors M1..M4 = -1, -1, +1, +1: forward 0.25 -> 1400, 1400, 1600, 1600
    r = running(start=(0.0, 0.0, 2.0), frame_rate=400)
    for _ in range(800):
        s = r.peer.step([1400, 1400, 1600, 1600] + [1500] * 4)
    assert s["position"][0] > 0.2 and abs(s["position"][1]) < 0.02
    assert abs(s["attitude"][2]) < 0.01


def test_restart_resets_the_vehicle(running):
    r = running(start=(0.0, 0.0, 2.0), channels=32, frame_rate=400)   # 32-channel form
    for _ in range(300):
        s = r.peer.step([1500] * 4 + [1800] * 4)
    assert s["position"][2] > 2.1
    r.peer.restart()
    s = r.peer.step(NEUTRAL)
    assert s["timestamp"] == pytest.approx(1 / 400, abs=1e-9)
    assert s["position"][2] == pytest.approx(2.0, abs=1e-3)
    assert r.link.status.restarts == 1


def test_resent_frame_is_answered_without_stepping(running):
    r = running()
    a = r.peer.step(NEUTRAL)
    r.peer.send(NEUTRAL, frame_count=0)   # SITL resending frame 0
    b = r.peer.sock.recvfrom(65536)[0].decode()
    assert parse_like_ardupilot(b.strip())["timestamp"] == a["timestamp"]
    assert r.link.status.duplicates == 1 and r.link.status.frames == 1


def test_a_resend_that_crossed_a_late_reply_gets_no_second_copy(vehicle):
    """SITL resends a frame after 1 s without a reply (SIM_JSON.cpp recv_fdm). When the reply
    was only late (the resend already waited in the link's socket as the reply went out), a
    second copy would be read as the next frame's state with the timestamp standing still
    (the peer's "timestamp step 0.0") and keep SITL one reply behind: not sent. A resend that
    came after the reply (the reply lost) is answered."""
    from marine_sim.autopilot.ardupilot_json import SIOCGSTAMPNS, ArduPilotJsonLink

    if SIOCGSTAMPNS is None:
        pytest.skip("no receive stamps on this platform: every resend is answered")
    plant = SimPlant(vehicle, seed=3, config=PlantConfig(start_position=(0.0, 0.0, 0.5)))
    link = ArduPilotJsonLink(plant, load_channel_map("bluerov2_heavy", "ardupilot", vehicle),
                             port=0)
    peer = ArduPilotPeer(link.address, timeout=2.0)
    _wait_for_receive_stamps()

    def step():          # one lockstep frame, the link polled in this thread
        peer.send(NEUTRAL)
        assert link.poll(2.0)
        state = peer.receive()
        peer.frame_count += 1
        return state
    try:
        peer.send(NEUTRAL)            # frame 0, then SITL's resend of it, both waiting
        peer.send(NEUTRAL)
        assert link.poll(2.0) and not link.poll(2.0)
        assert peer.receive()["timestamp"] == pytest.approx(1 / 1200, abs=1e-9)
        peer.frame_count = 1
        states = [step() for _ in range(3)]      # each its own frame's reply, in order
        assert [s["timestamp"] for s in states] == pytest.approx([2 / 1200, 3 / 1200, 4 / 1200],
                                                                  abs=1e-9)
        st = link.status
        assert (st.frames, st.duplicates, st.crossed_resends) == (4, 1, 1)
        peer.send(NEUTRAL, frame_count=3)        # frame 3 again, after its reply (lost)
        assert not link.poll(2.0)
        again = parse_like_ardupilot(peer.sock.recvfrom(65536)[0].decode().strip())
        assert again["timestamp"] == states[-1]["timestamp"]
        assert (st.frames, st.duplicates, st.crossed_resends) == (4, 2, 1)
    finally:
        peer.close()
        link.close()


def _wait_for_receive_stamps(timeout=10.0):
    """Linux turns datagram stamping on for the whole system a moment after the first socket
    asks (deferred work): until then a stamp reads as "now". Wait for real stamps."""
    import fcntl
    import time

    from marine_sim.autopilot.ardupilot_json import SIOCGSTAMPNS

    a, b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM), socket.socket(socket.AF_INET,
                                                                            socket.SOCK_DGRAM)
    try:
        a.bind(("127.0.0.1", 0))
        try:
            fcntl.ioctl(a.fileno(), SIOCGSTAMPNS, bytes(16))
        except OSError:
            pass
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            sent = time.time()
            b.sendto(b"x", a.getsockname())
            time.sleep(0.02)
            a.recv(16)
            sec, ns = struct.unpack("@ll", fcntl.ioctl(a.fileno(), SIOCGSTAMPNS, bytes(16)))
            if sec + ns * 1e-9 < sent + 0.01:       # stamped on arrival, not on the read
                return
        pytest.fail("the kernel never stamped a datagram")
    finally:
        a.close()
        b.close()


def test_garbage_is_counted_and_never_steps(running):
    r = running()
    rng = np.random.default_rng(7)
    bad = [bytes(rng.integers(0, 256, rng.integers(0, 100), dtype=np.uint8))
           for _ in range(9400)]
    bad += [struct.pack("<HHI16H", 18458, 0, 5, *[1500] * 16)] * 300      # frame_rate 0
    bad += [struct.pack("<HHI16H", 18458, 1200, 5, *[1500] * 16)[:39]] * 300  # short
    bad += [struct.pack("<HHI32H", 18458, 1200, 5, *[1500] * 32)] * 400   # magic/size mismatch
    valid = {(40, 18458), (72, 29569)}
    bad = [b for b in bad if len(b) < 2 or (len(b), struct.unpack_from("<H", b)[0]) not in valid]
    for start in range(0, len(bad), 200):   # in chunks, so the loopback buffer never drops
        for b in bad[start:start + 200]:
            r.peer.sock.sendto(b, r.link.address)
        _wait_for(lambda: r.link.status.bad_packets >= min(start + 200, len(bad)))
    assert r.plant.t == 0.0 and r.link.status.frames == 0
    r.peer.sock.settimeout(0.2)
    with pytest.raises(socket.timeout):
        r.peer.sock.recvfrom(65536)       # nothing was answered
    r.peer.sock.settimeout(2.0)
    assert r.peer.step(NEUTRAL)["timestamp"] == pytest.approx(1 / 1200, abs=1e-9)
    assert len(bad) >= 10000


def test_silent_autopilot_pauses(running):
    r = running(silence_timeout=0.05)
    r.peer.step(NEUTRAL)
    t = r.plant.t
    _wait_for(lambda: r.link.status.state == "paused")
    assert r.plant.t == t


def test_reply_format_is_what_old_and_new_parsers_accept(running):
    r = running()
    r.peer.step(NEUTRAL)
    text = r.link.state_json()
    assert ": " not in text and " " not in text
    assert text.startswith("\n{") and text.endswith("}\n") and text.count("\n") == 2
    with pytest.raises(ParseError):       # the peer's parser is as strict as SITL's
        parse_like_ardupilot(text.strip().replace('"gyro":', '"gyro": '))


def test_imu_truth_is_the_acceleration_of_the_sensor_point_along_the_trajectory(vehicle):
    """The plant's noise-free IMU reading against the trajectory itself: the sensor point
    p + R r, differentiated twice (central differences over the 1/1200 s frames), less
    gravity, in the body axes, is the specific force; 2 q* (x) q_dot is the body rate."""
    from marine_sim.core.kinematics import quaternion_multiply

    dt = 1 / 1200
    plant = SimPlant(vehicle, seed=1, config=PlantConfig(start_position=(0, 0, 3.0)),
                     sample_period=dt)
    r = vehicle.sensor_config.imu_mount.position
    assert vehicle.sensor_config.imu_mount.quaternion.tolist() == [1.0, 0.0, 0.0, 0.0]
    cmd = np.array([1600, 1400, 1700, 1550, 1650, 1450, 1500, 1600], dtype=float)
    for _ in range(600):
        plant.step(dt, cmd, "pwm")
    states, truth = [], []
    for _ in range(3):
        st = plant.state
        states.append((st.position + st.rotation @ r, st.quaternion, st.rotation))
        truth.append(plant.imu_true())
        plant.step(dt, cmd, "pwm")
    (p0, q0, _), (p1, q1, rot1), (p2, q2, _) = states
    accel_ned = (p2 - 2.0 * p1 + p0) / dt ** 2
    f, w = truth[1]
    np.testing.assert_allclose(f, rot1.T @ (accel_ned - np.array([0.0, 0.0, G])), atol=1e-5)
    conj = q1 * np.array([1.0, -1.0, -1.0, -1.0])
    rate = 2.0 * quaternion_multiply(conj, (q2 - q0) / (2.0 * dt))
    np.testing.assert_allclose(w, rate[1:], atol=1e-5)
    assert np.abs(f - np.array([0.0, 0.0, -G])).max() > 0.05     # not at rest: a real check


def test_channel_map_errors_name_the_key(tmp_path, vehicle):
    p = tmp_path / "m.yaml"
    p.write_text("vehicle: bluerov2_heavy\nardupilot:\n  thrusters:\n"
                 + "".join(f"    t{i}: {{channel: {i}}}\n" for i in range(1, 8))
                 + "    t8: {chanel: 8}\n")
    with pytest.raises(ChannelMapError, match=r"ardupilot\.thrusters\.t8\.chanel"):
        load_channel_map(str(p), "ardupilot", vehicle)
    p.write_text("vehicle: bluerov2_heavy\nardupilot:\n  thrusters:\n"
                 + "".join(f"    t{i}: {{channel: 1}}\n" for i in range(1, 9)))
    with pytest.raises(ChannelMapError, match="used twice"):
        load_channel_map(str(p), "ardupilot", vehicle)


def _wait_for(pred, timeout=10.0):
    import time
    end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > end:
            raise AssertionError("condition not reached")
        time.sleep(0.002)
    return True



def test_cli_serves_ardupilot_for_a_duration(vehicle):
    import subprocess
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    proc = subprocess.Popen([sys.executable, "-m", "marine_sim.cli.hil", "bluerov2_heavy",
                             "--autopilot", "ardupilot", "--port", str(port), "--duration",
                             "0.5"], stdout=subprocess.PIPE, text=True)
    try:
        assert "marine-sim hil" in proc.stdout.readline()     # bound and listening
        peer = ArduPilotPeer(("127.0.0.1", port), frame_rate=400, timeout=20.0)
        for _ in range(200):
            state = peer.step(NEUTRAL)
        assert state["timestamp"] == pytest.approx(0.5, abs=1e-9)
        out, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0 and "frames 200" in out and "depth" in out


def test_cli_runs_on_the_runner_with_a_seabed_and_ends_at_its_duration(vehicle):
    """`marine-sim hil --seabed 1.0 --duration 4`: the runner's simulator, so an autopilot
    diving the Heavy for 4 s (1600 frames at 400 Hz; 0.0025 s steps do not sum to exactly 4)
    rests on the seabed, not 3 m down, and the command ends on its own."""
    import subprocess
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    proc = subprocess.Popen([sys.executable, "-m", "marine_sim.cli.hil", "bluerov2_heavy",
                             "--autopilot", "ardupilot", "--port", str(port), "--duration", "4",
                             "--seabed", "1.0"], stdout=subprocess.PIPE, text=True)
    try:
        first = proc.stdout.readline()
        assert "marine-sim hil" in first and "starts at rest" in first
        peer = ArduPilotPeer(("127.0.0.1", port), frame_rate=400, timeout=20.0)
        dive = [1500] * 4 + [1800] * 4          # ArduSub: M5..M8 above neutral dive
        for _ in range(1600):
            state = peer.step(dive)
        out, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0 and "frames 1600" in out
    assert 0.7 < state["position"][2] < 1.0      # the body origin, its hull on the seabed


def test_reply_is_the_generic_path_state_and_imu_sample(running, vehicle):
    """The link's per-frame path (one compiled call, the IMU on the frame's floats, bytes
    formatting) replies what the generic path gives on a twin: Simulator.advance, .state and
    ImuModel.sample on arrays, the template filled from those (NED velocity R(q) v by numpy,
    which may round the last bit differently: compared to 1e-12)."""
    import json

    from marine_sim.autopilot.ardupilot_json import STATE_TEMPLATE
    r = running()
    twin = SimPlant(vehicle, seed=3, config=PlantConfig(start_position=(0.0, 0.0, 0.5)))
    twin.set_sample_period(1 / 1200)     # as the link does on its first packet
    sim, imu = twin.sim, twin.sensors.imu
    for k in range(200):
        pwm = [int(1500 + 350 * np.sin(0.05 * k + i)) for i in range(8)] + [0] * 8
        r.peer.send(pwm)
        got = json.loads(r.peer.receive_raw())
        # every pulse here is inside the ESC window: mirrored about neutral where the map
        # says direction -1
        cmd = [n + d * (pwm[c] - n) for c, d, n in zip(r.link.map.thruster_channel,
                                                        r.link.map.thruster_direction,
                                                        twin.pwm_window[:, 1])]
        sim.set_thruster_commands(cmd, "pwm")
        sim.advance(1 / 1200)
        st = sim.state
        s = imu.sample(st.quaternion, st.nu, st.nu_dot)
        ref = json.loads(STATE_TEMPLATE % (sim.time, *s.angular_velocity, *s.specific_force,
                                           *st.position, *(st.rotation @ st.nu[:3]),
                                           *st.euler, *st.quaternion))
        np.testing.assert_allclose(got.pop("velocity"), ref.pop("velocity"), rtol=1e-12,
                                   atol=1e-15)
        assert got == ref
        r.peer.frame_count += 1
