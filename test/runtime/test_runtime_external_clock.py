"""The runner's one entry point for an outside clock (an autopilot's frames): the runner steps
its own simulator and counts physics steps with integer arithmetic."""
from __future__ import annotations

import math

from marine_sim.autopilot.links import port_for
from marine_sim.autopilot.plant import SimPlant
from marine_sim.runtime.runner import Runner, RunnerConfig
from marine_sim.vehicle.file import load_vehicle


def runner(rate=1000.0, events=None):
    return Runner(load_vehicle("bluerov2_heavy"),
                  RunnerConfig(rate=rate, integration_step=1.0 / rate, real_time_factor=0.0,
                               seed=1, events=events or {"odometry": 20}))


def test_frames_of_1_over_f_seconds_count_whole_physics_steps_exactly():
    r = runner()
    ticks = []
    r.add_hook(lambda tick: ticks.append(tick.k))
    neutral = [1500.0] * 8
    plant = SimPlant(r.vehicle, runner=r)
    for i in range(1, 12001):            # 10 s of ArduSub's 1200 Hz frames
        plant.step(1.0 / 1200, neutral, "pwm")
        r.after_external_step(plant.taken)
        assert r.k == i * 1000 // 1200   # floor(frames * dt * rate), never a float round
    assert r.k == 10000 and math.isclose(r.t, 10.0, abs_tol=1e-9)
    assert ticks == list(range(20, 10001, 20))      # every odometry boundary once
    assert r.sim is plant.sim and plant.t == r.t


def test_a_changed_frame_length_counts_on_from_where_it_changed():
    r = runner()
    plant = SimPlant(r.vehicle, runner=r)
    for _ in range(3):
        plant.step(1.0 / 400, [1500.0] * 8, "pwm")   # 2.5 physics steps each
        r.after_external_step()
    assert r.k == 7                                 # floor(7.5)
    for _ in range(4):
        plant.step(1.0 / 250, [1500.0] * 8, "pwm")   # 4 steps each, from 7.5 -> 7 + 16
        r.after_external_step()
    assert r.k == 23


def test_an_autopilot_restart_resets_the_runner_to_its_start_pose():
    r = runner()
    plant = SimPlant(r.vehicle, runner=r)
    for _ in range(100):
        plant.step(1.0 / 1200, [1700.0] * 8, "pwm")
        r.after_external_step()
    assert r.k > 0
    plant.reset()
    assert r.k == 0 and r.t == 0.0 and plant.t == 0.0
    pos, _ = r.start_pose
    assert tuple(r.sim.state_vector[:3]) == pos


def test_one_port_table_with_the_sitl_instance_offsets():
    assert [port_for("ardupilot", n) for n in range(3)] == [9002, 9012, 9022]
    assert [port_for("px4", n) for n in range(3)] == [4560, 4561, 4562]
