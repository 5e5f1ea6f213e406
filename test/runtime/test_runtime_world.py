"""The world runner: all vehicles on one clock, batched stepping equal to each vehicle alone,
a failing vehicle named and the others' sinks neutral."""
from __future__ import annotations

import numpy as np
import pytest

from marine_sim.errors import NonFiniteStateError
from marine_sim.runtime.runner import Runner
from marine_sim.runtime.sink import SimSink
from marine_sim.runtime.world import WorldConfig, WorldRunner, WorldVehicleError, runner_config
from marine_sim.vehicle.world import load_world
from support.timing import slack

FLEET = "fleet"
THRUST = {"rov1": [10.0, -10.0, 5.0, 0.0, 3.0, 3.0, -3.0, -3.0], "rov2": [0.0] * 8}


def fleet_world(duration=0.5, **kw):
    return WorldRunner(load_world(FLEET), WorldConfig(real_time_factor=0.0, duration=duration,
                                                      seed=4, **kw))


def hold(runner, values):
    runner.command_timeout = 0.0
    assert runner.submit_thrusters(values) is None


def test_each_vehicle_in_the_world_is_bit_for_bit_the_vehicle_alone():
    """Two BlueROV2 stepped in one batched call and the URIS alone, each equal to a Runner of
    its own with the same configuration: the batch and the shared clock change no number."""
    wr = fleet_world()
    assert [names for names, stepper in wr._groups if stepper is not None] == [["rov1", "rov2"]]
    for name, values in THRUST.items():
        hold(wr.runners[name], values)
    wr.run()
    world = load_world(FLEET)
    for entry in world.vehicles:
        alone = Runner(entry.vehicle, runner_config(world, entry, wr.cfg))
        if entry.name in THRUST:
            hold(alone, THRUST[entry.name])
        from dataclasses import replace
        alone.cfg = replace(alone.cfg, duration=0.5)
        alone.real_time_factor = 0.0
        alone.run()
        assert alone.k == wr.runners[entry.name].k == 500
        np.testing.assert_array_equal(alone.sim.state_vector,
                                      wr.runners[entry.name].sim.state_vector)
    # the commanded vehicle moved, the others did not move alike
    x1, x2 = (wr.runners[n].sim.state_vector for n in ("rov1", "rov2"))
    assert abs(x1[0] - 0.0) > 1e-4 and not np.allclose(x1[:3] - (0, 0, 0), x2[:3] - (5, 0, 0))


def test_every_vehicle_and_the_world_clock_stamp_from_one_counter():
    wr = fleet_world(duration=0.2, events={"clock": 10, "odometry": 20})
    stamps = {name: [] for name in wr.runners}
    clock = []
    for name, r in wr.runners.items():
        r.add_hook(lambda tick, name=name: stamps[name].append(tick.t)
                   if "odometry" in tick.due else None)
    wr.add_hook(lambda tick: clock.append((tick.k, tick.t)))
    wr.run()
    expected = [k * 20 / 1000.0 for k in range(1, 11)]
    for name in wr.runners:
        assert stamps[name] == expected
    assert clock == [(k, k / 1000.0) for k in range(10, 201, 10)]


def test_each_vehicle_starts_at_its_start_pose_in_the_world():
    wr = fleet_world(duration=0.001)
    for entry in wr.world.vehicles:
        pos, euler = wr.runners[entry.name].start_pose
        assert pos == entry.start[:3] and euler == (0.0, 0.0, entry.start[3])


class NeutralCounting(SimSink):
    def __init__(self, names):
        super().__init__(tuple(names))
        self.neutrals = 0

    def neutral(self):
        self.neutrals += 1


def test_a_vehicle_going_non_finite_stops_the_world_naming_it_and_the_others_go_neutral():
    world = load_world(FLEET)
    sinks = {v.name: NeutralCounting(v.vehicle.actuators.thruster_names) for v in world.vehicles}
    wr = WorldRunner(world, WorldConfig(real_time_factor=0.0, duration=1.0, seed=1),
                     sinks=sinks, sink_every={n: 20 for n in sinks})
    wr.runners["rov2"].sim.set_state(nu=[1e200, 0, 0, 0, 0, 1e200])   # diverges at once
    with pytest.raises(WorldVehicleError) as e:
        wr.run()
    assert e.value.name == "rov2" and "`rov2`" in str(e.value)
    assert isinstance(e.value, NonFiniteStateError)
    assert all(s.neutrals >= 1 for s in sinks.values())


def test_pause_and_reset_act_on_every_vehicle():
    import threading

    wr = fleet_world(duration=0.0)
    for name, values in THRUST.items():
        hold(wr.runners[name], values)
    th = threading.Thread(target=wr.run, daemon=True)
    th.start()
    try:
        while wr.t < 0.2:
            th.join(0.01)
        assert wr.request_reset(10.0)
        for entry in wr.world.vehicles:
            x = wr.runners[entry.name].sim.state_vector
            assert np.all(np.abs(x[7:13]) < 1.0)   # back near rest, not the old speed
        wr.set_paused(True)
        t = wr.t
        th.join(0.2)
        assert abs(wr.t - t) <= 0.02
    finally:
        wr.stop()
        th.join(5.0)


def test_a_px4_entry_is_refused_in_a_world_naming_it(tmp_path):
    from marine_sim.autopilot.links import attach_world_links
    from marine_sim.errors import WorldFileError

    p = tmp_path / "px4.yaml"
    p.write_text("vehicles:\n"
                 "  - {name: hippo, vehicle: hippocampus, start: [0, 0, 1, 0],\n"
                 "     autopilot: {type: px4, instance: 7}}\n")
    wr = WorldRunner(load_world(p), WorldConfig(real_time_factor=0.0, duration=0.1))
    try:
        with pytest.raises(WorldFileError) as e:
            attach_world_links(wr)
        msg = str(e.value)
        assert "vehicles[0] (hippo).autopilot" in msg and "lockstep" in msg and "\n" not in msg
        assert wr.links == {}
    finally:
        wr.close()


def test_two_ardupilot_peers_and_a_free_vehicle_advance_in_lockstep(tmp_path):
    """Two ArduPilot JSON peers (the protocol as ArduPilot speaks it, test/peers) on instance
    ports 0 and 1 of this run's free ports: the world answers a frame only when both sent one;
    the vehicle without an autopilot is stepped to the slower one's step count."""
    import socket
    import threading

    from marine_sim.autopilot.links import LinkOptions, make_link
    from peers.ardupilot_peer import ArduPilotPeer

    p = tmp_path / "pair.yaml"
    p.write_text("vehicles:\n"
                 "  - {name: a, vehicle: bluerov2_heavy, start: [0, 0, 1, 0],\n"
                 "     autopilot: {type: ardupilot, instance: 0}}\n"
                 "  - {name: b, vehicle: bluerov2_heavy, start: [3, 0, 1, 0],\n"
                 "     autopilot: {type: ardupilot, instance: 1}}\n"
                 "  - {name: c, vehicle: uris, start: [0, 3, 1, 0]}\n")
    wr = WorldRunner(load_world(p), WorldConfig(real_time_factor=0.0, seed=5,
                                                events={"clock": 10}))
    for name in ("a", "b"):      # port 0: a free port of this machine (tests run side by side)
        link, _ = make_link("ardupilot", wr.runners[name], LinkOptions(port=0, seed=5))
        wr.attach_link(name, link)
    clock = []
    wr.add_hook(lambda tick: clock.append(tick.k))
    th = threading.Thread(target=wr.run, daemon=True)
    th.start()
    peers = {n: ArduPilotPeer(wr.links[n].address, frame_rate=1200) for n in ("a", "b")}
    neutral = [1500] * 8
    try:
        # only `a` talks: the world waits (no frame answered, no time passes)
        peers["a"].send(neutral)
        with pytest.raises(socket.timeout):
            peers["a"].sock.settimeout(0.3)
            peers["a"].receive()
        assert wr.t == 0.0 and wr.runners["c"].k == 0
        # frame 0 is the world's first step: with a cold numba cache its kernels compile
        # then (a minute or more on a loaded machine); later frames are a step each
        peers["a"].sock.settimeout(slack(120.0))
        peers["b"].sock.settimeout(slack(120.0))
        peers["b"].send(neutral)
        for n in ("a", "b"):                 # both answered for frame 0
            assert peers[n].receive()["timestamp"] == pytest.approx(1 / 1200, abs=1e-9)
            peers[n].frame_count += 1
            peers[n].sock.settimeout(slack(10.0))
        for i in range(1, 1200):
            for n in ("a", "b"):
                peers[n].send(neutral if n == "a" else [1600] * 8)
            for n in ("a", "b"):
                peers[n].receive()
                peers[n].frame_count += 1
        wr.set_paused(True)
        # the replies go out before the world counts them and steps `c`: wait for that
        import time
        end = time.monotonic() + 30.0
        while time.monotonic() < end and wr.runners["c"].k < 1000:
            time.sleep(0.01)
        ka, kb, kc = (wr.runners[n].k for n in ("a", "b", "c"))
        assert ka == kb == kc == 1000            # 1200 frames of 1/1200 s at 1 kHz physics
        assert clock == list(range(10, 1001, 10))
        assert wr.links["a"].plant.t == wr.links["b"].plant.t
        # b was driven, a and c were not
        za, zb = wr.runners["a"].sim.state_vector[2], wr.runners["b"].sim.state_vector[2]
        assert abs(zb - za) > 1e-3
    finally:
        wr.stop()
        th.join(5.0)
        wr.close()
        for peer in peers.values():
            peer.close()
