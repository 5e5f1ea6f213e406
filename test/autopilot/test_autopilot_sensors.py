"""One vehicle, one sensor set: with an autopilot in the loop the runner's topics publish the
very IMU / depth samples the autopilot was sent (one model and one noise stream per sensor:
the runner's SensorSuite), and the runner follows the link through its one event path.

PX4: the HIL_SENSOR stamped T carries the sample of sim time T - one period (PX4 treats 0 as
"never"); ArduSub: the JSON state stamped t is the sample of t."""
import json
import socket
import threading

import numpy as np
import pytest

from peers.px4_peer import Px4Peer  # noqa: E402
from support.timing import slack  # noqa: E402

from marine_sim.autopilot import PlantConfig, SimPlant, load_channel_map  # noqa: E402
from marine_sim.autopilot.ardupilot_json import ArduPilotJsonLink  # noqa: E402
from marine_sim.autopilot.px4_hil import Px4HilLink  # noqa: E402
from marine_sim.runtime.runner import Runner, RunnerConfig  # noqa: E402
from marine_sim.vehicle.file import load_vehicle  # noqa: E402


def runner_and_plant(name, every):
    vehicle = load_vehicle(name)
    runner = Runner(vehicle, RunnerConfig(rate=1200.0 if name == "bluerov2_heavy" else 1000.0,
                                          integration_step=1e-3, real_time_factor=0.0, seed=7,
                                          events={"imu": every, "depth": every}))
    plant = SimPlant(vehicle, seed=7, runner=runner)
    published = {}
    runner.add_hook(lambda tick: published.update({round(tick.t * 1e6): tick.samples})
                    if "imu" in tick.samples else None)
    return vehicle, runner, plant, published


def serve(link, runner):
    stop = threading.Event()
    th = threading.Thread(target=link.serve, kwargs=dict(
        should_stop=stop.is_set,
        on_frame=lambda _l: runner.after_external_step(link.plant.taken)), daemon=True)
    th.start()
    return stop, th


def test_px4_and_the_topics_read_the_same_imu_and_depth_sample():
    vehicle, runner, plant, published = runner_and_plant("hippocampus", every=4)   # 250 Hz
    link = Px4HilLink(plant, load_channel_map("hippocampus", "px4", vehicle), port=0)
    stop, th = serve(link, runner)
    peer = Px4Peer(link.address, boot_frames=0)
    sensors = [peer.frame(outputs=[0.3, -0.2, 0.1, 0.4]) for _ in range(100)]
    stop.set()
    peer.close()
    th.join(3)
    link.close()
    matched = 0
    for s in sensors[1:]:
        pub = published.get(s.time_usec - 4000)
        if pub is None:
            continue
        imu, depth = pub["imu"], pub["depth"]
        assert [s.xacc, s.yacc, s.zacc] == pytest.approx(imu.specific_force, abs=1e-5)
        assert [s.xgyro, s.ygyro, s.zgyro] == pytest.approx(imu.angular_velocity, abs=1e-6)
        assert s.pressure_alt == pytest.approx(-depth.depth, abs=1e-4)
        matched += 1
    assert matched >= 95
    assert len({round(s.xacc, 6) for s in sensors}) > 90        # noisy: a new draw each frame


def test_ardusub_and_the_topics_read_the_same_imu_sample():
    vehicle, runner, plant, published = runner_and_plant("bluerov2_heavy", every=1)
    link = ArduPilotJsonLink(plant, load_channel_map("bluerov2_heavy", "ardupilot", vehicle),
                             port=0)
    stop, th = serve(link, runner)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(slack(30.0))        # the first frame may compile the kernels
    import struct
    replies = []
    for k in range(200):
        sock.sendto(struct.pack("<HHI16H", 18458, 1200, k, *([1550] * 8 + [0] * 8)), link.address)
        replies.append(json.loads(sock.recv(4096).decode()))
    stop.set()
    th.join(3)
    link.close()
    sock.close()
    matched = 0
    for r in replies:
        pub = published.get(round(r["timestamp"] * 1e6))
        if pub is None:
            continue
        assert r["imu"]["accel_body"] == pytest.approx(pub["imu"].specific_force, abs=1e-6)
        assert r["imu"]["gyro"] == pytest.approx(pub["imu"].angular_velocity, abs=1e-7)
        matched += 1
    assert matched >= 190


def test_imu_reads_the_dynamics_nu_dot_not_a_finite_difference():
    """Specific force at the IMU = the ImuModel of the dynamics' nu_dot at that instant: the
    same to 1e-12 with the noise off, while accelerating from rest."""
    vehicle = load_vehicle("bluerov2_heavy")
    plant = SimPlant(vehicle, seed=1, config=PlantConfig(start_position=(0, 0, 3.0),
                                                         noise_floor=(0.0, 0.0)),
                     sample_period=1 / 400)
    for _ in range(40):
        plant.step(1 / 400, [1700] * 4 + [1500] * 4, "pwm")
    st = plant.sim.state
    f, w, _q = plant.sensors.imu.true_outputs(st.quaternion, st.nu, st.nu_dot)
    f_plant, w_plant = plant.imu_true()
    assert np.abs(f_plant - f).max() < 1e-12 and np.abs(w_plant - w).max() < 1e-12
    assert abs(st.nu_dot[:3]).max() > 0.01                    # it is accelerating


def test_a_held_plant_stays_at_rest_and_its_imu_reads_a_body_at_rest():
    """hold(): time and thrust go on, the pose stays, and the IMU reads the specific force of
    a body at rest, -R^T g = (0, 0, -g) FRD when level, not the free body's acceleration;
    release(): the thrust accelerates it again."""
    from marine_sim.core.dynamics import F_NU, F_NU_DOT, F_POSITION

    g = 9.80665
    plant = SimPlant(load_vehicle("bluerov2_heavy"), seed=3, config=PlantConfig(
        start_position=(0, 0, 3.0), gravity=g), sample_period=1 / 400)
    plant.hold()
    forces = []
    for _ in range(200):
        plant.step(1 / 400, [1700] * 4 + [1500] * 4, "pwm")
        forces.append(plant.imu_sample()[0])
        assert plant.frame[F_POSITION] == pytest.approx([0, 0, 3.0], abs=1e-12)
        assert plant.frame[F_NU] == [0.0] * 6 and plant.frame[F_NU_DOT] == [0.0] * 6
    assert plant.t == pytest.approx(0.5)
    assert np.mean(forces, axis=0) == pytest.approx([0, 0, -g], abs=0.05)
    plant.release()
    for _ in range(40):
        plant.step(1 / 400, [1700] * 4 + [1500] * 4, "pwm")
    assert np.abs(plant.frame[F_NU_DOT]).max() > 0.01 and np.abs(plant.frame[F_NU]).max() > 0


def test_imu_sample_is_finished_once_in_order_whether_or_not_taken_is_read():
    """The plant sends the IMU triads first and builds the ImuSample (orientation noise)
    after the reply: whether the runner reads ``taken`` every frame, sometimes or never,
    across a reset and a new sample period, the samples it reads are the same."""
    def run(read_every):
        plant = SimPlant(load_vehicle("bluerov2_heavy"), seed=5)
        got = []
        for k in range(60):
            if k == 20:
                plant.reset()
            plant.set_sample_period(1 / 1200 if k < 40 else 1 / 400)
            plant.step(plant.sample_period, [1600.0] * 8, "pwm")
            plant.imu_sample()
            if k % read_every == 0:
                s = plant.taken["imu"]
                got.append((k, s.specific_force.tolist(), s.angular_velocity.tolist(),
                            s.quaternion.tolist(), s.accel_variance))
        return got
    every = run(1)
    assert [g for g in every if g[0] % 3 == 0] == run(3)
    assert len({g[3][0] for g in every}) > 1          # orientation noise is on


def test_the_plant_runs_in_its_configured_sea():
    from marine_sim.core.environment import Environment
    from marine_sim.core.waves import SeaState
    from marine_sim.vehicle.file import load_vehicle

    sea = SeaState(hs=0.6, tp=5.0, spectrum="regular")
    plant = SimPlant(load_vehicle("bluerov2_heavy"), seed=1, config=PlantConfig(
        start_position=(0.0, 0.0, 2.0), water_density=1000.0,
        environment=Environment(waves=sea)))
    env = plant.sim.environment
    assert env.waves == sea and env.water_density == 1000.0
    assert plant.sim.sea is not None
    calm = SimPlant(load_vehicle("bluerov2_heavy"), seed=1).sim
    assert calm.environment.waves is None and calm.sea is None
