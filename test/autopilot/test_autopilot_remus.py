"""REMUS 100 (propeller + rudder + stern plane) driven through its autopilot channel map
(config/autopilot/remus100.yaml) by peers that speak ArduPilot SITL JSON and PX4 HIL.

Signs, from the vehicle file (config/remus100.yaml), not from the code: rudder axis (0,0,-1)
with the chord aft, so a positive rudder puts the trailing edge to starboard, the fin lift to
port at x = -0.8 m and N > 0 (turn to starboard, r > 0); stern plane axis (0,1,0), chord aft:
positive = trailing edge down, fin lift up at the tail, M < 0 (nose down). ArduPlane's
elevator output above trim and PX4's elevator +1 are NOSE-UP demands (so the stern plane goes
negative), rudder above trim / +1 is yaw right. Closed form: the lag motor answers a speed
step n_cmd = u n_max (speed ESC: u = (pulse - 1500) / 400) with n(t) = n_cmd (1 - e^(-t/T)),
T = 1 s, n_max = 25.4167 rev/s.
"""
import math
import threading

import numpy as np
import pytest

from peers.ardupilot_peer import RunningLink  # noqa: E402
from peers.px4_peer import Px4Peer  # noqa: E402

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map  # noqa: E402
from marine_sim.autopilot.px4_hil import Px4HilLink  # noqa: E402
from marine_sim.errors import ChannelMapError  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402

N_MAX, T_LAG = 25.4167, 1.0          # rev/s, s (config/remus100.yaml)
START = (0.0, 0.0, 5.0)              # well below the surface
RATE = 100                           # ArduPilot frame rate [Hz]
# ArduPlane default output layout: SERVO1 aileron (unused), 2 elevator, 3 throttle, 4 rudder
AIL, ELEV, THR, RUD = range(4)


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("remus100")


def lag_speed(u, t):
    """Propeller speed [rev/s] t seconds after a step to ESC unit u from rest."""
    return u * N_MAX * (1.0 - math.exp(-t / T_LAG))


def servos(throttle=1500, rudder=1500, elevator=1500, aileron=1500):
    pwm = [0] * 16
    pwm[AIL], pwm[ELEV], pwm[THR], pwm[RUD] = aileron, elevator, throttle, rudder
    return pwm


class ArduRunning(RunningLink):
    """REMUS 100's plant and ArduPilot map behind a served link, and a peer."""

    def __init__(self, vehicle):
        plant = SimPlant(vehicle, seed=3, config=PlantConfig(start_position=START))
        super().__init__(plant, load_channel_map("remus100", "ardupilot", vehicle),
                         frame_rate=RATE)

    def run(self, seconds, **pulses):
        for _ in range(int(round(seconds * RATE))):
            self.peer.step(servos(**pulses))
        return self.plant.state

    def restart(self):
        self.peer.restart()


@pytest.fixture
def ardu(vehicle):
    r = ArduRunning(vehicle)
    yield r
    r.close()


def test_throttle_above_neutral_drives_forward_at_the_lag_speed(ardu):
    s1 = ardu.run(1.0, throttle=1800)
    s5 = ardu.run(4.0, throttle=1800)
    assert s5.propeller_speed[0] == pytest.approx(lag_speed(0.75, 5.0), rel=2e-3)
    assert s1.propeller_speed[0] == pytest.approx(lag_speed(0.75, 1.0), rel=2e-3)
    assert 0.2 < s1.nu[0] < s5.nu[0]               # surge grows
    assert s5.position[0] > 2.0 and abs(s5.position[1]) < 0.1
    ardu.restart()
    back = ardu.run(3.0, throttle=1200)          # below neutral: astern
    assert back.propeller_speed[0] == pytest.approx(lag_speed(-0.75, 3.0), rel=2e-3)
    assert back.nu[0] < -0.1


def test_rudder_above_trim_turns_to_starboard_below_to_port(ardu):
    runs = {}
    for rudder in (1500, 1700, 1300):
        ardu.restart()
        ardu.run(3.0, throttle=1800)                   # speed first: fins need flow
        runs[rudder] = ardu.run(3.0, throttle=1800, rudder=rudder)
    assert abs(runs[1500].nu[5]) < 2e-3
    assert runs[1700].fin_angle[0] > 0.1 and runs[1300].fin_angle[0] < -0.1
    assert runs[1700].nu[5] > 0.02 and runs[1700].euler[2] > 0.05      # r > 0, yaw grows
    assert runs[1300].nu[5] < -0.02 and runs[1300].euler[2] < -0.05
    np.testing.assert_allclose(runs[1700].fin_angle[1], 0.0, atol=1e-12)  # stern plane idle


def test_elevator_above_trim_pitches_nose_up_below_nose_down(ardu):
    pitch, planes = {}, {}
    for elevator in (1500, 1700, 1300):
        ardu.restart()
        ardu.run(3.0, throttle=1800)
        s = ardu.run(3.0, throttle=1800, elevator=elevator)
        pitch[elevator], planes[elevator] = s.euler[1], s.fin_angle[1]
    # above trim = nose-up demand = negative stern plane (positive is nose down)
    assert planes[1700] < -0.1 and planes[1300] > 0.1
    assert pitch[1700] > pitch[1500] + 0.05 and pitch[1700] > 0.05
    assert pitch[1300] < pitch[1500] - 0.05


def test_boot_and_disabled_pulses_leave_it_undriven(ardu):
    frames = RATE                                   # 1 s of 1000 us, then 1 s of 0 us
    for value in (1000, 0):
        for _ in range(frames):
            ardu.peer.step([value] * 16)
    s = ardu.plant.state
    assert s.propeller_speed[0] == 0.0 and np.all(s.fin_angle == 0.0)
    assert np.abs(s.nu).max() < 1e-6 and np.abs(s.position - START).max() < 1e-6
    assert ardu.link.status.no_pulse == 2 * frames    # one thruster, every frame
    assert ardu.link.status.bad_packets == 0


def test_map_names_the_ardupilot_and_px4_output_functions(vehicle):
    # ArduPilot SERVOn_FUNCTION: 70 Throttle, 21 Rudder, 19 Elevator; PX4 PWM_MAIN_FUNCn:
    # 101 Motor 1, 201.. Servo 1..
    ap = load_channel_map("remus100", "ardupilot", vehicle)
    assert ap.functions == {"propeller": 70, "rudder": 21, "stern_plane": 19}
    px = load_channel_map("remus100", "px4", vehicle)
    assert px.functions["propeller"] == 101
    assert {px.functions["rudder"], px.functions["stern_plane"]} == {201, 202}


def test_bad_function_and_unknown_fin_keys_are_named(tmp_path, vehicle):
    p = tmp_path / "m.yaml"
    p.write_text("vehicle: remus100\nardupilot:\n  thrusters:\n"
                 "    propeller: {channel: 3, function: throttle}\n")
    with pytest.raises(ChannelMapError, match=r"ardupilot\.thrusters\.propeller\.function"):
        load_channel_map(str(p), "ardupilot", vehicle)
    p.write_text("vehicle: remus100\nardupilot:\n  thrusters:\n    propeller: {channel: 3}\n"
                 "  fins:\n    rudder: {channel: 4, pwm_mid: 1500}\n")
    with pytest.raises(ChannelMapError, match=r"ardupilot\.fins\.rudder\.pwm_mid"):
        load_channel_map(str(p), "ardupilot", vehicle)


# ----------------------------------------------------------------------------- PX4
PX4_PERIOD = 0.004                    # s, the link's default sensor period


@pytest.fixture
def px4(vehicle):
    made = []

    def make():
        plant = SimPlant(vehicle, seed=5, config=PlantConfig(start_position=START))
        link = Px4HilLink(plant, load_channel_map("remus100", "px4", vehicle), port=0)
        stop = threading.Event()
        th = threading.Thread(target=link.serve, kwargs=dict(should_stop=stop.is_set),
                              daemon=True)
        th.start()
        made.append((link, stop, th))
        return link, Px4Peer(link.address, boot_frames=0)
    yield make
    for link, stop, th in made:
        stop.set()
        th.join(3)
        link.close()


def _px4_run(peer, seconds, outputs, armed=True):
    for _ in range(int(round(seconds / PX4_PERIOD))):
        peer.frame(outputs=outputs, armed=armed)


def test_px4_motor_output_drives_forward_and_rudder_turns_starboard(px4):
    link, peer = px4()
    _px4_run(peer, 3.0, [0.75, 0.0, 0.0])
    s = link.plant.state
    # the link steps the plant after the answer: t = frames * period, command held from t=0
    assert s.propeller_speed[0] == pytest.approx(lag_speed(0.75, s.t), rel=5e-3)
    assert s.nu[0] > 1.0 and abs(s.nu[5]) < 2e-3
    _px4_run(peer, 3.0, [0.75, 0.5, 0.0])          # rudder +0.5: yaw right
    s = link.plant.state
    assert s.fin_angle[0] == pytest.approx(0.5 * 0.261799, rel=0.02)
    assert s.nu[5] > 0.02 and s.euler[2] > 0.05
    peer.close()


def test_px4_elevator_plus_is_nose_up_and_disarmed_is_undriven(px4):
    link, peer = px4()
    _px4_run(peer, 2.0, [0.75, 0.5, 0.5], armed=False)
    s = link.plant.state
    assert s.propeller_speed[0] == 0.0 and np.all(s.fin_angle == 0.0)
    _px4_run(peer, 3.0, [0.75, 0.0, 0.0])
    pitch0 = link.plant.state.euler[1]
    _px4_run(peer, 3.0, [0.75, 0.0, 0.5])
    s = link.plant.state
    assert s.fin_angle[1] < -0.1                   # stern plane negative = nose up
    assert s.euler[1] > pitch0 + 0.05 and s.euler[1] > 0.05
    peer.close()
